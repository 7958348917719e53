#include "pipeline/dem_limits_job.hpp"

#include <algorithm>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/printf.h>

#include "calibration/dem_run.hpp"
#include "calibration/ensemble.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"

namespace shakedown::pipeline {

namespace fs = std::filesystem;

std::vector<std::string> dem_run_files(const std::vector<std::string>& inputs,
                                       const std::string& who) {
  std::vector<std::string> files;
  for (const std::string& input : inputs) {
    if (!fs::is_directory(input)) {
      files.push_back(input);
      continue;
    }
    std::vector<std::string> found;
    for (const auto& entry : fs::recursive_directory_iterator(input)) {
      const std::string name = entry.path().filename().string();
      if (!entry.is_regular_file() || !name.starts_with("dem_amp_") ||
          entry.path().extension() != ".h5" || name.find(".checkpoint") != std::string::npos)
        continue;
      found.push_back(entry.path().string());
    }
    // An interrupted run's cycles stand for it only while it has no finished file: a
    // finished run beside the part an earlier attempt left (io::incomplete_path) is that run,
    // not two.
    std::vector<std::string> parts;
    for (const std::string& f : found) parts.push_back(io::incomplete_path(f));
    std::erase_if(found, [&](const std::string& f) {
      return std::find(parts.begin(), parts.end(), f) != parts.end();
    });
    require(!found.empty(), fmt::format("{}: {} holds no run file (dem_amp_*.h5)", who, input));
    std::sort(found.begin(), found.end());
    files.insert(files.end(), found.begin(), found.end());
  }
  return files;
}

calibration::DemLimits run_dem_limits(const DemLimitsJob& job, const Console& console) {
  const std::vector<std::string> files = dem_run_files(job.inputs, "dem limits");
  io::OutputPlan plan;
  for (const std::string& f : files) plan.input(f);
  if (!job.output.empty()) {
    io::check_output_file(job.output);
    plan.file(job.output);
  }
  plan.claim();
  std::vector<calibration::DemRun> runs = calibration::load_dem_runs(files);
  if (job.cycles > 0)
    for (calibration::DemRun& r : runs) r = calibration::first_cycles(r, job.cycles);
  calibration::DemLimits limits = calibration::dem_limits(runs);
  for (const std::string& e : limits.excluded) console.tell(e);
  for (const calibration::AmplitudeInterval& iv : limits.limits)
    console.print(fmt::sprintf("onset of %-21s bracket (%.4g, %.4g]  Δσ₅₀ %s", iv.name, iv.low,
                               iv.high, calibration::onset_text(iv.estimate)));
  if (job.output.empty()) return limits;
  io::write_text_file(job.output, calibration::limits_csv(limits));
  console.tell(fmt::format(
      "wrote {} ({} runs{})", job.output, runs.size(),
      job.cycles > 0 ? fmt::format(", judged on their first {} cycles", job.cycles) : ""));
  return limits;
}

}  // namespace shakedown::pipeline
