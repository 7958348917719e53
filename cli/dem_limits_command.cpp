// `shakedown dem limits`: the onsets of any set of DEM runs, judged on their first N cycles
// (pipeline/dem_limits_job.hpp).
#include <memory>

#include "cli/commands.hpp"
#include "pipeline/dem_limits_job.hpp"

namespace shakedown::cli {

void add_dem_limits_command(CLI::App& dem_app) {
  auto options = std::make_shared<pipeline::DemLimitsJob>();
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
  limits->callback(
      [options] { pipeline::run_dem_limits(*options, console_for("dem", 5.0, false)); });
}

}  // namespace shakedown::cli
