#pragma once
/// @file
/// The values of the options that name several things at once — `--amplitudes 1e-4,0.01`,
/// `--seeds 1-8`, `--refine-onsets ratcheting`, `--time-step-factors 0.05,0.025` — parsed and
/// checked once, for the command line and the Python module. Each throws Error (bad input)
/// naming the option, the item that is wrong and what is allowed, with an example.

#include <cstdint>
#include <string>
#include <vector>

#include "calibration/dem_regimes.hpp"

namespace shakedown::pipeline {

/// A comma-separated list of finite numbers in [lo, hi], in the order given ("0.05,0.025").
/// `example` is shown in the message ("--time-step-factors: 'x' is not a number in 1e-06 …
/// 0.2 (comma-separated list, e.g. 0.05,0.025)").
std::vector<double> parse_numbers(const std::string& text, const std::string& option, double lo,
                                  double hi, const std::string& example);

/// The amplitudes Δσ of a sweep [1]: a list of numbers in 0 … 100 ("1e-4,0.01,0.1").
std::vector<double> parse_amplitudes(const std::string& text,
                                     const std::string& option = "--amplitudes");
/// Checks amplitudes given as numbers (the Python module's sweep) as parse_amplitudes does.
void check_amplitudes(const std::vector<double>& amplitudes, const std::string& option);

/// The largest seed of a sample: grains.seed's range, 0 … 2⁶³ − 1.
constexpr std::uint64_t kMaxSeed = 9223372036854775807ULL;

/// Seeds of an ensemble: whole numbers and upward ranges, comma-separated ("1-8", "3",
/// "1,4,9", "2-4,10"), each in 0 … kMaxSeed, a range of at most 10000, none given twice; in
/// the order given.
std::vector<std::uint64_t> parse_seeds(const std::string& text,
                                       const std::string& option = "--seeds");
/// Checks seeds given as numbers (the Python module's sweep) as parse_seeds does: each in
/// 0 … kMaxSeed, none given twice.
void check_seeds(const std::vector<std::uint64_t>& seeds, const std::string& option);

/// Onsets a refinement narrows, by name with `_` for a space, comma-separated
/// ("ratcheting,incremental_collapse"); each once, in the order first given.
std::vector<calibration::Onset> parse_onsets(const std::string& text,
                                             const std::string& option = "--refine-onsets");

}  // namespace shakedown::pipeline
