#include "pipeline/console.hpp"

namespace shakedown::pipeline {

double Stopwatch::lap() {
  const auto now = std::chrono::steady_clock::now();
  const double s = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  return s;
}

}  // namespace shakedown::pipeline
