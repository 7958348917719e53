#pragma once
/// @file
/// The main job, `shakedown demo`, as a library call: prepare one sample per seed, sweep the
/// amplitudes on every sample (one run per core), fit the model to the fitting amplitudes'
/// runs, classify the DEM runs per amplitude over the ensemble, compute the model's limits
/// with their spread, and write the report folder.
///
/// Output folder (written as `<folder>.partial` and moved into place at the end; a failure
/// keeps the `.partial`, whose DEM runs took the time, and leaves an earlier folder as it
/// was): report.{html,md,json}, model.toml, plots, fit.toml (the fit file used:
/// `shakedown fit fit.toml` repeats the fit alone), and the DEM runs and samples under dem/
/// (dem/seed_<s>/ per sample when the settings give seeds).

#include <string>

#include "calibration/report.hpp"
#include "pipeline/console.hpp"
#include "pipeline/demo_settings.hpp"

namespace shakedown::pipeline {

struct DemoOptions {
  std::string output;      ///< the report folder (required)
  int jobs = 0;            ///< DEM runs at a time; 0: the settings' jobs, else one per core
  int limit_samples = -1;  ///< −1: the settings' limit_samples
  std::string command;     ///< how the demo was started, shown in the report
};

struct DemoOutcome {
  std::string folder;               ///< the report folder, in place
  calibration::ReportInput report;  ///< what the report shows
  calibration::ReportFiles files;   ///< under their final names
  bool interrupted = false;         ///< stopped by the console's interrupt: best so far
  bool fit_failed = false;
};

/// Runs the demo. Throws Error for bad settings (before any work) and when no fitting run
/// completed two cycles.
DemoOutcome run_demo(const DemoSettings& settings, const DemoOptions& options,
                     const Console& console);

}  // namespace shakedown::pipeline
