#pragma once
/// @file
/// Helpers the test suites share.

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "common/error.hpp"

namespace shakedown::testing_support {

/// The message of the shakedown::Error that `f` throws, or `none` if it throws none.
template <class F>
std::string error_of(F&& f, std::string none = "") {
  try {
    std::forward<F>(f)();
  } catch (const shakedown::Error& e) {
    return e.what();
  }
  return none;
}

/// A scratch folder of this test process, <tmp>/<prefix>_<pid>, made empty (call it once and
/// keep the path).
inline std::filesystem::path make_scratch_folder(const std::string& prefix) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// Runs a shell command with its stdout and stderr sent to `log`; returns its exit status
/// (128 + signal if it was killed) and, if `output`, what it printed.
inline int run_command(const std::string& command, const std::filesystem::path& log,
                       std::string* output = nullptr) {
  const int status = std::system((command + " > " + log.string() + " 2>&1").c_str());
  if (output) {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    *output = ss.str();
  }
  // The shell reports a killed child as 128 + signal, or is itself replaced by it.
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
}

}  // namespace shakedown::testing_support
