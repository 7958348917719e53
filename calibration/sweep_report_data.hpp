#pragma once
/// @file
/// The sweep report's one walk over its runs (internal to sweep_report*.cpp): the limits
/// (dem_limits, as `sweep_limits.csv` has them), every run matched to its classification,
/// with its sample, its amplitude's colour and label, the power law of Λ_F, the question and
/// the answer. The document, the figures and the JSON are all rendered from it.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calibration/dem_regimes.hpp"
#include "calibration/power_law.hpp"
#include "calibration/sweep_report.hpp"

namespace shakedown::calibration {

/// One run as the report shows it.
struct SweepRunView {
  const DemRun* run = nullptr;
  const DemClassification* classification = nullptr;  ///< null: left out of the limits
  std::size_t amplitude = 0;                          ///< index into SweepReportData::amplitudes
  std::size_t sample = 0;  ///< index into SweepReportData::seeds (0 without seeds)
  std::string name;        ///< "seed_2/dem_amp_0.1.h5" or "dem_amp_0.1.h5"
};

struct SweepReportData {
  const SweepReportInput* input = nullptr;
  DemLimits limits;
  LambdaPowerLaw lambda;
  std::vector<SweepRunView> runs;   ///< by amplitude, then seed
  std::vector<double> amplitudes;   ///< distinct Δσ of the runs, ascending
  std::vector<std::string> colors;  ///< one per amplitude: a sequential palette, low to high
  std::vector<std::int64_t> seeds;  ///< distinct sample seeds, ascending (−1: unknown)
  bool ensemble = false;            ///< several samples at some amplitude
  std::string stress_unit, time_unit;
  double p0 = 0.0, period = 0.0;
  int cycles_min = 0, cycles_max = 0;
  std::string question;            ///< with the loading and what was run
  std::string answer;              ///< one paragraph: the three onsets, the shakedown limit first
  std::vector<std::string> notes;  ///< the input's, then runs left out, inversions
  std::vector<std::string> rate_dependent;  ///< runs whose loops fail the quasi-static test (names)
};

/// Walks `input` once; throws Error as write_sweep_report does. The result points into
/// `input`, which must outlive it.
SweepReportData sweep_report_data(const SweepReportInput& input);

/// The largest RMS residual of an arctan fit, over the strain its window covers, that the
/// report draws as the law (ArctanFit::rms_relative): a tenth of the strain is the scatter of
/// the DEM's single cycles in a short window, more is a curve the law does not describe.
inline constexpr double kArctanShownRms = 0.1;

/// "Δσ₅₀ = 0.2315 (90 %: 0.1702 … 0.3148)", "Δσ₅₀ > 0.5", "Δσ₅₀ between 0.3 and 0.7",
/// "not placed by the runs".
std::string onset_phrase(const OnsetEstimate& estimate);

/// The colour of each regime's points, and of each onset's band and line (the onset's
/// colour is that of the regime it begins).
std::string regime_color(DemRegime regime);
std::string onset_band_color(Onset onset);
std::string onset_line_color(Onset onset);

struct SweepFigure {
  std::string image;  ///< file name in the report folder
  std::string caption;
  std::string what;  ///< "onsets", "gamma_N", … (report.json's key for it)
};

/// The figures drawn, each absent when it has nothing to show (its reason in `files`'
/// warnings or in the document).
struct SweepFigures {
  std::optional<SweepFigure> onsets, gamma, rate, lambda, sliding, arctan;
  [[nodiscard]] std::vector<const SweepFigure*> all() const;
};

/// Draws every figure into `dir`; a figure gnuplot cannot draw is left out with a warning
/// in `files.warnings`; every SVG written is listed in `files.plots`.
SweepFigures draw_sweep_figures(const SweepReportData& data, const std::filesystem::path& dir,
                                SweepReportFiles& files);

/// report.json's text; `figures` may be null (none listed).
std::string render_sweep_json(const SweepReportData& data, const SweepFigures* figures);

}  // namespace shakedown::calibration
