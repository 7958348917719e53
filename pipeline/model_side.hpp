#pragma once
/// @file
/// The model's side of a report after a fit: its shakedown limits with their spread over
/// parameter samples, and its ratcheting rate over the sweep's range of Δσ.

#include "calibration/fit.hpp"
#include "calibration/report.hpp"
#include "pipeline/console.hpp"

namespace shakedown::pipeline {

/// Adds `report.model_limits` (when samples ≥ 0) and `report.model_rates` (40 amplitudes,
/// log-spaced from a third of the smallest run's Δσ to twice the largest's) on the path of
/// `report.runs.front()`, and their timings. A failed fit or an interrupt skips them with a
/// note in the report instead.
void add_model_side(const calibration::FitSpec& spec, const calibration::FitResult& fit,
                    int samples, calibration::ReportInput& report, const Console& console,
                    Stopwatch& clock);

}  // namespace shakedown::pipeline
