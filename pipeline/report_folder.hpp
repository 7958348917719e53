#pragma once
/// @file
/// Report folders written atomically: staged under `<folder>.partial` (created before any
/// work, so a bad -o fails in a second) and moved into place when complete.

#include <memory>
#include <string>

#include "calibration/report.hpp"
#include "common/output.hpp"

namespace shakedown::pipeline {

/// The staging folder of report folder `dir`; refused (Error) if `dir` is an existing
/// file, or another program writes it.
std::unique_ptr<io::StagedFolder> stage_report_folder(const std::string& dir);

/// Writes the report into the staging folder and moves it into place: a report that fails
/// half-way leaves the earlier one (if any) as it was. Returns the files under their final
/// names.
calibration::ReportFiles commit_report(io::StagedFolder& out,
                                       const calibration::ReportInput& report);

}  // namespace shakedown::pipeline
