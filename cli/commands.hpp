#pragma once
/// @file
/// Subcommand registration. Each add_* function adds one subcommand family whose callbacks
/// turn the options into a library call (pipeline/) and its outcome into the exit status;
/// they run inside CLI11's parse() and may throw shakedown::Error.

#include <atomic>
#include <string>

#include <CLI/CLI.hpp>

#include "pipeline/console.hpp"

namespace shakedown::cli {

/// `shakedown dem run|prepare|sweep|converge|check`, and limits and report under `dem`.
void add_dem_commands(CLI::App& app);
/// `shakedown dem limits` (cli/dem_limits_command.cpp), under `dem`.
void add_dem_limits_command(CLI::App& dem_app);
/// `shakedown model run|limits|accuracy`.
void add_model_commands(CLI::App& app);
/// `shakedown fit`, `shakedown compare`, `shakedown calibrate` (alias `demo`).
void add_calibration_commands(CLI::App& app);
/// `shakedown keys KIND [--markdown]`.
void add_keys_command(CLI::App& app);

/// A check for a floating-point option: a finite number in [lo, hi]; the message prints
/// the range compactly ("--amplitude: 200 is not a number in 0 … 100").
CLI::Validator number_in(double lo, double hi);
/// A check for a floating-point option: a finite number > 0 ("--p0: inf is not a finite
/// number > 0").
CLI::Validator positive_number();

/// Set by SIGINT/SIGTERM/SIGHUP; long runs poll it and stop cleanly, writing what they have.
extern std::atomic<bool> g_interrupted;
/// Installs the SIGINT/SIGTERM/SIGHUP handler that sets g_interrupted (SIGHUP only where it
/// is not ignored, as under nohup).
void install_interrupt_handler();
/// The console of a command (pipeline::stderr_console): lines "shakedown <who>: …" on
/// stderr, the answer on stdout, progress lines `progress_seconds` apart in a log, none when
/// `quiet`; Ctrl-C through g_interrupted.
pipeline::Console console_for(const char* who, double progress_seconds, bool quiet);

/// The command line as typed (from /proc/self/cmdline, the program by its file name), shown
/// in reports.
std::string command_line();

/// Exit status set by the commands (0 ok, 1 run stopped early, 130 interrupted, …): the
/// largest of those set.
int exit_status();
void set_exit_status(int status);

}  // namespace shakedown::cli
