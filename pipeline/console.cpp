#include "pipeline/console.hpp"

#include <fmt/format.h>

namespace shakedown::pipeline {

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
