// `shakedown dem limits`: the onsets of any set of DEM runs, judged on their first N cycles.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "calibration/dem_regimes.hpp"
#include "calibration/dem_run.hpp"
#include "calibration/ensemble.hpp"
#include "cli/commands.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"

namespace shakedown::cli {

namespace {

namespace fs = std::filesystem;

struct LimitsOptions {
  std::vector<std::string> inputs;
  int cycles = 0;
  std::string output;
};

/// The run files named: a file as it is, a folder as every dem_amp_*.h5 under it (a sweep,
/// an ensemble's seed_<s>/ folders), sorted so that the table does not depend on the
/// file system's order.
std::vector<std::string> run_files(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const std::string& input : inputs) {
    if (!fs::is_directory(input)) {
      files.push_back(input);
      continue;
    }
    std::vector<std::string> found;
    for (const auto& entry : fs::recursive_directory_iterator(input)) {
      const std::string name = entry.path().filename().string();
      if (entry.is_regular_file() && name.rfind("dem_amp_", 0) == 0 &&
          entry.path().extension() == ".h5" && name.find(".checkpoint") == std::string::npos)
        found.push_back(entry.path().string());
    }
    require(!found.empty(), fmt::format("dem limits: {} holds no run file (dem_amp_*.h5)", input));
    std::sort(found.begin(), found.end());
    files.insert(files.end(), found.begin(), found.end());
  }
  return files;
}

void limits_command(const LimitsOptions& o) {
  const std::vector<std::string> files = run_files(o.inputs);
  io::OutputPlan plan;
  for (const std::string& f : files) plan.input(f);
  if (!o.output.empty()) {
    io::check_output_file(o.output);
    plan.file(o.output);
  }
  plan.claim();
  std::vector<calibration::DemRun> runs = calibration::load_dem_runs(files);
  if (o.cycles > 0)
    for (calibration::DemRun& r : runs) r = calibration::first_cycles(r, o.cycles);
  const calibration::DemLimits limits = calibration::dem_limits(runs);
  for (const std::string& e : limits.excluded)
    std::fprintf(stderr, "shakedown dem: %s\n", e.c_str());
  for (const calibration::AmplitudeInterval& iv : limits.limits)
    std::printf("onset of %-21s bracket (%.4g, %.4g]  Δσ₅₀ %s\n", iv.name.c_str(), iv.low, iv.high,
                calibration::onset_text(iv.estimate).c_str());
  if (o.output.empty()) return;
  io::write_text_file(o.output, calibration::limits_csv(limits));
  std::fprintf(
      stderr, "shakedown dem: wrote %s (%zu runs%s)\n", o.output.c_str(), runs.size(),
      o.cycles > 0 ? fmt::format(", judged on their first {} cycles", o.cycles).c_str() : "");
}

}  // namespace

void add_dem_limits_command(CLI::App& dem_app) {
  auto options = std::make_shared<LimitsOptions>();
  auto* limits = dem_app.add_subcommand(
      "limits", "the onsets of DEM runs (files or sweep folders), as dem sweep writes them");
  limits->add_option("runs", options->inputs, "run files, or folders of them (a sweep)")
      ->required()
      ->check(CLI::ExistingPath);
  limits
      ->add_option("--cycles", options->cycles,
                   "judge each run on its first N cycles (default: all it has)")
      ->check(CLI::Range(1, 100'000'000));
  limits->add_option("-o,--output", options->output,
                     "also write the table (sweep_limits.csv's columns) to this CSV file");
  limits->callback([options] { limits_command(*options); });
}

}  // namespace shakedown::cli
