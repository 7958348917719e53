#pragma once
/// @file
/// An ensemble of DEM samples: the runs of several seeds at the same amplitudes, summed up
/// per amplitude with the mean and spread of each measure and how many samples show each
/// regime (classify_dem_run).

#include <string>
#include <vector>

#include "calibration/dem_regimes.hpp"
#include "calibration/dem_run.hpp"
#include "common/table.hpp"

namespace shakedown::calibration {

/// One row per amplitude (ascending) of the runs given, any number of samples each:
/// samples, mean and sample standard deviation (NaN for one sample) of gamma_final,
/// rate_late, Lambda_late and sliding_max (common/cycle_measures.hpp late_measures), how many runs
/// are quasi-static, and the count of each regime.
Table ensemble_summary(const std::vector<DemRun>& runs);
/// The same with the regimes of `limits` (dem_limits of these runs, matched by file), so that
/// the runs are classified once.
Table ensemble_summary(const std::vector<DemRun>& runs, const DemLimits& limits);

/// The onsets of a sweep (dem_limits) as CSV text, one row per onset (plastic shakedown,
/// ratcheting, incremental collapse), header `name [unit]` like io::write_csv: the bracket
/// between amplitudes of the verdicts (bracket_low, bracket_high; inf: none at or above) with
/// the samples at its ends and how many of them agree (samples_low, agreeing_low, …), and the
/// estimate over every run (onset_estimate.hpp): runs, beyond, samples, placement ("estimated",
/// "above", "below", "between", "not placed"), median (Δσ₅₀, nan unless estimated), low
/// and high (the interval or bound; 0 and inf for an open end), spread_ln (1/β), level,
/// chi2_quantile, threshold (the deviance threshold used) and the estimate as the report
/// writes it. Numbers with 17 significant
/// digits.
std::string limits_csv(const DemLimits& limits);

}  // namespace shakedown::calibration
