#pragma once
/// @file
/// What the harnesses share: the input as text, a scratch folder of this process, and the
/// rule that a shakedown::Error is the only acceptable failure.

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/error.hpp"

namespace shakedown::fuzz {

/// The fuzzer's bytes as a string (parsers take text).
inline std::string text_of(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// An empty folder of this process for relative file names in the inputs.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    const auto d =
        std::filesystem::temp_directory_path() / ("shakedown_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

/// Runs `parse`; an Error is bad input correctly refused, and returns false.
template <class F>
bool accepted(F&& parse) {
  try {
    parse();
    return true;
  } catch (const Error&) {
    return false;
  }
}

/// A property that must hold for every accepted input: a finding if not.
inline void check(bool holds, const char* what) {
  if (holds) return;
  std::fprintf(stderr, "fuzz finding: %s\n", what);
  std::abort();
}

}  // namespace shakedown::fuzz
