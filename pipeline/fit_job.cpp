#include "pipeline/fit_job.hpp"

#include <algorithm>
#include <filesystem>
#include <memory>

#include <fmt/format.h>

#include "calibration/regimes.hpp"
#include "common/output.hpp"
#include "pipeline/model_side.hpp"
#include "pipeline/report_folder.hpp"

namespace shakedown::pipeline {

namespace fs = std::filesystem;
using namespace shakedown::calibration;

const std::vector<std::pair<std::string, std::string>>& compared_algorithms() {
  static const std::vector<std::pair<std::string, std::string>> pairs = {
      {"GN_CRS2_LM", "LN_BOBYQA"},
      {"GN_DIRECT_L", "LN_BOBYQA"},
      {"GN_ISRES", "LN_NELDERMEAD"},
      {"none", "LN_BOBYQA"},
      {"none", "LN_SBPLX"}};
  return pairs;
}

void fit_into_report(ReportInput& report, const FitSpec& spec, const std::vector<DemRun>& runs,
                     const std::vector<DemRun>& fitting, const std::vector<DemRun>& validation,
                     int limit_samples, bool compare_algorithms, const FitOptions& options,
                     const Console& console, Stopwatch& clock) {
  FitResult fit = fit_model(spec, fitting, validation, options);
  console.done();
  report.timings.emplace_back("fit", clock.lap());
  report.model = fit.model;
  if (compare_algorithms && !console.interrupted()) {
    console.tell(fmt::format("comparing {} optimiser pairs", compared_algorithms().size()));
    report.algorithms =
        calibration::compare_algorithms(spec, fitting, compared_algorithms(), options);
    console.done();
    report.timings.emplace_back("algorithm comparison", clock.lap());
  } else if (compare_algorithms) {
    report.notes.push_back("Interrupted: the algorithm comparison was skipped.");
  }
  report.dem_limits = dem_limits(runs);
  for (const std::string& e : report.dem_limits->excluded) report.notes.push_back(e);
  report.timings.emplace_back("DEM limits", clock.lap());
  report.fit = std::move(fit);
  add_model_side(spec, *report.fit, limit_samples, report, console, clock);
}

FitOutcome run_fit(FitJob job, const FitOptions& options, const Console& console) {
  Stopwatch clock;
  FitSpec& spec = job.spec;
  if (!job.start_from.empty()) start_from_report(spec, job.start_from);
  std::vector<std::string> files = spec.fit_runs;
  files.insert(files.end(), spec.validation_runs.begin(), spec.validation_runs.end());
  const std::vector<DemRun> runs = load_dem_runs(files);
  std::vector<DemRun> fitting, validation;
  for (const DemRun& r : runs)
    (std::find(spec.fit_runs.begin(), spec.fit_runs.end(), r.file) != spec.fit_runs.end()
         ? fitting
         : validation)
        .push_back(r);
  // Every name the report folder takes, checked against the inputs and locked, and the
  // folder staged, before the fit's minutes: only an empty folder or a fit report is
  // replaced.
  std::unique_ptr<io::StagedFolder> out;
  if (!job.output.empty()) {
    io::OutputPlan plan;
    plan.input(job.fit_file);
    for (const std::string& f : files) plan.input(f);
    plan.input(job.start_from);
    plan.report_folder(job.output, kFitReport);
    plan.claim(job.output_option);
    out = stage_report_folder(job.output, kFitReport);
  }
  for (const DemRun& r : runs)
    if (!r.complete && !r.collapsed)
      console.tell(fmt::format(
          "warning: {} stopped after {} cycles without collapsing ({}); it is fitted over those "
          "cycles and left out of the DEM limits",
          r.file, r.cycles, r.status));
  FitOutcome outcome;
  ReportInput& report = outcome.report;
  report.title = job.title;
  report.command = job.command;
  // In the order of their amplitude (the report's tables and plots follow it); runs of one
  // amplitude (an ensemble's samples) in the fit file's order.
  report.runs = runs;
  std::stable_sort(report.runs.begin(), report.runs.end(),
                   [](const DemRun& a, const DemRun& b) { return a.amplitude < b.amplitude; });
  report.spec = spec;
  if (!job.start_from.empty())
    report.notes.push_back(
        fmt::format("The fit started from the best point of {} (--start-from).", job.start_from));
  report.timings.emplace_back("reading", clock.lap());

  console.tell(fmt::format("{} fitting and {} validation runs, {} surfaces", fitting.size(),
                           validation.size(), spec.surfaces));
  fit_into_report(report, spec, runs, fitting, validation, job.limit_samples,
                  job.compare_algorithms, options, console, clock);
  outcome.interrupted = console.interrupted();
  report.interrupted = outcome.interrupted;
  if (out) {
    outcome.files = commit_report(*out, report);
    outcome.folder = fs::path(outcome.files.html).parent_path().string();
  }
  return outcome;
}

FitOptions console_fit_options(const Console& console) {
  FitOptions fo;
  fo.interrupt = console.interrupt;
  fo.progress = [console](const ProgressPoint& p) {
    console.update(fmt::format("fit: evaluation {} ({}): misfit {:.5g}, best {:.5g}, elapsed {}",
                               p.evaluation, p.stage, p.misfit, p.best,
                               format_duration(p.seconds)));
  };
  return fo;
}

int tell_report(const Console& console, const ReportInput& report, const ReportFiles& files,
                const std::string& folder) {
  for (const std::string& w : files.warnings) console.tell("warning: " + w);
  std::string summary = terminal_summary(report);
  if (summary.ends_with('\n')) summary.pop_back();
  if (!summary.empty()) console.print(summary);
  console.tell(fmt::format("{}wrote {} (also report.md, report.json, {} plots)",
                           report.interrupted ? "INTERRUPTED, best result so far: " : "",
                           files.html, files.plots.size()));
  const std::string written = fs::path(files.html).parent_path().string();
  if (written != io::without_trailing_slash(folder))
    console.tell(fmt::format(
        "the complete earlier report in {} is kept: a report that is not complete never "
        "replaces a complete one; this one is in {}",
        folder, written));
  if (report.interrupted) return 130;
  return report.fit && report.fit->status == FitStatus::failed ? 1 : 0;
}

}  // namespace shakedown::pipeline
