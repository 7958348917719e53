// `shakedown fit | compare | calibrate` (alias `demo`): fit the nested-surface model to DEM
// runs, overlay a given model on one DEM run, and the whole chain (sample, sweep, fit,
// limits, report) from examples/demo.toml; each a call of pipeline/.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "calibration/fit.hpp"
#include "cli/commands.hpp"
#include "pipeline/compare_job.hpp"
#include "pipeline/demo.hpp"
#include "pipeline/demo_settings.hpp"
#include "pipeline/fit_job.hpp"

namespace shakedown::cli {

namespace {

namespace fs = std::filesystem;

struct CalibrationOptions {
  std::string fit_file, settings, output, start_from;
  std::vector<std::string> overrides;  // fit --set: keys of the fit file
  int threads = -1;                    // fit --threads (-1: the fit file's [optimizer] threads)
  bool compare_algorithms = false, quick = false, quiet = false, no_limits = false;
  int limit_samples = -1;  // -1: the command's default
  int jobs = 0;
  pipeline::CompareJob compare;
};

void fit_command(const CalibrationOptions& o) {
  pipeline::FitJob job;
  job.spec = calibration::load_fit_spec(o.fit_file, o.overrides);
  if (o.threads >= 0) job.spec.threads = o.threads;
  job.fit_file = o.fit_file;
  job.start_from = o.start_from;
  job.output = o.output.empty() ? fs::path(o.fit_file).stem().string() + "_report" : o.output;
  job.limit_samples = o.no_limits ? -1 : (o.limit_samples >= 0 ? o.limit_samples : 20);
  job.compare_algorithms = o.compare_algorithms;
  job.title = "Calibration: " + fs::path(o.fit_file).filename().string();
  job.command = command_line();
  const pipeline::Console console = console_for("fit", 5.0, o.quiet);
  const pipeline::FitOutcome done =
      pipeline::run_fit(job, pipeline::console_fit_options(console), console);
  set_exit_status(pipeline::tell_report(console, done.report, done.files, job.output));
}

void demo_command(const CalibrationOptions& o) {
  pipeline::Stopwatch total;
  const std::string settings = o.settings.empty() ? pipeline::default_demo_settings() : o.settings;
  pipeline::DemoOptions options;
  options.output = o.output.empty() ? (o.quick ? "demo_quick" : "demo") : o.output;
  options.jobs = o.jobs;
  options.limit_samples = o.limit_samples;
  options.command = command_line();
  const pipeline::Console console = console_for("calibrate", 5.0, o.quiet);
  const pipeline::DemoOutcome done =
      pipeline::run_demo(pipeline::read_demo_settings(settings, o.quick), options, console);
  set_exit_status(pipeline::tell_report(console, done.report, done.files, options.output));
  console.tell(fmt::format("done in {}; open {}", pipeline::format_duration(total.lap()),
                           (fs::path(done.folder) / "report.html").string()));
}

}  // namespace

void add_calibration_commands(CLI::App& app) {
  auto options = std::make_shared<CalibrationOptions>();
  auto* fit = app.add_subcommand(
      "fit", "fit the nested-surface model to DEM runs and write a report folder");
  fit->add_option("fit_file", options->fit_file, "fit file (TOML; keys: shakedown keys fit)")
      ->required()
      ->check(CLI::ExistingFile);
  fit->add_option("-o,--output", options->output, "report folder (default: <fit file>_report)");
  fit->add_option("--set", options->overrides,
                  "override a fit file key, e.g. --set optimizer.max_evaluations=50 or --set "
                  "parameters.recall.value=0.1 (repeatable)");
  fit->add_flag("--compare-algorithms", options->compare_algorithms,
                "also run the fit with several NLopt optimiser pairs and compare them");
  fit->add_option("--limit-samples", options->limit_samples,
                  "parameter samples for the spread of the model's limits (default 20)")
      ->check(CLI::Range(0, 10000));
  fit->add_flag("--no-limits", options->no_limits, "skip the model's limits");
  fit->add_option("--start-from", options->start_from,
                  "continue from the best point of an earlier fit: its report folder (or "
                  "report.json), e.g. one that was interrupted or ran out of evaluations");
  fit->add_option("--threads", options->threads,
                  "groups of runs evaluated at a time (default: the fit file's [optimizer] "
                  "threads, else every core); the result does not depend on it")
      ->check(CLI::Range(0, 1024));
  fit->add_flag("-q,--quiet", options->quiet, "no progress output");
  fit->callback([options] { fit_command(*options); });

  auto* compare = app.add_subcommand(
      "compare", "overlay one DEM run and a given model (no fit): plots and misfit per measure");
  compare
      ->add_option("dem_file", options->compare.dem_file, "DEM run (.h5 from dem run or dem sweep)")
      ->required()
      ->check(CLI::ExistingFile);
  compare->add_option("model_file", options->compare.model_file, "model file (TOML)")
      ->required()
      ->check(CLI::ExistingFile);
  compare
      ->add_option("--fit", options->compare.fit_file,
                   "report the misfit this fit file's fit gives the run (its weights, loops, "
                   "first_cycle and the scales of its runs); the run must be one of them")
      ->check(CLI::ExistingFile);
  compare->add_option("-o,--output", options->compare.output,
                      "report folder (default: compare_report)");
  compare->add_flag("-q,--quiet", options->quiet, "no progress output");
  compare->callback([options] {
    const pipeline::Console console = console_for("compare", 5.0, options->quiet);
    options->compare.command = command_line();
    const pipeline::CompareOutcome done = pipeline::run_compare(options->compare, console);
    set_exit_status(pipeline::tell_report(console, done.report, done.files, done.folder));
  });

  // The main job, named for what it answers; `demo` is an alias that scripts may still call.
  auto* demo = app.add_subcommand(
      "calibrate",
      "the whole chain: prepare a sample, sweep amplitudes, fit, limits from both sides, report");
  demo->alias("demo");
  demo->add_option("-o,--output", options->output,
                   "output folder (default: demo, or demo_quick with --quick)");
  demo->add_flag("--quick", options->quick,
                 "the small [quick] settings (CI smoke test, under 2 minutes)");
  demo->add_option("--settings", options->settings, "settings file (default: examples/demo.toml)")
      ->check(CLI::ExistingFile);
  demo->add_option("-j,--jobs", options->jobs, "DEM runs at a time (default: all cores)")
      ->check(CLI::Range(1, 1024));
  demo->add_option("--limit-samples", options->limit_samples,
                   "parameter samples for the spread of the model's limits")
      ->check(CLI::Range(0, 10000));
  demo->add_flag("-q,--quiet", options->quiet, "no progress output");
  demo->callback([options] { demo_command(*options); });
}

}  // namespace shakedown::cli
