#pragma once
/// @file
/// The report of a finished DEM sweep folder (calibration/sweep_report.hpp), as `shakedown
/// dem report SWEEP_DIR [-o REPORT_DIR]` and `dem sweep … --report` write it: the folder's
/// run files found and read, the report written into a staged report folder of kind
/// kSweepReport (pipeline/report_folder.hpp) and moved into place, so a report never
/// replaces anything but an empty folder or an earlier sweep report, and a failure leaves
/// nothing under the final name.

#include <string>
#include <vector>

#include "calibration/sweep_report.hpp"

namespace shakedown::pipeline {

/// The run files of a sweep folder, as `dem sweep` lays them out (docs/reference.md "Sweep
/// folder"): `<folder>/dem_amp_<Δσ>.h5` for one sample, `<folder>/seed_<s>/dem_amp_<Δσ>.h5`
/// for an ensemble (both are read when both are there), in name order.
struct SweepFolderRuns {
  std::vector<std::string> finished;  ///< complete or collapsed runs
  /// Sentences on the files not reported on: runs that stopped early or were interrupted
  /// (/meta complete = 0, not collapsed), `.incomplete.h5` results kept beside a finished
  /// one, checkpoints of runs with no finished file (a sweep in progress or interrupted).
  std::vector<std::string> notes;
};

/// Finds the runs of sweep folder `folder`. Throws Error (bad input, exit 2) naming the folder
/// if it is not a folder, holds no run file, or no finished run; or naming a file that is not
/// a DEM run file.
SweepFolderRuns find_sweep_runs(const std::string& folder);

/// Where a sweep folder's report goes unless told: `<folder>/report`.
std::string default_sweep_report_folder(const std::string& folder);

/// Checks, before any work, that `report_folder` may be written as a sweep report (missing,
/// empty, or an earlier sweep report; not holding the sweep's runs or the working folder):
/// `dem sweep --report` calls it before the sweep starts. Throws Error (exit 2).
void check_sweep_report_folder(const std::string& sweep_folder, const std::string& report_folder);

/// Reads the finished runs of `sweep_folder`, writes their report into `report_folder`
/// (staged, then moved into place) and returns its files under their final names. Nothing is
/// written when the folder is not a finished sweep or the report folder holds anything else.
calibration::SweepReportFiles write_sweep_report_folder(const std::string& sweep_folder,
                                                        const std::string& report_folder,
                                                        const std::string& command);

}  // namespace shakedown::pipeline
