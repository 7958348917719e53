#include "pipeline/option_values.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "common/error.hpp"

namespace shakedown::pipeline {

namespace {

/// The items of a comma-separated list, empty ones included (they are errors).
std::vector<std::string> items_of(const std::string& text) {
  std::vector<std::string> items;
  std::size_t pos = 0;
  while (true) {
    const std::size_t comma = text.find(',', pos);
    items.push_back(text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos));
    if (comma == std::string::npos) return items;
    pos = comma + 1;
  }
}

void require_new_seed(const std::vector<std::uint64_t>& seeds, std::uint64_t seed,
                      const std::string& option) {
  require(std::find(seeds.begin(), seeds.end(), seed) == seeds.end(),
          fmt::format("{}: seed {} is given twice", option, seed));
}

}  // namespace

std::vector<double> parse_numbers(const std::string& text, const std::string& option, double lo,
                                  double hi, const std::string& example) {
  std::vector<double> values;
  for (const std::string& item : items_of(text)) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    require(!item.empty() && end && *end == '\0' && std::isfinite(v) && v >= lo && v <= hi,
            fmt::format("{}: '{}' is not a number in {} … {} (comma-separated list, e.g. {})",
                        option, item, lo, hi, example));
    values.push_back(v);
  }
  return values;
}

std::vector<double> parse_amplitudes(const std::string& text, const std::string& option) {
  return parse_numbers(text, option, 0.0, 100.0, "1e-4,0.01,0.1");
}

void check_amplitudes(const std::vector<double>& amplitudes, const std::string& option) {
  for (const double a : amplitudes)
    require(std::isfinite(a) && a >= 0.0 && a <= 100.0,
            fmt::format("{}: {} is not a number in 0 … 100 (e.g. [1e-4, 0.01, 0.1])", option, a));
}

std::vector<std::uint64_t> parse_seeds(const std::string& text, const std::string& option) {
  auto number = [&](const std::string& item) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(item.c_str(), &end, 10);
    require(!item.empty() && std::isdigit(static_cast<unsigned char>(item[0])) && end &&
                *end == '\0' && errno == 0 && v <= kMaxSeed,
            fmt::format("{}: '{}' is not a whole number in 0 … {} (grains.seed's range; e.g. {} "
                        "1-8)",
                        option, item, kMaxSeed, option));
    return static_cast<std::uint64_t>(v);
  };
  std::vector<std::uint64_t> seeds;
  for (const std::string& item : items_of(text)) {
    const std::size_t dash = item.find('-', 1);
    const std::uint64_t lo = number(item.substr(0, dash));
    const std::uint64_t hi = dash == std::string::npos ? lo : number(item.substr(dash + 1));
    require(
        lo <= hi && hi - lo < 10000,
        fmt::format("{}: range '{}' must go upwards and hold at most 10000 seeds", option, item));
    for (std::uint64_t i = 0; i <= hi - lo; ++i) {  // by count: hi may be the largest seed
      require_new_seed(seeds, lo + i, option);
      seeds.push_back(lo + i);
    }
  }
  return seeds;
}

void check_seeds(const std::vector<std::uint64_t>& seeds, const std::string& option) {
  std::vector<std::uint64_t> seen;
  for (const std::uint64_t seed : seeds) {
    require(seed <= kMaxSeed, fmt::format("{}: seed {} is not in 0 … {} (grains.seed's range)",
                                          option, seed, kMaxSeed));
    require_new_seed(seen, seed, option);
    seen.push_back(seed);
  }
}

std::vector<calibration::Onset> parse_onsets(const std::string& text, const std::string& option) {
  std::vector<calibration::Onset> onsets;
  for (std::string item : items_of(text)) {
    std::replace(item.begin(), item.end(), '_', ' ');
    const auto it = std::find_if(calibration::kOnsets.begin(), calibration::kOnsets.end(),
                                 [&](calibration::Onset o) { return to_string(o) == item; });
    require(it != calibration::kOnsets.end(),
            fmt::format("{}: '{}' is not an onset: give some of plastic_shakedown, ratcheting, "
                        "incremental_collapse, comma-separated",
                        option, item));
    if (std::find(onsets.begin(), onsets.end(), *it) == onsets.end()) onsets.push_back(*it);
  }
  return onsets;
}

}  // namespace shakedown::pipeline
