#pragma once
/// @file
/// What a long job of the pipeline tells its user, and how it is stopped: a program gives
/// a console that prints to stderr (stderr_console) and a flag its Ctrl-C handler sets; a
/// test gives one that collects the lines, or none.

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
  /// A progress line shown past the rate limit (a run's last cycle); empty: as `progress`.
  std::function<void(const std::string&)> progress_now;
  /// Set by the caller to stop the job cleanly (Ctrl-C); may be null.
  const std::atomic<bool>* interrupt = nullptr;

  void tell(const std::string& line) const {
    if (say) say(line);
  }
  void print(const std::string& line) const {
    if (answer) answer(line);
  }
  /// `now`: past the rate limit.
  void update(const std::string& line, bool now = false) const {
    if (now && progress_now)
      progress_now(line);
    else if (progress)
      progress(line);
  }
  void done() const {
    if (progress_done) progress_done();
  }
  [[nodiscard]] bool interrupted() const { return interrupt != nullptr && interrupt->load(); }
};

/// The console of a program: `say` on stderr as "shakedown <who>: <line>" (after what went to
/// stdout before it, so that a log of both streams keeps their order), `answer` on stdout,
/// progress on stderr — one overwriting line on a terminal, at most every 0.2 s; elsewhere
/// (CI logs, files) plain lines at least `progress_seconds` apart — or none when `quiet`, and
/// `interrupt` (may be null) as the flag that stops the job. Its copies share one progress
/// line and may be used from several threads.
Console stderr_console(const std::string& who, double progress_seconds, bool quiet,
                       const std::atomic<bool>* interrupt);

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
