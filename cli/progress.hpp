#pragma once
/// @file
/// Progress display shared by the subcommands: a single updating line on a terminal,
/// plain periodic log lines otherwise (CI logs, files).

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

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

/// "1 h 02 min", "3 min 05 s", "12.3 s".
std::string format_duration(double seconds);

}  // namespace shakedown::cli
