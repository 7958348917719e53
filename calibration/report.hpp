#pragma once
/// @file
/// The calibration report: what `shakedown fit`, `compare` and `calibrate` write into a folder.
/// It answers first: the question, the shakedown limits from both sides with their
/// uncertainty and whether they agree, how far the fit can be trusted, and the regime map;
/// tables and per-amplitude plots follow (report_sections.hpp).
///
/// The parts: report_data (one walk over the input), report_plots (the figures),
/// report_sections (the document), report_document (Markdown and HTML), report_json; the
/// model's rate curve is a simulation and lives in model_rates.hpp.
///
///   report.md    tables (parameters with standard errors, correlations, misfit per run and
///                measure, DEM regimes, limits from both sides, algorithms, timings) and the
///                plots as image links;
///   report.html  the same document, self-contained: every SVG is inlined;
///   report.json  every number of the report, machine-readable (non-finite values → null);
///   model.toml   the model compared (the fitted one), readable by `shakedown model run`;
///   *.svg        the plots, each with its gnuplot script `*.svg.gp` (data inline, so a figure
///                can be restyled or rendered as PNG by hand: `set terminal pngcairo`).
///
/// Plots (report_plots.hpp): the regime map; per amplitude, q against γ for a few cycles
/// (DEM solid, model dashed), γ_N and Λ_N against N (every sample's points, the model's
/// line); the fit's misfit against run time, and per algorithm with --compare-algorithms.
///
/// All rendering is here (not in the CLI) so that a test can build a ReportInput from
/// hand-made data and check the files.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calibration/dem_run.hpp"
#include "calibration/fit.hpp"
#include "calibration/model_rates.hpp"
#include "calibration/reference_limits.hpp"
#include "calibration/regimes.hpp"
#include "plasticity/model.hpp"

namespace shakedown::calibration {

/// Everything a report shows. Only `runs` is required; the optional parts give their
/// sections and plots when present.
struct ReportInput {
  std::string title = "Calibration report";
  std::string command;             ///< how the report was made (command line), shown verbatim
  bool interrupted = false;        ///< Ctrl-C: the results are the best so far
  std::vector<std::string> notes;  ///< sentences shown at the top (skipped steps, warnings)

  std::vector<DemRun> runs;  ///< every DEM run shown, fitting and validation
  /// The model against each run (matched to `runs` by file). Empty with a fit: the fit's
  /// `fitting` and `validation` comparisons are used.
  std::vector<RunComparison> comparisons;
  plasticity::ModelParameters model;  ///< the model compared (fitted or given)
  std::optional<FitSpec> spec;        ///< parameter definitions (fitted or fixed, bounds)
  std::optional<FitResult> fit;
  std::vector<AlgorithmComparison> algorithms;  ///< --compare-algorithms
  std::optional<DemLimits> dem_limits;
  /// A larger sweep's onsets (the calibration study's): the answer says how the DEM's
  /// intervals here compare with them.
  std::optional<ReferenceLimits> reference;
  std::optional<ModelLimits> model_limits;
  std::vector<RatePoint> model_rates;  ///< the model's curve of the rate plot

  /// Wall-clock seconds per phase ("preparation", "DEM sweep", "fit", …), in order.
  std::vector<std::pair<std::string, double>> timings;
  int loop_cycles = 3;  ///< cycles drawn per loop plot: 1, 2, …, and the last
};

/// What write_report produced.
struct ReportFiles {
  std::string markdown, html, json, model;  ///< paths
  std::vector<std::string> plots;           ///< SVG files written
  std::vector<std::string> warnings;        ///< plots that could not be drawn, and why
};

/// Writes the report into `directory` (created if needed). Throws Error if a file cannot
/// be written; a plot gnuplot cannot draw is a warning (the numbers are in the tables).
ReportFiles write_report(const std::string& directory, const ReportInput& input);

/// The report's JSON text (what report.json holds).
std::string report_json(const ReportInput& input);

/// The short terminal summary: parameters with uncertainty, misfit on the fitting and
/// validation runs, limits from both sides, time spent.
std::string terminal_summary(const ReportInput& input);

}  // namespace shakedown::calibration
