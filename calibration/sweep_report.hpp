#pragma once
/// @file
/// The DEM sweep's own report, for a reader who runs the DEM without fitting a model: what
/// `shakedown dem report SWEEP_DIR` and `dem sweep … --report` write into a folder. Like the
/// calibration report (report.hpp) it answers first: the onsets of plastic shakedown,
/// ratcheting (the shakedown limit) and incremental collapse as estimates — Δσ₅₀ with its
/// 90 % interval, or a bound (onset_estimate.hpp) — beside the bracket between the
/// amplitudes' verdicts, and the figure of every run's regime with the onsets' bands. Then
/// the views a granular-physics reader expects, one figure each (sweep_report_plots.cpp):
///
///   onsets.svg            every run's regime against Δσ (a row per regime, a point per run,
///                         the samples side by side), each onset drawn between the two rows it
///                         separates: its 90 % interval shaded with Δσ₅₀ a line, a bound a
///                         half-band with an arrow, a "between" a lighter band;
///   gamma_N.svg           the permanent shear strain γ_N against the cycle N, a line per run
///                         coloured by amplitude (log γ);
///   rate_vs_gamma.svg     Δγ/ΔN against γ_N, log–log: the strain-rate view of post-compaction
///                         (falling rate), ratcheting (a steady one) and incremental collapse
///                         (a rate that does not fall);
///   Lambda.svg            Λ_N of every cycle and Λ_F (each run's mean over its tail) against
///                         Δσ, log–log, with the power law fitted above the onset of plastic
///                         shakedown (power_law.hpp) and the viscous plateau below it;
///   sliding_fraction.svg  n_s (the largest fraction of sliding contacts in the cycle) against
///                         N, a line per run, with the classification's viscous-shakedown
///                         threshold;
///   arctan.svg            the post-compaction fits γ_N = a arctan(b N + c) + d collapsed onto
///                         one curve: (γ_N − d)/a against b N + c, with arctan itself.
///
/// Then the tables: the verdict per amplitude, each sample's own onsets (an ensemble), every
/// run's regime with its evidence, the arctan fits, the files read. The numbers are those of
/// `sweep_limits.csv` (the same dem_limits over the same runs, default classification).
///
/// Files: report.html (self-contained: every SVG inlined), report.md (the same document,
/// figures as links), report.json (every number, non-finite values → null, the answer
/// first), and each figure's SVG with its gnuplot script (`*.svg.gp`, data inline).
/// Conventions: compression positive, γ = ε_2 − ε_1 with ε_i = (L_i0 − L_i)/L_i0 from the
/// state at P0; Δσ relative to P0; Λ, n_s and strains dimensionless.

#include <string>
#include <vector>

#include "calibration/dem_run.hpp"

namespace shakedown::calibration {

/// What a sweep report shows.
struct SweepReportInput {
  std::string title = "DEM sweep report";
  std::string folder;   ///< the sweep folder the runs were read from (shown verbatim)
  std::string command;  ///< how the report was made (command line), shown verbatim
  /// The sweep's finished runs (complete or collapsed; one that stopped early is left out of
  /// the limits and named), from one scene: load_dem_runs checks they are comparable.
  std::vector<DemRun> runs;
  /// Sentences shown with the answer: files of the folder not used and why (runs that are
  /// not finished, checkpoints of runs in progress or interrupted).
  std::vector<std::string> notes;
};

/// What write_sweep_report produced.
struct SweepReportFiles {
  std::string markdown, html, json;   ///< paths
  std::vector<std::string> plots;     ///< SVG files written
  std::vector<std::string> warnings;  ///< figures that could not be drawn, and why
  std::string answer;                 ///< the answer's sentence (for the terminal)
};

/// Writes the report into `directory` (created if needed; callers stage it, see
/// pipeline/sweep_report.hpp). Throws Error for no runs, runs dem_limits cannot classify, or
/// a file that cannot be written; a figure gnuplot cannot draw is a warning (its numbers are
/// in the tables).
SweepReportFiles write_sweep_report(const std::string& directory, const SweepReportInput& input);

/// The report's JSON text without its figures (report.json lists the figures drawn).
std::string sweep_report_json(const SweepReportInput& input);

}  // namespace shakedown::calibration
