#include "pipeline/compare_job.hpp"

#include <filesystem>
#include <optional>
#include <vector>

#include <fmt/format.h>

#include "calibration/dem_run.hpp"
#include "calibration/fit.hpp"
#include "calibration/regimes.hpp"
#include "common/error.hpp"
#include "common/output.hpp"
#include "pipeline/report_folder.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"

namespace shakedown::pipeline {

namespace fs = std::filesystem;
using namespace shakedown::calibration;

namespace {

/// The comparison as the fit of `fit_file` gives it to the run: its weights, first_cycle,
/// loops and integration, and the scales of the set the run belongs to (its ensemble, the
/// floor over the set); the note that says so goes into the report.
RunComparison compare_as_fitted(const CompareJob& job, FitSpec spec,
                                const plasticity::ModelParameters& model, const DemRun& run,
                                const Console& console, ReportInput& report) {
  spec.integration.interrupt = console.interrupt;
  std::vector<std::string> set;
  bool fitted = false;
  std::error_code ec;
  for (const auto* files : {&spec.fit_runs, &spec.validation_runs})
    for (const std::string& f : *files)
      if (set.empty() && fs::equivalent(f, job.dem_file, ec)) {
        set = *files;
        fitted = files == &spec.fit_runs;
      }
  if (set.empty())
    throw Error(fmt::format(
        "{} is not one of the runs or validation runs of {}: --fit reports the misfit a fit "
        "gives a run it compares",
        job.dem_file, job.fit_file));
  const std::vector<DemRun> runs = load_dem_runs(set);
  std::string file;
  for (const DemRun& r : runs)
    if (fs::equivalent(r.file, job.dem_file, ec)) file = r.file;
  RunComparison c = compare_run_in_set(spec, model, runs, fitted, file);
  report.notes.push_back(fmt::format(
      "The misfit is the one the fit of {} gives this run: its weights, first_cycle and "
      "loops, scaled over its {} {} runs{}; relative (scale-free) misfit {:.6g}.",
      job.fit_file, runs.size(), fitted ? "fitting" : "validation",
      c.ensemble_size > 1
          ? fmt::format(", as one of an ensemble of {} samples (residuals scaled by the "
                        "ensemble's noise)",
                        c.ensemble_size)
          : "",
      c.relative_misfit));
  c.file = run.file;
  return c;
}

}  // namespace

CompareOutcome run_compare(const CompareJob& job, const Console& console) {
  Stopwatch clock;
  CompareOutcome outcome;
  const std::string dir = job.output.empty() ? "compare_report" : job.output;
  const DemRun run = load_dem_run(job.dem_file);
  const plasticity::ModelParameters model = plasticity::load_model(job.model_file);
  std::optional<FitSpec> fit_spec;
  if (!job.fit_file.empty()) fit_spec = load_fit_spec(job.fit_file);
  io::OutputPlan plan;
  plan.input(job.dem_file);
  plan.input(job.model_file);
  plan.input(job.fit_file);
  if (fit_spec)
    for (const auto* files : {&fit_spec->fit_runs, &fit_spec->validation_runs})
      for (const std::string& f : *files) plan.input(f);
  plan.report_folder(dir, kCompareReport);
  plan.claim();
  const auto out = stage_report_folder(dir, kCompareReport);
  outcome.folder = out->folder();
  if (model.stress_unit != run.stress_unit || model.time_unit != run.time_unit)
    throw Error(fmt::format(
        "{} is in stress unit \"{}\" and time unit \"{}\", the model {} in \"{}\" and \"{}\": "
        "set model.stress_unit / model.time_unit to the run's units (and its parameters in them)",
        job.dem_file, run.stress_unit, run.time_unit, job.model_file, model.stress_unit,
        model.time_unit));
  ReportInput& report = outcome.report;
  report.title =
      fmt::format("Comparison: {} against {}", fs::path(job.model_file).filename().string(),
                  fs::path(job.dem_file).filename().string());
  report.command = job.command;
  report.model = model;
  report.runs = {run};
  report.timings.emplace_back("reading", clock.lap());
  if (fit_spec) {
    report.comparisons = {compare_as_fitted(job, *fit_spec, model, run, console, report)};
  } else {
    FitSpec spec;  // default misfit weights; only the comparison is used
    spec.source = job.model_file;
    spec.form = model.form;
    spec.integration.integrator = plasticity::exact_supports(model, run.path, nullptr)
                                      ? plasticity::Integrator::exact
                                      : plasticity::Integrator::cvode_bdf;
    spec.integration.interrupt = console.interrupt;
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
  report.interrupted = report.interrupted || console.interrupted();
  outcome.files = commit_report(*out, report);
  return outcome;
}

}  // namespace shakedown::pipeline
