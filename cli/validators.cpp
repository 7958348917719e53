// Number checks for command-line options, with compact ranges in the messages (CLI11's own
// print their bounds with %f: `--p0 inf` gave a 309-digit range).
#include <cmath>
#include <cstdlib>
#include <string>

#include <fmt/format.h>

#include "cli/commands.hpp"

namespace shakedown::cli {

namespace {

/// The number `text` holds, or NaN if it is not one (trailing text, empty).
double parsed(const std::string& text, bool* ok) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  *ok = !text.empty() && end != nullptr && *end == '\0';
  return v;
}

}  // namespace

CLI::Validator number_in(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) -> std::string {
        bool ok = false;
        const double v = parsed(text, &ok);
        if (ok && std::isfinite(v) && v >= lo && v <= hi) return {};
        return fmt::format("{} is not a number in {:g} … {:g}", text, lo, hi);
      },
      fmt::format("NUMBER in [{:g}, {:g}]", lo, hi));
}

CLI::Validator positive_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        bool ok = false;
        const double v = parsed(text, &ok);
        if (ok && std::isfinite(v) && v > 0.0) return {};
        return fmt::format("{} is not a finite number > 0", text);
      },
      "NUMBER > 0");
}

}  // namespace shakedown::cli
