#include "pipeline/demo.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <thread>

#include <fmt/format.h>

#include "calibration/dem_run.hpp"
#include "calibration/fit.hpp"
#include "calibration/regimes.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/output.hpp"
#include "common/parallel.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/protocols/sweep.hpp"
#include "dem/scene/scene.hpp"
#include "pipeline/fit_job.hpp"
#include "pipeline/report_folder.hpp"
#include "pipeline/sweep_job.hpp"

namespace shakedown::pipeline {

namespace {

namespace fs = std::filesystem;
using namespace shakedown::calibration;

/// The demo's work after its report folder is staged (run_demo).
DemoOutcome run_demo_into(io::StagedFolder& out, const DemoSettings& s, const dem::Scene& scene,
                          const DemoOptions& o, const Console& console, Stopwatch& clock);

}  // namespace

DemoOutcome run_demo(const DemoSettings& s, const DemoOptions& o, const Console& console) {
  require(!o.output.empty(), "demo: no output folder given");
  Stopwatch clock;
  const fs::path dir = io::without_trailing_slash(o.output);
  const dem::Scene scene = dem::read_scene(s.scene, {fmt::format("loading.cycles={}", s.cycles)});
  require(s.seeds.empty() || scene.preparation.from_file.empty(),
          fmt::format("{}: demo.seeds prepares one sample per seed, but the scene {} loads one "
                      "(preparation.from_file); remove one of the two",
                      s.source, s.scene));
  const std::size_t samples_count = std::max<std::size_t>(1, s.seeds.size());
  console.tell(fmt::format(
      "settings {}{}: {} disks ({}), {} sample(s) × {} amplitudes × {} cycles, {} amplitudes "
      "fitted; output {}",
      s.source, s.quick ? " [quick]" : "", scene.grains.count, s.scene, samples_count,
      s.amplitudes.size(), s.cycles, s.fit_amplitudes.size(), dir.string()));
  // The fit settings are checked now, not after minutes of DEM: the parser only needs the
  // run files to exist, so the scene file stands in for them here.
  (void)parse_fit_spec(demo_fit_file(s, {fs::absolute(s.scene).string()}, {}), s.source,
                       dir.string());
  io::OutputPlan plan;
  plan.input(s.source);
  plan.input(s.scene);
  plan.input(scene.preparation.from_file);
  plan.report_folder(dir.string(), kDemoReport);
  plan.claim();
  const auto out = stage_report_folder(dir.string(), kDemoReport);
  out->keep_on_failure();
  const auto kept = [&](const Error& e) {
    return fmt::format(
        "{} (the work done so far is kept in {}; the next demo into {} starts "
        "afresh)",
        e.what(), out->staging(), out->folder());
  };
  try {
    return run_demo_into(*out, s, scene, o, console, clock);
  } catch (const NumericalFailure& e) {
    throw NumericalFailure(kept(e), e.time());
  } catch (const Error& e) {
    throw Error(kept(e));
  }
}

namespace {

DemoOutcome run_demo_into(io::StagedFolder& out, const DemoSettings& s, const dem::Scene& scene,
                          const DemoOptions& o, const Console& console, Stopwatch& clock) {
  const fs::path staging = out.staging();
  const fs::path dem_dir = staging / "dem";
  fs::create_directories(dem_dir);
  DemoOutcome outcome;
  ReportInput& report = outcome.report;
  report.title = s.quick ? "shakedown demo (quick)" : "shakedown demo";
  report.command = o.command;
  const int jobs = o.jobs > 0 ? o.jobs
                   : s.jobs > 0
                       ? s.jobs
                       : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));

  // 1. The DEM sweep: one sample per seed, every amplitude on every sample, one run per
  // core, refined where the settings ask for it (pipeline/sweep_job.hpp).
  SweepSettings sweep;
  sweep.scene = scene;
  sweep.ensemble = !s.seeds.empty();
  sweep.seeds = sweep.ensemble ? s.seeds : std::vector<std::uint64_t>{scene.grains.seed};
  sweep.amplitudes = s.amplitudes;
  sweep.folder = dem_dir.string();
  sweep.jobs = jobs;
  sweep.refine = s.refine;
  // The sweep's tables go to dem/; the report answers for it, so nothing on stdout here.
  Console quiet = console;
  quiet.answer = nullptr;
  std::vector<DesignRun> design;
  std::vector<std::string> paths;
  std::size_t samples_count = 0;
  SweepOutcome swept;
  {  // the job's claims (dem.lock) end before the folder is committed
    SweepJob job(std::move(sweep), quiet);
    swept = job.run();
    design = job.design();
    for (std::size_t k = 0; k < design.size(); ++k) paths.push_back(job.run_path(k));
    samples_count = job.seeds().size();
  }
  report.timings.emplace_back("DEM sweep", clock.lap());
  if (swept.stop)
    report.notes.push_back(fmt::format(
        "The DEM sweep was refined in {} round(s) to {} runs on {} samples; it stopped "
        "({}): {}.",
        swept.rounds, design.size(), samples_count,
        swept.interrupted ? std::string("interrupted") : calibration::to_string(swept.stop->stop),
        swept.stop->reason));
  // The fit file names the runs relative to itself (dem/…), so the folder stays valid when
  // it is moved into place (or elsewhere). The amplitudes a refinement adds validate.
  std::vector<std::string> fit_files, validation_files;
  for (std::size_t k = 0; k < design.size(); ++k) {
    const DesignRun& d = design[k];
    const std::string& path = paths[k];
    // An interrupted sweep leaves runs that never started (no file) or that stopped before a
    // cycle was done (under .incomplete): there is nothing of them to fit or show.
    std::error_code ec;
    const std::string file = fs::exists(path, ec)                        ? path
                             : fs::exists(io::incomplete_path(path), ec) ? io::incomplete_path(path)
                                                                         : std::string();
    const dem::RunResult result = file.empty() ? dem::RunResult{} : dem::read_run(file);
    if (file.empty() || (!result.complete && !result.collapsed && result.cycles_done < 2)) {
      console.tell(
          fmt::format("seed {}, Δσ = {:g}: not run far enough to use", d.seed, d.amplitude));
      report.notes.push_back(fmt::format("Seed {}, Δσ = {:g} was left out: {} cycles done.", d.seed,
                                         d.amplitude, result.cycles_done));
      continue;
    }
    console.tell(fmt::format("seed {}, Δσ = {:g}: {} after {} cycles", d.seed, d.amplitude,
                             result.status, result.cycles_done));
    const bool fitted =
        std::any_of(s.fit_amplitudes.begin(), s.fit_amplitudes.end(),
                    [&](double a) { return run_file::same_loading_value(a, d.amplitude); });
    (fitted ? fit_files : validation_files)
        .push_back(fs::relative(file, staging).lexically_normal().string());
  }
  if (console.interrupted())
    report.notes.push_back("Interrupted during the DEM sweep: the runs hold the cycles done.");

  // 3. The fit.
  if (fit_files.empty())
    throw Error(console.interrupted()
                    ? "interrupted before any fitting run had two cycles; the DEM runs done are "
                      "in " +
                          dem_dir.string()
                    : "no fitting run completed a cycle; see the DEM runs in " + dem_dir.string());
  const std::string fit_text = demo_fit_file(s, fit_files, validation_files);
  {
    std::ofstream fit_toml(staging / "fit.toml");
    fit_toml << fit_text;
    require(static_cast<bool>(fit_toml), "cannot write " + (staging / "fit.toml").string());
  }
  const FitSpec spec = parse_fit_spec(fit_text, s.source, staging.string());
  std::vector<std::string> files = spec.fit_runs;
  files.insert(files.end(), spec.validation_runs.begin(), spec.validation_runs.end());
  std::vector<DemRun> runs = load_dem_runs(files);
  // The report names each run relative to the report folder (dem/…), where it is whether
  // the folder ends up under its name or, not complete, beside a complete one.
  for (DemRun& r : runs) r.file = fs::relative(r.file, staging).lexically_normal().string();
  std::vector<DemRun> fitting, validation;
  for (const DemRun& r : runs)
    (std::find(fit_files.begin(), fit_files.end(), r.file) != fit_files.end() ? fitting
                                                                              : validation)
        .push_back(r);
  std::stable_sort(runs.begin(), runs.end(),
                   [](const DemRun& a, const DemRun& b) { return a.amplitude < b.amplitude; });
  report.runs = runs;
  report.spec = spec;
  console.tell(fmt::format("fitting {} surfaces to {} runs ({} for validation)", spec.surfaces,
                           fitting.size(), validation.size()));
  FitOptions fo;
  fo.interrupt = console.interrupt;
  fo.progress = [&console](const ProgressPoint& p) {
    console.update(fmt::format("fit: evaluation {} ({}): misfit {:.5g}, best {:.5g}", p.evaluation,
                               p.stage, p.misfit, p.best));
  };
  // 4. The fit, then the limits from both sides: `shakedown fit`'s chain.
  fit_into_report(report, spec, runs, fitting, validation,
                  o.limit_samples >= 0 ? o.limit_samples : s.limit_samples,
                  /*compare_algorithms=*/false, fo, console, clock);
  outcome.fit_failed = report.fit->status == FitStatus::failed;
  report.notes.push_back(fmt::format(
      "Demo settings: {}{}; the fit file it used is fit.toml beside this report; the DEM runs "
      "and the samples are in dem/ (runs are named relative to this folder).",
      s.source, s.quick ? " with its [quick] table" : ""));

  report.reference = s.reference;

  // 5. The report.
  outcome.interrupted = console.interrupted();
  report.interrupted = outcome.interrupted;
  outcome.files = commit_report(out, report);
  outcome.folder = fs::path(outcome.files.html).parent_path().string();
  return outcome;
}

}  // namespace

}  // namespace shakedown::pipeline
