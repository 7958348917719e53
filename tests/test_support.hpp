#pragma once
/// @file
/// Helpers the test suites share.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <bit>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common/error.hpp"
#include "dem/kernel/system.hpp"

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

/// Starts a shell command in the background with its output sent to `log`; returns its
/// process id (for wait_for and kill).
inline pid_t spawn_command(const std::string& command, const std::filesystem::path& log) {
  const std::string line = "exec " + command + " > " + log.string() + " 2>&1";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", line.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

/// Waits for a spawned command; its exit status, or 128 + signal if it was killed.
inline int wait_for(pid_t pid) {
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
}

/// Every file and folder under `dir` by relative path, with a file's contents (a folder's
/// entry is "<folder>"): two equal trees hold the same names and bytes.
inline std::map<std::string, std::string> tree_of(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::map<std::string, std::string> tree;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    const std::string name = fs::relative(entry.path(), dir).string();
    if (entry.is_symlink()) {
      tree[name] = "<link " + fs::read_symlink(entry.path()).string() + ">";
    } else if (entry.is_directory()) {
      tree[name] = "<folder>";
    } else {
      std::ifstream in(entry.path(), std::ios::binary);
      std::stringstream text;
      text << in.rdbuf();
      tree[name] = text.str();
    }
  }
  return tree;
}

/// Bit-for-bit equality of two arrays (NaN equal to the same NaN).
template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

/// Bit-for-bit equality of two DEM states: every disk array, the pair list with its springs
/// and flags, the walls, the step count, the time and the energy ledger.
inline bool same_state(const dem::SystemState& a, const dem::SystemState& b) {
  using dem::Particles;
  const Particles &p = a.particles, &q = b.particles;
  for (auto m : {&Particles::x, &Particles::y, &Particles::vx, &Particles::vy, &Particles::w,
                 &Particles::ax, &Particles::ay, &Particles::aw, &Particles::bx, &Particles::by,
                 &Particles::bw, &Particles::cx, &Particles::cy, &Particles::cw, &Particles::ex,
                 &Particles::ey, &Particles::ew})
    if (!same_bits(p.*m, q.*m)) return false;
  const dem::PairList &s = a.pairs, &t = b.pairs;
  const auto same = [](double x, double y) {
    return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y);
  };
  return same_bits(s.first, t.first) && same_bits(s.second, t.second) && same_bits(s.xi, t.xi) &&
         same_bits(s.vt_last, t.vt_last) && same_bits(s.touching, t.touching) &&
         same_bits(s.sliding, t.sliding) && std::memcmp(&a.right, &b.right, sizeof a.right) == 0 &&
         std::memcmp(&a.top, &b.top, sizeof a.top) == 0 && a.steps == b.steps &&
         same(a.time, b.time) && same(a.ledger.wall_work, b.ledger.wall_work) &&
         same(a.ledger.frictional_dissipation, b.ledger.frictional_dissipation) &&
         same(a.ledger.viscous_dissipation, b.ledger.viscous_dissipation);
}

/// The [parameters.*] tables of the tiny fits the command-line tests run: G fitted in a
/// range that holds the quick scene's, R_n fitted, the rest fixed at values of its scale.
inline constexpr const char* kTinyFitParameters = R"([parameters.shear_modulus]
bounds = [0.005, 0.5]
[parameters.bulk_modulus]
value = 0.08
[parameters.radius_min]
value = 1e-7
[parameters.radius_max]
bounds = [3e-5, 1e-3]
[parameters.modulus_max]
value = 0.1
[parameters.modulus_min]
value = 1e-3
)";

}  // namespace shakedown::testing_support
