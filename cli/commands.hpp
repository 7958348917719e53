#pragma once
/// @file
/// Subcommand registration. Each add_* function adds one subcommand family whose
/// callbacks run inside CLI11's parse() and may throw shakedown::Error.

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/output.hpp"

namespace shakedown::cli {

/// `shakedown dem run|prepare|sweep|check`.
void add_dem_commands(CLI::App& app);

/// `shakedown dem limits` (cli/dem_limits_command.cpp), under `dem`.
void add_dem_limits_command(CLI::App& dem_app);

/// `shakedown model run|limits|accuracy`.
void add_model_commands(CLI::App& app);

/// `shakedown fit`, `shakedown compare`, `shakedown calibrate` (alias `demo`).
void add_calibration_commands(CLI::App& app);

/// `shakedown keys KIND [--markdown]`.
void add_keys_command(CLI::App& app);

using io::prepare_output_folder;

/// A check for a floating-point option: a finite number in [lo, hi]; the message prints
/// the range compactly ("--amplitude: 200 is not a number in 0 … 100").
CLI::Validator number_in(double lo, double hi);
/// A check for a floating-point option: a finite number > 0 ("--p0: inf is not a finite
/// number > 0").
CLI::Validator positive_number();

/// The command line as typed (from /proc/self/cmdline, the program by its file name), shown
/// in reports.
std::string command_line();

/// Exit status set by the last command (0 ok, 1 run stopped early, 130 interrupted).
int exit_status();
void set_exit_status(int status);

}  // namespace shakedown::cli
