#pragma once
/// @file
/// An ensemble of DEM samples: the runs of several seeds at the same amplitudes, summed up
/// per amplitude with the mean and spread of each measure and how many samples show each
/// regime (classify_dem_run).

#include <string>
#include <vector>

#include "calibration/dem_run.hpp"
#include "common/table.hpp"

namespace shakedown::calibration {

/// One row per amplitude (ascending) of the runs given, any number of samples each:
/// samples, mean and sample standard deviation (NaN for one sample) of gamma_final,
/// rate_late, Lambda_late and sliding_max (common/cycle_measures.hpp late_measures), how many runs
/// are quasi-static, and the count of each regime.
Table ensemble_summary(const std::vector<DemRun>& runs);

}  // namespace shakedown::calibration
