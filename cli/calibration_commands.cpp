// `shakedown fit | compare | calibrate` (alias `demo`): fit the nested-surface model to DEM
// runs, overlay a given model on one DEM run, and the whole chain (sample, sweep, fit,
// limits, report) from examples/demo.toml.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "calibration/dem_run.hpp"
#include "calibration/fit.hpp"
#include "calibration/regimes.hpp"
#include "calibration/report.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "common/error.hpp"
#include "common/output.hpp"
#include "dem/sample.hpp"
#include "dem/scene.hpp"
#include "dem/sweep.hpp"
#include "pipeline/console.hpp"
#include "pipeline/demo.hpp"
#include "pipeline/demo_settings.hpp"
#include "pipeline/fit_job.hpp"
#include "pipeline/report_folder.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"

namespace shakedown::cli {

std::string command_line() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string s, arg;
  while (std::getline(in, arg, '\0')) {
    if (!s.empty()) s += ' ';
    s += s.empty() ? std::filesystem::path(arg).filename().string() : arg;
  }
  return s;
}

namespace {

namespace fs = std::filesystem;
using namespace shakedown::calibration;

struct CalibrationOptions {
  std::string fit_file, dem_file, model_file, settings, output, start_from;
  std::vector<std::string> overrides;  // fit --set: keys of the fit file
  std::string compare_fit;             // compare --fit: the fit file whose misfit is reported
  int threads = -1;                    // fit --threads (-1: the fit file's [optimizer] threads)
  bool compare_algorithms = false, quick = false, quiet = false, no_limits = false;
  int limit_samples = -1;  // -1: the command's default
  int jobs = 0;
};

FitOptions fit_options(ProgressPrinter& printer) {
  FitOptions fo;
  fo.interrupt = &g_interrupted;
  fo.progress = [&printer](const ProgressPoint& p) {
    printer.update(fmt::format("fit: evaluation {} ({}): misfit {:.5g}, best {:.5g}, elapsed {}",
                               p.evaluation, p.stage, p.misfit, p.best,
                               format_duration(p.seconds)));
  };
  return fo;
}

/// Prints what a finished report says and where it is, and sets the exit status. `folder`
/// is the -o folder: a report that is not complete went elsewhere if it held a complete one.
void announce_report(const ReportInput& report, const ReportFiles& files, const char* who,
                     const std::string& folder) {
  for (const std::string& w : files.warnings)
    std::fprintf(stderr, "shakedown %s: warning: %s\n", who, w.c_str());
  // The summary goes out before the lines on stderr: where both streams go to one file or
  // pipe, stdout is buffered and would otherwise land after them, mid-line.
  std::fputs(terminal_summary(report).c_str(), stdout);
  std::fflush(stdout);
  std::fprintf(stderr, "shakedown %s: %swrote %s (also report.md, report.json, %zu plots)\n", who,
               report.interrupted ? "INTERRUPTED, best result so far: " : "", files.html.c_str(),
               files.plots.size());
  const std::string written = fs::path(files.html).parent_path().string();
  if (written != io::without_trailing_slash(folder))
    std::fprintf(stderr,
                 "shakedown %s: the complete earlier report in %s is kept: a report that is not "
                 "complete never replaces a complete one; this one is in %s\n",
                 who, folder.c_str(), written.c_str());
  if (report.interrupted) set_exit_status(130);
  if (report.fit && report.fit->status == FitStatus::failed) set_exit_status(1);
}

/// Writes the report into its staging folder, moves it into place, tells the user.
void finish_report(io::StagedFolder& out, ReportInput& report, const char* who) {
  report.interrupted = report.interrupted || g_interrupted;
  announce_report(report, pipeline::commit_report(out, report), who, out.folder());
}

// ---------------------------------------------------------------------------------------
// shakedown fit
// ---------------------------------------------------------------------------------------

void fit_command(const CalibrationOptions& o) {
  pipeline::FitJob job;
  job.spec = load_fit_spec(o.fit_file, o.overrides);
  if (o.threads >= 0) job.spec.threads = o.threads;
  job.fit_file = o.fit_file;
  job.start_from = o.start_from;
  job.output = o.output.empty() ? fs::path(o.fit_file).stem().string() + "_report" : o.output;
  job.limit_samples = o.no_limits ? -1 : (o.limit_samples >= 0 ? o.limit_samples : 20);
  job.compare_algorithms = o.compare_algorithms;
  job.title = "Calibration: " + fs::path(o.fit_file).filename().string();
  job.command = command_line();
  ProgressPrinter printer(5.0, o.quiet);
  const pipeline::FitOutcome done =
      pipeline::run_fit(job, fit_options(printer), console_for(printer, "fit"));
  announce_report(done.report, done.files, "fit", job.output);
}

// ---------------------------------------------------------------------------------------
// shakedown compare
// ---------------------------------------------------------------------------------------

void compare_command(const CalibrationOptions& o) {
  pipeline::Stopwatch clock;
  const std::string dir = o.output.empty() ? "compare_report" : o.output;
  const DemRun run = load_dem_run(o.dem_file);
  const plasticity::ModelParameters model = plasticity::load_model(o.model_file);
  std::optional<FitSpec> fit_spec;
  if (!o.compare_fit.empty()) fit_spec = load_fit_spec(o.compare_fit);
  io::OutputPlan plan;
  plan.input(o.dem_file);
  plan.input(o.model_file);
  plan.input(o.compare_fit);
  if (fit_spec)
    for (const auto* files : {&fit_spec->fit_runs, &fit_spec->validation_runs})
      for (const std::string& f : *files) plan.input(f);
  plan.report_folder(dir, pipeline::kCompareReport);
  plan.claim();
  const auto out = pipeline::stage_report_folder(dir, pipeline::kCompareReport);
  if (model.stress_unit != run.stress_unit || model.time_unit != run.time_unit)
    throw Error(fmt::format(
        "{} is in stress unit \"{}\" and time unit \"{}\", the model {} in \"{}\" and \"{}\": "
        "set model.stress_unit / model.time_unit to the run's units (and its parameters in them)",
        o.dem_file, run.stress_unit, run.time_unit, o.model_file, model.stress_unit,
        model.time_unit));
  ReportInput report;
  report.title =
      fmt::format("Comparison: {} against {}", fs::path(o.model_file).filename().string(),
                  fs::path(o.dem_file).filename().string());
  report.command = command_line();
  report.model = model;
  report.runs = {run};
  report.timings.emplace_back("reading", clock.lap());
  if (!o.compare_fit.empty()) {
    // The fit's misfit of this run: its weights, first_cycle, loops and integration, and
    // the scales of the set the run belongs to (its ensemble, the floor over the set).
    FitSpec spec = *fit_spec;
    spec.integration.interrupt = &g_interrupted;
    std::vector<std::string> set;
    bool fitted = false;
    std::error_code ec;
    for (const auto* files : {&spec.fit_runs, &spec.validation_runs})
      for (const std::string& f : *files)
        if (set.empty() && fs::equivalent(f, o.dem_file, ec)) {
          set = *files;
          fitted = files == &spec.fit_runs;
        }
    if (set.empty())
      throw Error(fmt::format(
          "{} is not one of the runs or validation runs of {}: --fit reports the misfit a fit "
          "gives a run it compares",
          o.dem_file, o.compare_fit));
    const std::vector<DemRun> runs = load_dem_runs(set);
    std::string file;
    for (const DemRun& r : runs)
      if (fs::equivalent(r.file, o.dem_file, ec)) file = r.file;
    RunComparison c = compare_run_in_set(spec, model, runs, fitted, file);
    report.notes.push_back(fmt::format(
        "The misfit is the one the fit of {} gives this run: its weights, first_cycle and "
        "loops, scaled over its {} {} runs{}; relative (scale-free) misfit {:.6g}.",
        o.compare_fit, runs.size(), fitted ? "fitting" : "validation",
        c.ensemble_size > 1
            ? fmt::format(", as one of an ensemble of {} samples (residuals scaled by the "
                          "ensemble's noise)",
                          c.ensemble_size)
            : "",
        c.relative_misfit));
    c.file = run.file;
    report.comparisons = {std::move(c)};
  } else {
    FitSpec spec;  // default misfit weights; only the comparison is used
    spec.source = o.model_file;
    spec.form = model.form;
    spec.integration.integrator = plasticity::exact_supports(model, run.path, nullptr)
                                      ? plasticity::Integrator::exact
                                      : plasticity::Integrator::cvode_bdf;
    spec.integration.interrupt = &g_interrupted;
    report.comparisons = compare_runs(spec, model, report.runs, /*fitted=*/false);
    report.notes.push_back(
        "No fit: the model is the given one; the misfit uses the default weights of a fit file "
        "(first_cycle 1, no loops) and this run's own scales, so it is not comparable with a "
        "fit's misfit of the same run, whose scales are floored over the fit's runs (give "
        "--fit FIT.toml for that).");
  }
  report.timings.emplace_back("model run", clock.lap());
  DemLimits limits;
  limits.runs = {classify_dem_run(run)};
  report.dem_limits = limits;
  finish_report(*out, report, "compare");
}

// ---------------------------------------------------------------------------------------
// shakedown calibrate, alias demo (pipeline/demo.hpp)
// ---------------------------------------------------------------------------------------

void demo_command(const CalibrationOptions& o) {
  pipeline::Stopwatch total;
  const std::string settings = o.settings.empty() ? pipeline::default_demo_settings() : o.settings;
  pipeline::DemoOptions options;
  options.output = o.output.empty() ? (o.quick ? "demo_quick" : "demo") : o.output;
  options.jobs = o.jobs;
  options.limit_samples = o.limit_samples;
  options.command = command_line();
  ProgressPrinter printer(5.0, o.quiet);
  const pipeline::DemoOutcome done = pipeline::run_demo(
      pipeline::read_demo_settings(settings, o.quick), options, console_for(printer, "calibrate"));
  announce_report(done.report, done.files, "calibrate", options.output);
  std::fprintf(stderr, "shakedown calibrate: done in %s; open %s\n",
               format_duration(total.lap()).c_str(),
               (fs::path(done.folder) / "report.html").string().c_str());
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
  compare->add_option("dem_file", options->dem_file, "DEM run (.h5 from dem run or dem sweep)")
      ->required()
      ->check(CLI::ExistingFile);
  compare->add_option("model_file", options->model_file, "model file (TOML)")
      ->required()
      ->check(CLI::ExistingFile);
  compare
      ->add_option("--fit", options->compare_fit,
                   "report the misfit this fit file's fit gives the run (its weights, loops, "
                   "first_cycle and the scales of its runs); the run must be one of them")
      ->check(CLI::ExistingFile);
  compare->add_option("-o,--output", options->output, "report folder (default: compare_report)");
  compare->add_flag("-q,--quiet", options->quiet, "no progress output");
  compare->callback([options] { compare_command(*options); });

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
