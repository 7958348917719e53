#include "pipeline/console.hpp"

#include <unistd.h>

#include <cstdio>
#include <memory>
#include <mutex>

#include <fmt/format.h>

namespace shakedown::pipeline {

namespace {

/// The progress line of stderr_console, rate-limited; shared by a console's copies.
class ProgressLine {
 public:
  ProgressLine(double interval_seconds, bool quiet)
      : terminal_(isatty(STDERR_FILENO) != 0), quiet_(quiet), interval_(interval_seconds) {}

  void update(const std::string& line, bool now) {
    if (quiet_) return;
    std::lock_guard lock(mutex_);
    const auto time = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(time - last_).count();
    if (terminal_) {
      if (!now && since < 0.2) return;
      std::fprintf(stderr, "\r\033[K%s", line.c_str());
    } else {
      if (!now && since < interval_) return;
      std::fprintf(stderr, "%s\n", line.c_str());
    }
    std::fflush(stderr);
    last_ = time;
    printed_ = true;
  }

  /// Ends an overwriting line on a terminal.
  void finish() {
    std::lock_guard lock(mutex_);
    if (terminal_ && printed_ && !quiet_) std::fprintf(stderr, "\n");
    printed_ = false;
  }

 private:
  bool terminal_;
  bool quiet_;
  double interval_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  bool printed_ = false;
  std::mutex mutex_;
};

}  // namespace

Console stderr_console(const std::string& who, double progress_seconds, bool quiet,
                       const std::atomic<bool>* interrupt) {
  const auto line = std::make_shared<ProgressLine>(progress_seconds, quiet);
  Console c;
  c.say = [who](const std::string& text) {
    std::fflush(stdout);
    std::fprintf(stderr, "shakedown %s: %s\n", who.c_str(), text.c_str());
  };
  c.answer = [](const std::string& text) { std::printf("%s\n", text.c_str()); };
  c.progress = [line](const std::string& text) { line->update(text, false); };
  c.progress_now = [line](const std::string& text) { line->update(text, true); };
  c.progress_done = [line] { line->finish(); };
  c.interrupt = interrupt;
  return c;
}

std::string format_duration(double seconds) {
  if (!(seconds >= 0.0)) return "?";
  if (seconds < 60.0) return fmt::format("{:.1f} s", seconds);
  const auto s = static_cast<long>(seconds);
  if (s < 3600) return fmt::format("{} min {:02d} s", s / 60, s % 60);
  return fmt::format("{} h {:02d} min", s / 3600, (s % 3600) / 60);
}

double Stopwatch::lap() {
  const auto now = std::chrono::steady_clock::now();
  const double s = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  return s;
}

}  // namespace shakedown::pipeline
