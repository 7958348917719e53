#pragma once
/// @file
/// `shakedown compare` as a library call: one DEM run and a given model (no fit) overlaid in
/// a report folder of kind kCompareReport, with the misfit per measure — under the default
/// weights and the run's own scales, or as the fit of a fit file gives it to that run (its
/// weights, loops, first_cycle and the scales of the set the run belongs to).

#include <string>

#include "calibration/report.hpp"
#include "pipeline/console.hpp"

namespace shakedown::pipeline {

/// A comparison as `shakedown compare` is given it.
struct CompareJob {
  std::string dem_file;    ///< the DEM run (.h5)
  std::string model_file;  ///< the model (TOML), in the run's units
  /// A fit file, one of whose runs or validation runs `dem_file` is: the misfit is the one its
  /// fit gives the run; "" the default weights and the run's own scales.
  std::string fit_file;
  std::string output;   ///< the report folder; "" compare_report
  std::string command;  ///< how the comparison was started, shown in the report
};

/// What run_compare() did.
struct CompareOutcome {
  calibration::ReportInput report;
  calibration::ReportFiles files;  ///< under their final names
  std::string folder;              ///< the report folder asked for, without a trailing slash
};

/// Runs the model along the run's path, compares, and writes the report folder (staged before
/// any work, moved into place at the end). The console's interrupt stops the model run and
/// marks the report interrupted. Throws Error for bad input before any work: files that
/// cannot be read, units that differ, a run that is not one of the fit file's.
CompareOutcome run_compare(const CompareJob& job, const Console& console);

}  // namespace shakedown::pipeline
