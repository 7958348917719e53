#pragma once
/// @file
/// The report's document (report_document.hpp) from its data and figures, in the order a
/// reader wants it: the answer first (the question; the limits from both sides with their
/// uncertainty, whether they agree; how far the fit can be trusted; the regime map), then
/// the DEM runs, the fit, the misfit, the per-run regimes, the model's other limits, the
/// plots per amplitude, the time spent and the fitted model.

#include "calibration/report_data.hpp"
#include "calibration/report_document.hpp"
#include "calibration/report_plots.hpp"

namespace shakedown::calibration {

Document report_document(const ReportData& data, const ReportFigures& figures);

/// The answer's table: one row per onset (the header is answer_header()).
std::vector<std::vector<std::string>> answer_rows(const ReportData& data);
std::vector<std::string> answer_header();

}  // namespace shakedown::calibration
