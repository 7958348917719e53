#pragma once
/// @file
/// Progress display shared by the subcommands: a single updating line on a terminal,
/// plain periodic log lines otherwise (CI logs, files).

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

#include "pipeline/console.hpp"

namespace shakedown::cli {

/// Set by SIGINT/SIGTERM/SIGHUP; long runs poll it and stop cleanly, writing what they have.
extern std::atomic<bool> g_interrupted;
/// Installs the SIGINT/SIGTERM/SIGHUP handler that sets g_interrupted (SIGHUP only where it
/// is not ignored, as under nohup).
void install_interrupt_handler();

/// Prints progress lines to stderr, rate-limited. Thread-safe.
class ProgressPrinter {
 public:
  /// `log_interval_seconds`: spacing of plain lines when stderr is not a terminal.
  explicit ProgressPrinter(double log_interval_seconds, bool quiet = false);
  /// Offers a line; printed if due (terminal: every 0.2 s, overwriting; else every interval).
  void update(const std::string& line, bool force = false);
  /// Ends an overwriting line on a terminal.
  void finish();

 private:
  bool terminal_;
  bool quiet_;
  double interval_;
  std::chrono::steady_clock::time_point last_;
  bool printed_ = false;
  std::mutex mutex_;
};

using pipeline::format_duration;

/// The console of the pipeline's jobs: lines on stderr prefixed "shakedown <who>:", the
/// answer on stdout, progress through `printer`, Ctrl-C through g_interrupted.
pipeline::Console console_for(ProgressPrinter& printer, const char* who);

}  // namespace shakedown::cli
