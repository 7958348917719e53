// `shakedown model …`: run the nested-surface model along a path, find its shakedown
// limits, and measure its integrators' error against run time; each a call of pipeline/.
#include <memory>

#include "cli/commands.hpp"
#include "pipeline/model_jobs.hpp"

namespace shakedown::cli {

void add_model_commands(CLI::App& app) {
  auto* model_app = app.add_subcommand("model", "nested-surface kinematic-hardening model");
  model_app->require_subcommand(1);
  auto options = std::make_shared<pipeline::ModelJob>();
  auto common = [options](CLI::App* sub, bool with_path) {
    sub->add_option("model", options->model_file, "TOML model file")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("--set", options->overrides,
                    "override a model key, e.g. --set elasticity.shear_modulus=200 (repeatable)");
    CLI::Option* path = nullptr;
    CLI::Option* amplitude = nullptr;
    if (with_path) {
      path = sub->add_option("--path", options->path_file,
                             "path file: TOML with a [path] table, or a DEM run (.h5) whose "
                             "applied path is rebuilt; default: the DEM loading from "
                             "--p0/--amplitude/--period");
      amplitude =
          sub->add_option("--amplitude", options->amplitude, "relative amplitude Delta sigma")
              ->check(number_in(0.0, 100.0));
      sub->add_option("--cycles", options->cycles, "number of cycles (1 … 10000000)")
          ->check(CLI::Range(1, 10'000'000));
    }
    CLI::Option* p0 =
        sub->add_option("--p0", options->p0, "confining pressure P0 of the DEM path [stress]")
            ->check(positive_number());
    CLI::Option* period = sub->add_option("--period", options->period, "load period [time]")
                              ->check(positive_number());
    // A path file gives its own amplitude, pressure and period: these options would be
    // silently ignored beside it.
    if (path)
      for (CLI::Option* o : {amplitude, p0, period}) path->excludes(o);
    sub->add_option("--integrator", options->integrator,
                    "exact, cvode-bdf or cvode-adams (default: exact where it applies)");
    sub->add_option("--rtol", options->rtol, "CVODE relative tolerance (default 1e-8)");
    sub->add_option("--atol", options->atol, "CVODE absolute tolerance on strains (default 1e-12)");
    sub->add_flag("-q,--quiet", options->quiet, "no progress output");
  };
  auto* run = model_app->add_subcommand("run", "run the model along a stress or strain path");
  common(run, true);
  run->add_option("--samples", options->samples, "history rows per cycle (0: cycles only)");
  run->add_option("-o,--output", options->output, "HDF5 output (default: <model>_run.h5)");
  run->add_flag("--csv", options->csv, "also write <output>_history.csv and _cycles.csv");
  run->callback([options] {
    set_exit_status(
        pipeline::run_model(*options, console_for("model", 5.0, options->quiet)).exit_status);
  });

  auto* limits = model_app->add_subcommand(
      "limits", "shakedown limits of the model on the DEM path: bisection in Delta sigma");
  common(limits, false);
  limits->add_option("--min", options->amplitude_min, "smallest Delta sigma searched (1e-8)")
      ->check(positive_number());
  limits->add_option("--max", options->amplitude_max, "largest Delta sigma searched (10)")
      ->check(positive_number());
  limits
      ->add_option("--tolerance", options->limit_tolerance,
                   "relative width of each limit's bracket (1e-3)")
      ->check(number_in(1e-12, 0.5));
  limits
      ->add_option("--max-cycles", options->max_cycles,
                   "most cycles run to classify one amplitude (3 … 1000000; 640)")
      ->check(CLI::Range(3, 1'000'000));
  limits->add_option("-o,--output", options->output, "CSV of every amplitude classified");
  limits->callback([options] {
    pipeline::run_model_limits(*options, console_for("model limits", 5.0, options->quiet));
  });

  auto* accuracy = model_app->add_subcommand(
      "accuracy", "error of gamma_N and loop dissipation against run time, every integrator");
  common(accuracy, true);
  accuracy->add_option("-o,--output", options->output, "output folder (default: model_accuracy)");
  accuracy->add_flag("--quick", options->quick, "a few settings only (CI smoke test)");
  accuracy->callback([options] {
    pipeline::run_model_accuracy(*options, console_for("model accuracy", 5.0, options->quiet));
  });
}

}  // namespace shakedown::cli
