#pragma once
/// @file
/// `shakedown fit` as a library call: the fit file's DEM runs read and split into fitting and
/// validation runs, the report folder's names claimed, the fit (and, if asked, the same fit
/// with other optimisers), the DEM's limits, the fitted model's limits and rate curve, and the
/// report folder written. The command line and the Python module both call run_fit(), so a
/// fit file gives the same report from either; the demo's fit is fit_into_report().

#include <string>
#include <utility>
#include <vector>

#include "calibration/dem_run.hpp"
#include "calibration/fit.hpp"
#include "calibration/report.hpp"
#include "pipeline/console.hpp"

namespace shakedown::pipeline {

/// The (global, local) NLopt optimiser pairs `fit --compare-algorithms` runs.
const std::vector<std::pair<std::string, std::string>>& compared_algorithms();

/// One fit, as `shakedown fit` is given it.
struct FitJob {
  calibration::FitSpec spec;  ///< the fit file as read (its overrides and --threads applied)
  std::string fit_file;       ///< where `spec` was read from: no output may be it ("" none)
  /// An earlier fit's report folder (or its report.json) whose best point starts every
  /// fitted parameter (calibration::start_from_report); "" none.
  std::string start_from;
  std::string output;                ///< the report folder; "" writes none
  std::string output_option = "-o";  ///< what `output` is called in messages ("-o", "output")
  int limit_samples = 20;            ///< parameter samples of the model's limits; −1: no limits
  bool compare_algorithms = false;   ///< also fit with every pair of compared_algorithms()
  std::string title;                 ///< the report's title
  std::string command;               ///< how the fit was started, shown in the report
};

/// What run_fit() did.
struct FitOutcome {
  /// The report: report.fit (parameters, misfits, status), report.model, report.dem_limits,
  /// report.model_limits, report.model_rates, the runs, notes and timings.
  calibration::ReportInput report;
  calibration::ReportFiles
      files;  ///< the files written, under their final names (none without output)
  /// The folder the report went to: `output`, or `<output>.incomplete` when the report is not
  /// complete and `output` holds a complete one (kept); "" without output.
  std::string folder;
  bool interrupted = false;  ///< stopped by the console's interrupt: the best point so far
};

/// The fit's part of a report, on runs already read: fits `spec` to `fitting` and judges it on
/// `validation` (fit_model), then with `compare_algorithms` the same fit with every pair of
/// compared_algorithms() (skipped after an interrupt, with a note), the DEM's limits over
/// `runs` (in the order their table lists them) and the model's side (add_model_side with
/// `limit_samples`). Fills report.fit, .model, .algorithms, .dem_limits, .model_limits,
/// .model_rates, notes and timings (laps of `clock`); report.runs must hold the runs.
void fit_into_report(calibration::ReportInput& report, const calibration::FitSpec& spec,
                     const std::vector<calibration::DemRun>& runs,
                     const std::vector<calibration::DemRun>& fitting,
                     const std::vector<calibration::DemRun>& validation, int limit_samples,
                     bool compare_algorithms, const calibration::FitOptions& options,
                     const Console& console, Stopwatch& clock);

/// Runs `job`: applies start_from, reads the runs (a run that stopped without collapsing is
/// fitted over its cycles, left out of the DEM limits, and told as a warning on `console`),
/// claims the report folder's names (io::OutputPlan, against the fit file, the runs and
/// start_from) and stages it before any work, then fit_into_report(), and writes the report
/// (pipeline::commit_report). `options` carries the optimiser's progress and interrupt;
/// `console` the lines, the progress of the later stages and the interrupt that marks the
/// report interrupted. Throws Error for bad input (before any work) and if the report cannot
/// be written; an interrupt is not an error: the outcome holds the best point so far.
FitOutcome run_fit(FitJob job, const calibration::FitOptions& options, const Console& console);

/// The optimiser's progress as the console's progress lines ("fit: evaluation 12 (global):
/// misfit …, best …, elapsed …") and the console's interrupt: the options `shakedown fit`
/// gives run_fit().
calibration::FitOptions console_fit_options(const Console& console);

/// Tells what a finished report says and where it is: its warnings, its summary
/// (calibration::terminal_summary) as the console's answer, the files written, and, when they
/// went elsewhere, that the complete earlier report in `folder` (the -o given) was kept.
/// Returns the exit status a program gives it: 130 interrupted, 1 the fit failed, else 0.
int tell_report(const Console& console, const calibration::ReportInput& report,
                const calibration::ReportFiles& files, const std::string& folder);

}  // namespace shakedown::pipeline
