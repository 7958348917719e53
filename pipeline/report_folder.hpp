#pragma once
/// @file
/// Report folders written atomically: staged under `<folder>.partial` (created before any
/// work, so a bad -o fails in a second) and moved into place when written. A report folder
/// is of a kind (kFitReport, …, io::StagedFolder's marker) and replaces only an empty folder
/// or a report of its kind; a report that is not complete (interrupted, or its fit failed)
/// never replaces a complete one: it goes to `<folder>.incomplete`.

#include <memory>
#include <string>

#include "calibration/report.hpp"
#include "common/output.hpp"

namespace shakedown::pipeline {

/// The kinds of report folder the program writes.
inline constexpr const char* kFitReport = "fit";
inline constexpr const char* kCompareReport = "compare";
inline constexpr const char* kDemoReport = "demo";
inline constexpr const char* kSweepReport = "dem sweep";

/// The staging folder of report folder `dir` of `kind`; refused (Error) if `dir` holds
/// anything but an empty folder or a report of that kind, or another program writes it.
std::unique_ptr<io::StagedFolder> stage_report_folder(const std::string& dir,
                                                      const std::string& kind);

/// A report is complete unless it was interrupted or its fit failed.
bool report_complete(const calibration::ReportInput& report);

/// Writes the report into the staging folder and moves it into place (to
/// out.destination(report_complete(report))): a report that fails half-way leaves the
/// earlier one (if any) as it was. Returns the files under their final names.
calibration::ReportFiles commit_report(io::StagedFolder& out,
                                       const calibration::ReportInput& report);

}  // namespace shakedown::pipeline
