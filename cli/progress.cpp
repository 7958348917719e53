#include "cli/progress.hpp"

#include <signal.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>

#include <fmt/format.h>

namespace shakedown::cli {

std::atomic<bool> g_interrupted{false};

namespace {
extern "C" void on_signal(int) {
  g_interrupted.store(true);
}
}  // namespace

void install_interrupt_handler() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // A closed terminal (SIGHUP) stops a run as Ctrl-C does, its work written and resumable,
  // instead of killing it with the work since its last checkpoint; under nohup, which
  // ignores SIGHUP, it stays ignored.
  struct sigaction hangup {};
  if (::sigaction(SIGHUP, nullptr, &hangup) == 0 && hangup.sa_handler != SIG_IGN)
    std::signal(SIGHUP, on_signal);
}

ProgressPrinter::ProgressPrinter(double log_interval_seconds, bool quiet)
    : terminal_(isatty(STDERR_FILENO) != 0),
      quiet_(quiet),
      interval_(log_interval_seconds),
      last_(std::chrono::steady_clock::now()) {}

void ProgressPrinter::update(const std::string& line, bool force) {
  if (quiet_) return;
  std::lock_guard lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  if (terminal_) {
    if (!force && since < 0.2) return;
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
  } else {
    if (!force && since < interval_) return;
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
  last_ = now;
  printed_ = true;
}

void ProgressPrinter::finish() {
  std::lock_guard lock(mutex_);
  if (terminal_ && printed_ && !quiet_) std::fprintf(stderr, "\n");
  printed_ = false;
}

pipeline::Console console_for(ProgressPrinter& printer, const char* who) {
  pipeline::Console c;
  c.say = [who](const std::string& line) {
    std::fprintf(stderr, "shakedown %s: %s\n", who, line.c_str());
  };
  c.answer = [](const std::string& line) { std::printf("%s\n", line.c_str()); };
  c.progress = [&printer](const std::string& line) { printer.update(line); };
  c.progress_done = [&printer] { printer.finish(); };
  c.interrupt = &g_interrupted;
  return c;
}

}  // namespace shakedown::cli
