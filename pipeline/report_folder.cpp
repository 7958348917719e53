#include "pipeline/report_folder.hpp"

#include <filesystem>

#include "calibration/fit.hpp"

namespace shakedown::pipeline {

namespace fs = std::filesystem;

std::unique_ptr<io::StagedFolder> stage_report_folder(const std::string& dir,
                                                      const std::string& kind) {
  return std::make_unique<io::StagedFolder>(dir, kind);
}

bool report_complete(const calibration::ReportInput& report) {
  return !report.interrupted &&
         !(report.fit && report.fit->status == calibration::FitStatus::failed);
}

calibration::ReportFiles commit_report(io::StagedFolder& out,
                                       const calibration::ReportInput& report) {
  calibration::ReportFiles files = calibration::write_report(out.staging(), report);
  const std::string folder = out.commit(report_complete(report));
  const auto final_name = [&](std::string& path) {
    if (!path.empty()) path = (fs::path(folder) / fs::path(path).filename()).string();
  };
  final_name(files.markdown);
  final_name(files.html);
  final_name(files.json);
  final_name(files.model);
  for (std::string& p : files.plots) final_name(p);
  return files;
}

}  // namespace shakedown::pipeline
