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
#include "dem/sample.hpp"
#include "dem/scene.hpp"
#include "dem/sweep.hpp"
#include "pipeline/fit_job.hpp"
#include "pipeline/report_folder.hpp"

namespace shakedown::pipeline {

namespace {

namespace fs = std::filesystem;
using namespace shakedown::calibration;

/// One sample per seed, `jobs` preparations at a time (dem::prepare_sweep_samples), saved
/// under dem/ (dem/seed_<s>/ for an ensemble).
std::vector<dem::Packing> prepare_samples(const dem::Scene& scene, const DemoSettings& s,
                                          const fs::path& dem_dir, int jobs, const Console& console,
                                          std::vector<dem::SweepSample>& samples) {
  const bool ensemble = !s.seeds.empty();
  const std::vector<std::uint64_t> seeds =
      ensemble ? s.seeds : std::vector<std::uint64_t>{scene.grains.seed};
  if (scene.preparation.from_file.empty())
    console.tell(
        fmt::format("preparing {} sample(s) of {} disks (central field, then P0 = {:g} {})",
                    seeds.size(), scene.grains.count, scene.loading.p0, scene.stress_unit()));
  samples.clear();
  for (std::uint64_t seed : seeds)
    samples.push_back({seed, nullptr, dem::sweep_sample_folder(dem_dir.string(), seed, ensemble)});
  const std::vector<char> all(seeds.size(), 1);
  std::vector<dem::Packing> packings = dem::prepare_sweep_samples(
      scene, samples, all, all, jobs,
      [&](std::size_t k, const std::string& phase, double t, double ke) {
        if (console.interrupted())
          throw Error("interrupted while preparing the samples; the DEM runs were not started");
        console.update(
            fmt::format("prepare seed {}: {} t = {:.4g} {}  kinetic energy/disk = {:.3g}", seeds[k],
                        phase, t, scene.time_unit(), ke));
      });
  console.done();
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    const dem::PreparationReport& r = packings[k].report;
    console.tell(fmt::format("sample (seed {}) {}: packing fraction {:.4f}, coordination {:.3f}",
                             seeds[k], r.source, r.packing_fraction, r.coordination_number));
  }
  return packings;
}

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

  // 1. The samples.
  std::vector<dem::SweepSample> samples;
  const std::vector<dem::Packing> packings =
      prepare_samples(scene, s, dem_dir, jobs, console, samples);
  report.timings.emplace_back("preparation", clock.lap());

  // 2. The sweep: every amplitude on every sample, one run per core.
  console.tell(fmt::format("sweeping Δσ = {} on {} sample(s), {} runs at a time",
                           fmt::join(s.amplitudes, ", "), samples.size(), jobs));
  const std::size_t na = s.amplitudes.size();
  const auto sweep = dem::run_sweep(
      scene, samples, s.amplitudes, jobs, false,
      [&](std::size_t k, const dem::CycleProgress& p) {
        console.update(fmt::format("seed {} amplitude {:.4g}: cycle {}/{}  gamma = {:.6g}",
                                   samples[k / na].seed, s.amplitudes[k % na], p.cycle, p.cycles,
                                   p.gamma));
      },
      console.interrupt);
  console.done();
  report.timings.emplace_back("DEM sweep", clock.lap());
  // The fit file names the runs relative to itself (dem/…), so the folder stays valid when
  // it is moved into place (or elsewhere).
  std::vector<std::string> fit_files, validation_files;
  for (std::size_t k = 0; k < sweep.size(); ++k) {
    const dem::SweepRun& r = sweep[k];
    const double amplitude = s.amplitudes[k % na];
    // An interrupted sweep returns runs that never started (no file) or stopped before a
    // cycle was done: there is nothing of them to fit or show.
    std::error_code ec;
    if (r.output.empty() || !fs::exists(r.output, ec) ||
        (!r.result.complete && !r.result.collapsed && r.result.cycles_done < 2)) {
      console.tell(fmt::format("seed {}, Δσ = {:g}: not run far enough to use", r.seed, amplitude));
      report.notes.push_back(fmt::format("Seed {}, Δσ = {:g} was left out: {} cycles done.", r.seed,
                                         amplitude, r.result.cycles_done));
      continue;
    }
    console.tell(fmt::format("seed {}, Δσ = {:g}: {} after {} cycles", r.seed, r.amplitude,
                             r.result.status, r.result.cycles_done));
    const bool fitted =
        std::any_of(s.fit_amplitudes.begin(), s.fit_amplitudes.end(),
                    [&](double a) { return run_file::same_loading_value(a, r.amplitude); });
    (fitted ? fit_files : validation_files)
        .push_back(fs::relative(r.output, staging).lexically_normal().string());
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

  // 5. The report.
  outcome.interrupted = console.interrupted();
  report.interrupted = outcome.interrupted;
  outcome.files = commit_report(out, report);
  outcome.folder = fs::path(outcome.files.html).parent_path().string();
  return outcome;
}

}  // namespace

}  // namespace shakedown::pipeline
