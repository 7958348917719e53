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

/// Measures of one run that the ensemble summary averages.
struct RunMeasures {
  double gamma_final = 0.0;  ///< γ_N of the last cycle [1]
  double rate_late = 0.0;    ///< mean dγ/dN over the last quarter of the cycles [1 per cycle]
  double lambda_late = 0.0;  ///< median Λ_N over the last quarter (finite values; NaN if none)
  double sliding_max = 0.0;  ///< largest n_s over all cycles [1]
};

/// The measures of a run's /cycles table (NaN where it has no cycle).
RunMeasures run_measures(const Table& cycles);

/// One row per amplitude (ascending) of the runs given, any number of samples each:
/// samples, mean and sample standard deviation (NaN for one sample) of gamma_final,
/// rate_late, Lambda_late and sliding_max, how many runs are quasi-static, and the count of
/// each regime.
Table ensemble_summary(const std::vector<DemRun>& runs);

}  // namespace shakedown::calibration
