#pragma once
/// @file
/// Helpers the test suites share.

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

}  // namespace shakedown::testing_support
