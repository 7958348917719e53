#pragma once
/// @file
/// `shakedown dem limits` as a library call: the onsets of any set of DEM runs (files, or the
/// folders a sweep wrote), judged on all their cycles or on their first N, as the console's
/// answer and, if asked, as a CSV file with sweep_limits.csv's columns.

#include <string>
#include <vector>

#include "calibration/dem_regimes.hpp"
#include "pipeline/console.hpp"

namespace shakedown::pipeline {

/// The run files named: a file as it is, a folder as every dem_amp_*.h5 under it (a sweep,
/// an ensemble's seed_<s>/ folders; no checkpoint), in name order, so that a table does not
/// depend on the file system's order; an interrupted run's part (dem_amp_*.incomplete.h5)
/// only where its finished file is missing. Throws Error naming `who` (the caller, e.g. "dem
/// limits") and a folder that holds no run file.
std::vector<std::string> dem_run_files(const std::vector<std::string>& inputs,
                                       const std::string& who);

/// The runs `shakedown dem limits` judges and where its table goes.
struct DemLimitsJob {
  std::vector<std::string> inputs;  ///< run files, or folders of them (dem_run_files)
  int cycles = 0;                   ///< judge each run on its first N cycles; 0: all it has
  std::string output;               ///< the table as CSV; "" none
};

/// The DEM limits over the job's runs: the runs excluded told on `console`, each onset's
/// bracket and Δσ₅₀ its answer, the table written to `output`. Throws Error for bad input (a
/// file that is not a run, runs that are not comparable, an output that is an input).
calibration::DemLimits run_dem_limits(const DemLimitsJob& job, const Console& console);

}  // namespace shakedown::pipeline
