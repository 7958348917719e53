// The program's console, its Ctrl-C, its exit status and its command line as typed.
#include <signal.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>

#include "cli/commands.hpp"

namespace shakedown::cli {

std::atomic<bool> g_interrupted{false};

namespace {

int g_exit_status = 0;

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

pipeline::Console console_for(const char* who, double progress_seconds, bool quiet) {
  return pipeline::stderr_console(who, progress_seconds, quiet, &g_interrupted);
}

int exit_status() {
  return g_exit_status;
}
void set_exit_status(int status) {
  g_exit_status = std::max(g_exit_status, status);
}

std::string command_line() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string s, arg;
  while (std::getline(in, arg, '\0')) {
    if (!s.empty()) s += ' ';
    s += s.empty() ? std::filesystem::path(arg).filename().string() : arg;
  }
  return s;
}

}  // namespace shakedown::cli
