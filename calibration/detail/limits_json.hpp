#pragma once
/// @file
/// The DEM side's JSON fields, shared by the calibration report's "dem_limits"
/// (report_json.cpp) and the sweep report (sweep_report_json.cpp), so that one reader
/// serves both: a number (null when not finite), an onset's estimate, an amplitude's verdict.

#include <nlohmann/json.hpp>

#include <cmath>

#include "calibration/dem_regimes.hpp"
#include "calibration/onset_estimate.hpp"

namespace shakedown::calibration::limits_json {

using json = nlohmann::ordered_json;

/// A number, or null for NaN and ±inf (JSON has neither).
inline json number(double x) {
  return std::isfinite(x) ? json(x) : json(nullptr);
}

inline json estimate(const OnsetEstimate& e) {
  return json{{"placement", to_string(e.placement)},
              {"text", onset_text(e)},
              {"median", number(e.median)},
              {"low", number(e.low)},
              {"high", number(e.high)},
              {"spread_ln", number(e.spread)},
              {"runs", e.runs},
              {"beyond", e.beyond},
              {"samples", e.samples},
              {"amplitude_min", number(e.amplitude_min)},
              {"amplitude_max", number(e.amplitude_max)},
              {"level", number(e.level)},
              {"chi2_quantile", number(e.chi2_quantile)},
              {"threshold", number(e.threshold)},
              {"note", e.note}};
}

/// One amplitude's verdict over its samples.
inline json amplitude_verdict(const AmplitudeVerdict& v) {
  return {{"amplitude", number(v.amplitude)},
          {"regime", to_string(v.regime)},
          {"samples", v.samples},
          {"agreeing", v.agreeing},
          {"counts",
           {{"viscous_shakedown", v.counts[0]},
            {"plastic_shakedown", v.counts[1]},
            {"ratcheting", v.counts[2]},
            {"incremental_collapse", v.counts[3]}}},
          {"rate_mean", number(v.rate_mean)},
          {"rate_std", number(v.rate_std)},
          {"rate_min", number(v.rate_min)},
          {"rate_max", number(v.rate_max)}};
}

}  // namespace shakedown::calibration::limits_json
