#pragma once
/// @file
/// The project's one error type. Every error a user can cause (bad scene, bad file,
/// numerical failure) is thrown as shakedown::Error with a sentence the user can act
/// on: what was wrong (file, key, value, time, particle) and what is allowed or what to
/// try. The command-line program prints `what()` on one line and exits non-zero.

#include <source_location>
#include <stdexcept>
#include <string>

namespace shakedown {

#if defined(__cpp_lib_source_location)
using SourceLocation = std::source_location;
#else
/// The part of std::source_location used here, for Clang 14 with libstdc++ 12 (the fuzzing
/// build, scripts/fuzz.sh): that pair has no std::source_location, since libstdc++ builds it
/// on a builtin Clang gained in version 15. __builtin_FILE/LINE in a default argument name
/// the caller, as std::source_location::current() does.
struct SourceLocation {
  static constexpr SourceLocation current(const char* file = __builtin_FILE(),
                                          unsigned line = __builtin_LINE()) noexcept {
    return {file, line};
  }
  [[nodiscard]] constexpr const char* file_name() const noexcept { return file_; }
  [[nodiscard]] constexpr unsigned line() const noexcept { return line_; }
  const char* file_;
  unsigned line_;
};
#endif

/// An error a user can act on. `what()` is the user-facing sentence; `where()` is the
/// source location that raised it (for bug reports, not shown by default).
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message, SourceLocation origin = SourceLocation::current());

  /// "file.cpp:123" of the code that raised the error.
  [[nodiscard]] const std::string& where() const noexcept { return where_; }

 private:
  std::string where_;
};

/// A numerical failure (NaN, blow-up, solver giving up) detected during a run.
/// Carries the simulation time at which it happened so partial results can be marked.
class NumericalFailure : public Error {
 public:
  NumericalFailure(const std::string& message, double time,
                   SourceLocation origin = SourceLocation::current());
  /// Simulation time at which the failure was detected (scene time units).
  [[nodiscard]] double time() const noexcept { return time_; }

 private:
  double time_;
};

/// Throws Error(message) unless `condition` holds.
inline void require(bool condition, const std::string& message,
                    SourceLocation origin = SourceLocation::current()) {
  if (!condition) throw Error(message, origin);
}

}  // namespace shakedown
