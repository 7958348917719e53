#include "pipeline/report_folder.hpp"

#include <filesystem>

#include <fmt/format.h>

#include "common/error.hpp"

namespace shakedown::pipeline {

namespace fs = std::filesystem;

std::unique_ptr<io::StagedFolder> stage_report_folder(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(dir, ec)) && !fs::is_directory(dir, ec))
    throw Error(
        fmt::format("-o {} is an existing file, not a report folder; give another -o", dir));
  return std::make_unique<io::StagedFolder>(dir);
}

calibration::ReportFiles commit_report(io::StagedFolder& out,
                                       const calibration::ReportInput& report) {
  calibration::ReportFiles files = calibration::write_report(out.staging(), report);
  out.commit();
  const auto final_name = [&](std::string& path) {
    if (!path.empty()) path = (fs::path(out.folder()) / fs::path(path).filename()).string();
  };
  final_name(files.markdown);
  final_name(files.html);
  final_name(files.json);
  final_name(files.model);
  for (std::string& p : files.plots) final_name(p);
  return files;
}

}  // namespace shakedown::pipeline
