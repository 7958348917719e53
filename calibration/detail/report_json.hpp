#pragma once
/// @file
/// report.json: every number of the report, machine-readable (non-finite values → null),
/// from the same data as the document, the answer first ("question", "answer": verdict,
/// onsets from both sides with their uncertainty and agreement, caveats), then the runs,
/// the fit, the DEM and model limits, rates, algorithms, timings and figures.

#include <string>

#include "calibration/report_data.hpp"
#include "calibration/report_plots.hpp"

namespace shakedown::calibration {

/// `figures` may be null (no figures drawn: the JSON then lists none).
std::string render_report_json(const ReportData& data, const ReportFigures* figures);

}  // namespace shakedown::calibration
