#pragma once
/// @file
/// The report's figures, drawn by gnuplot from the report's data (report_data.hpp):
///   regime_map.svg       the answer's figure: |dγ/dN| of the DEM against Δσ, one point per
///                        amplitude (the ensemble's mean, a bar from its smallest to its
///                        largest sample, one series per verdict), the fitted model's curve,
///                        the DEM's onset intervals shaded, the model's limits dashed;
///   misfit_vs_time.svg   the fit's misfit against run time;
///   misfit_algorithms.svg  best misfit per optimiser pair (--compare-algorithms);
///   per amplitude        loops_<tag>.svg (q–γ, DEM solid and model dashed, first cycles
///                        and the last, of the amplitude's first sample), gamma_N_<tag>.svg
///                        and Lambda_N_<tag>.svg (every sample's points and the model's line).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calibration/report_data.hpp"

namespace shakedown::calibration {

struct ReportFigure {
  std::string image;  ///< file name in the report folder
  std::string caption;
};

/// The figures of one amplitude of the sweep.
struct AmplitudeFigures {
  double amplitude = 0.0;
  std::string heading;  ///< "Δσ = 0.1 (fitting, DEM: ratcheting, 3 samples)"
  std::vector<ReportFigure> figures;
};

struct ReportFigures {
  std::optional<ReportFigure> regime_map, progress, algorithms;
  std::vector<AmplitudeFigures> amplitudes;  ///< ascending
  double seconds = 0.0;                      ///< wall time spent drawing
};

/// Draws every figure into `dir`; a figure gnuplot cannot draw is left out with a warning
/// in `files.warnings`; every SVG written is listed in `files.plots`.
ReportFigures draw_report_figures(const ReportData& data, const std::filesystem::path& dir,
                                  ReportFiles& files);

}  // namespace shakedown::calibration
