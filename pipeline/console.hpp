#pragma once
/// @file
/// What a long job of the pipeline tells its user, and how it is stopped: the CLI gives
/// a console that prints to stderr and a flag its Ctrl-C handler sets; a test gives one
/// that collects the lines, or none.

#include <atomic>
#include <chrono>
#include <functional>
#include <string>

namespace shakedown::pipeline {

struct Console {
  /// A line worth keeping ("sweeping Δσ = …"), without the program's prefix.
  std::function<void(const std::string&)> say;
  /// A line of the job's answer (a table row, an onset): stdout on the command line.
  std::function<void(const std::string&)> answer;
  /// A transient progress line (the receiver rate-limits it), and its end.
  std::function<void(const std::string&)> progress;
  std::function<void()> progress_done;
  /// Set by the caller to stop the job cleanly (Ctrl-C); may be null.
  const std::atomic<bool>* interrupt = nullptr;

  void tell(const std::string& line) const {
    if (say) say(line);
  }
  void print(const std::string& line) const {
    if (answer) answer(line);
  }
  void update(const std::string& line) const {
    if (progress) progress(line);
  }
  void done() const {
    if (progress_done) progress_done();
  }
  [[nodiscard]] bool interrupted() const { return interrupt != nullptr && interrupt->load(); }
};

/// "1 h 02 min", "3 min 05 s", "12.3 s"; "?" for a negative or NaN time.
std::string format_duration(double seconds);

/// Seconds since the last lap (or construction).
class Stopwatch {
 public:
  double lap();

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace shakedown::pipeline
