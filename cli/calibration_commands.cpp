// `shakedown fit | compare | demo`: fit the nested-surface model to DEM runs, overlay a
// given model on one DEM run, and the whole chain (sample, sweep, fit, limits, report) from
// examples/demo.toml.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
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
#include "cli/sample_progress.hpp"
#include "common/error.hpp"
#include "common/output.hpp"
#include "dem/sample.hpp"
#include "dem/scene.hpp"
#include "dem/sweep.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"

namespace shakedown::cli {

namespace {

namespace fs = std::filesystem;
using namespace shakedown::calibration;

struct CalibrationOptions {
  std::string fit_file, dem_file, model_file, settings, output, start_from;
  bool compare_algorithms = false, quick = false, quiet = false, no_limits = false;
  int limit_samples = -1;  // -1: the command's default
  int jobs = 0;
};

class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    return s;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

/// The command line as typed (from /proc/self/cmdline), for the report.
std::string command_line() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string s, arg;
  while (std::getline(in, arg, '\0')) {
    if (!s.empty()) s += ' ';
    s += s.empty() ? fs::path(arg).filename().string() : arg;
  }
  return s;
}

/// The (global, local) optimiser pairs --compare-algorithms runs.
const std::vector<std::pair<std::string, std::string>> kAlgorithms = {{"GN_CRS2_LM", "LN_BOBYQA"},
                                                                      {"GN_DIRECT_L", "LN_BOBYQA"},
                                                                      {"GN_ISRES", "LN_NELDERMEAD"},
                                                                      {"none", "LN_BOBYQA"},
                                                                      {"none", "LN_SBPLX"}};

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

/// Splits `runs` into the fitting and validation sets by file.
/// Runs in the order of their amplitude (the report's tables and plots follow it).
std::vector<DemRun> by_amplitude(std::vector<DemRun> runs) {
  std::sort(runs.begin(), runs.end(),
            [](const DemRun& a, const DemRun& b) { return a.amplitude < b.amplitude; });
  return runs;
}

void split_runs(const std::vector<DemRun>& runs, const std::vector<std::string>& fit_files,
                std::vector<DemRun>& fitting, std::vector<DemRun>& validation) {
  for (const DemRun& r : runs)
    (std::find(fit_files.begin(), fit_files.end(), r.file) != fit_files.end() ? fitting
                                                                              : validation)
        .push_back(r);
}

/// The model's side after a fit: limits with their spread, the rate curve. Skipped when
/// interrupted (the notes say so).
void model_side(const FitSpec& spec, const FitResult& fit, int samples, ReportInput& report,
                ProgressPrinter& printer, Stopwatch& clock) {
  if (report.runs.empty()) return;
  double amin = report.runs.front().amplitude, amax = amin;
  int cycles = 0;
  for (const DemRun& r : report.runs) {
    amin = std::min(amin, r.amplitude);
    amax = std::max(amax, r.amplitude);
    cycles = std::max(cycles, r.cycles);
  }
  if (fit.status == FitStatus::failed || fit.parameters.empty()) {
    report.notes.push_back("The fit failed, so the model's limits were not computed.");
    return;
  }
  if (samples >= 0 && !g_interrupted) {
    plasticity::LimitOptions lo;
    lo.relative_tolerance = 1e-3;
    lo.run.integration.interrupt = &g_interrupted;
    lo.progress = [&printer](const plasticity::LimitSample& s, int evaluations) {
      printer.update(fmt::format("model limits: evaluation {}: amplitude {:.6g}: {}", evaluations,
                                 s.amplitude, plasticity::to_string(s.regime)));
    };
    std::fprintf(stderr, "shakedown: model limits at the best fit and over %d parameter samples\n",
                 samples);
    report.model_limits =
        model_limits(spec, fit, report.runs.front().p0, report.runs.front().period, samples, lo);
    printer.finish();
    report.timings.emplace_back("model limits", clock.lap());
  }
  if (g_interrupted) {
    report.notes.push_back("Interrupted: the model's limits were not computed.");
    return;
  }
  std::vector<double> grid;
  const double lo = std::max(amin / 3.0, 1e-8), hi = std::min(amax * 2.0, 100.0);
  const int points = 40;
  for (int k = 0; k < points; ++k)
    grid.push_back(lo * std::pow(hi / lo, static_cast<double>(k) / (points - 1)));
  report.model_rates =
      model_ratcheting_rates(fit.model, report.runs.front().p0, report.runs.front().period,
                             std::max(cycles, 3), grid, spec.integration);
  report.timings.emplace_back("model rate curve", clock.lap());
}

/// Writes the report into the staging folder and moves that into place: a report that
/// fails half-way leaves the earlier one (if any) as it was.
void finish_report(io::StagedFolder& out, ReportInput& report, Stopwatch& clock, const char* who) {
  report.interrupted = report.interrupted || g_interrupted;
  report.timings.emplace_back("report", 0.0);
  const double t_report_start = clock.lap();
  (void)t_report_start;
  ReportFiles files = write_report(out.staging(), report);
  report.timings.back().second = clock.lap();
  // Written again so the stored timings include the report's own time (plots dominate).
  files = write_report(out.staging(), report);
  out.commit();
  files.html = (fs::path(out.folder()) / "report.html").string();
  for (const std::string& w : files.warnings)
    std::fprintf(stderr, "shakedown %s: warning: %s\n", who, w.c_str());
  std::fputs(terminal_summary(report).c_str(), stdout);
  std::fprintf(stderr, "shakedown %s: %swrote %s (also report.md, report.json, %zu plots)\n", who,
               report.interrupted ? "INTERRUPTED, best result so far: " : "", files.html.c_str(),
               files.plots.size());
  if (report.interrupted) set_exit_status(130);
  if (report.fit && report.fit->status == FitStatus::failed) set_exit_status(1);
}

// ---------------------------------------------------------------------------------------
// shakedown fit
// ---------------------------------------------------------------------------------------

/// The report folder's staging folder, created before any work is done so a bad -o fails
/// in a second, not after the fit; refused if -o names an existing file.
std::unique_ptr<io::StagedFolder> staged_output_folder(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(dir, ec)) && !fs::is_directory(dir, ec))
    throw Error(
        fmt::format("-o {} is an existing file, not a report folder; give another -o", dir));
  return std::make_unique<io::StagedFolder>(dir);
}

void fit_command(const CalibrationOptions& o) {
  Stopwatch clock;
  FitSpec spec = load_fit_spec(o.fit_file);
  if (!o.start_from.empty()) start_from_report(spec, o.start_from);
  std::vector<std::string> files = spec.fit_runs;
  files.insert(files.end(), spec.validation_runs.begin(), spec.validation_runs.end());
  const std::vector<DemRun> runs = load_dem_runs(files);
  std::vector<DemRun> fitting, validation;
  split_runs(runs, spec.fit_runs, fitting, validation);
  const std::string dir =
      o.output.empty() ? fs::path(o.fit_file).stem().string() + "_report" : o.output;
  const auto out = staged_output_folder(dir);
  for (const DemRun& r : runs)
    if (!r.complete && !r.collapsed)
      std::fprintf(stderr,
                   "shakedown fit: warning: %s stopped after %d cycles without collapsing (%s); "
                   "it is fitted over those cycles and left out of the DEM limits\n",
                   r.file.c_str(), r.cycles, r.status.c_str());
  ReportInput report;
  report.title = "Calibration: " + fs::path(o.fit_file).filename().string();
  report.command = command_line();
  report.runs = by_amplitude(runs);
  report.spec = spec;
  if (!o.start_from.empty())
    report.notes.push_back(
        fmt::format("The fit started from the best point of {} (--start-from).", o.start_from));
  report.timings.emplace_back("reading", clock.lap());

  ProgressPrinter printer(5.0, o.quiet);
  std::fprintf(stderr, "shakedown fit: %zu fitting and %zu validation runs, %d surfaces\n",
               fitting.size(), validation.size(), spec.surfaces);
  FitResult fit = fit_model(spec, fitting, validation, fit_options(printer));
  printer.finish();
  report.timings.emplace_back("fit", clock.lap());
  report.model = fit.model;

  if (o.compare_algorithms && !g_interrupted) {
    std::fprintf(stderr, "shakedown fit: comparing %zu optimiser pairs\n", kAlgorithms.size());
    report.algorithms = compare_algorithms(spec, fitting, kAlgorithms, fit_options(printer));
    printer.finish();
    report.timings.emplace_back("algorithm comparison", clock.lap());
  } else if (o.compare_algorithms) {
    report.notes.push_back("Interrupted: the algorithm comparison was skipped.");
  }
  report.dem_limits = dem_limits(runs);
  for (const std::string& e : report.dem_limits->excluded) report.notes.push_back(e);
  report.timings.emplace_back("DEM limits", clock.lap());
  report.fit = std::move(fit);
  model_side(spec, *report.fit, o.no_limits ? -1 : (o.limit_samples >= 0 ? o.limit_samples : 20),
             report, printer, clock);
  finish_report(*out, report, clock, "fit");
}

// ---------------------------------------------------------------------------------------
// shakedown compare
// ---------------------------------------------------------------------------------------

void compare_command(const CalibrationOptions& o) {
  Stopwatch clock;
  const std::string dir = o.output.empty() ? "compare_report" : o.output;
  const DemRun run = load_dem_run(o.dem_file);
  const auto out = staged_output_folder(dir);
  const plasticity::ModelParameters model = plasticity::load_model(o.model_file);
  if (model.stress_unit != run.stress_unit || model.time_unit != run.time_unit)
    throw Error(fmt::format(
        "{} is in stress unit \"{}\" and time unit \"{}\", the model {} in \"{}\" and \"{}\": "
        "set model.stress_unit / model.time_unit to the run's units (and its parameters in them)",
        o.dem_file, run.stress_unit, run.time_unit, o.model_file, model.stress_unit,
        model.time_unit));
  FitSpec spec;  // default misfit weights; only the comparison is used
  spec.source = o.model_file;
  spec.form = model.form;
  spec.integration.integrator = plasticity::exact_supports(model, run.path, nullptr)
                                    ? plasticity::Integrator::exact
                                    : plasticity::Integrator::cvode_bdf;
  spec.integration.interrupt = &g_interrupted;
  ReportInput report;
  report.title =
      fmt::format("Comparison: {} against {}", fs::path(o.model_file).filename().string(),
                  fs::path(o.dem_file).filename().string());
  report.command = command_line();
  report.model = model;
  report.runs = {run};
  report.timings.emplace_back("reading", clock.lap());
  report.comparisons = compare_runs(spec, model, report.runs, /*fitted=*/false);
  report.timings.emplace_back("model run", clock.lap());
  DemLimits limits;
  limits.runs = {classify_dem_run(run)};
  report.dem_limits = limits;
  report.notes.push_back(
      "No fit: the model is the given one; the misfit uses the default weights of a fit file "
      "(first_cycle 1, no loops) and this run's own scales, so it is not comparable with a "
      "fit's misfit of the same run, whose scales are floored over the fit's runs.");
  finish_report(*out, report, clock, "compare");
}

// ---------------------------------------------------------------------------------------
// shakedown demo
// ---------------------------------------------------------------------------------------

struct DemoSettings {
  std::string source;
  std::string scene;  // resolved path
  std::vector<double> amplitudes, fit_amplitudes;
  int cycles = 100;
  int limit_samples = 20;
  int jobs = 0;
  toml::table fit;  // the fit file, without the run lists
};

/// Where `demo` finds examples/demo.toml by default: the working directory, then beside the
/// program's build or install tree.
std::string default_demo_settings() {
  std::vector<fs::path> candidates = {"examples/demo.toml"};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec)
    for (const char* rel : {"../../examples/demo.toml", "../examples/demo.toml",
                            "../share/shakedown/examples/demo.toml"})
      candidates.push_back(exe.parent_path() / rel);
  for (const fs::path& p : candidates)
    if (fs::is_regular_file(p, ec)) return fs::weakly_canonical(p).string();
  throw Error(
      "cannot find examples/demo.toml (looked in the working directory and beside the "
      "program): run from the repository root or pass --settings FILE");
}

/// Merges `over` into `base`, recursing into tables.
void merge(toml::table& base, const toml::table& over) {
  for (const auto& [key, value] : over) {
    if (value.is_table() && base.contains(key) && base[key].is_table())
      merge(*base[key].as_table(), *value.as_table());
    else
      base.insert_or_assign(key, value);
  }
}

std::vector<double> number_list(const toml::table& t, const std::string& key,
                                const std::string& where) {
  const toml::array* a = t[key].as_array();
  require(a != nullptr && !a->empty(),
          fmt::format("{}: {} must be a non-empty array of numbers", where, key));
  std::vector<double> v;
  for (const auto& e : *a) {
    const auto x = e.value<double>();
    require(x.has_value() && std::isfinite(*x) && *x > 0.0 && *x <= 100.0,
            fmt::format("{}: {} must hold numbers in (0, 100]", where, key));
    v.push_back(*x);
  }
  return v;
}

int integer(const toml::table& t, const std::string& key, int fallback, int lo, int hi,
            const std::string& where) {
  if (!t.contains(key)) return fallback;
  const auto x = t[key].value<int64_t>();
  require(x.has_value() && *x >= lo && *x <= hi,
          fmt::format("{}: {} must be an integer in {} … {}", where, key, lo, hi));
  return static_cast<int>(*x);
}

bool same_amplitude(double a, double b) {
  return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b));
}

DemoSettings read_demo_settings(const std::string& path, bool quick) {
  toml::table file;
  try {
    file = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}:{}: {}", path, e.source().begin.line, e.source().begin.column,
                            e.description()));
  }
  // [demo] and [quick] are the demo's; everything else is the fit file it hands to the fit.
  toml::table demo = file["demo"].as_table() ? *file["demo"].as_table() : toml::table{};
  toml::table fit = file;
  fit.erase("demo");
  fit.erase("quick");
  if (quick && file["quick"].as_table()) {
    toml::table q = *file["quick"].as_table();
    for (const char* fit_table : {"fit", "parameters", "misfit", "optimizer", "integration"})
      if (q[fit_table].as_table()) {
        toml::table over;
        over.insert_or_assign(fit_table, *q[fit_table].as_table());
        merge(fit, over);
        q.erase(fit_table);
      }
    merge(demo, q);
  }
  if (const toml::table* f = fit["fit"].as_table())
    for (const char* key : {"runs", "validation"})
      require(!f->contains(key),
              fmt::format("{}: fit.{} is set by the demo from demo.amplitudes and "
                          "demo.fit_amplitudes; remove it",
                          path, key));
  const std::string where = path + (quick ? " [demo] with [quick]" : " [demo]");
  for (const auto& [key, value] : demo)
    require(key == "scene" || key == "amplitudes" || key == "fit_amplitudes" || key == "cycles" ||
                key == "limit_samples" || key == "jobs",
            fmt::format("{}: unknown key {} (allowed: scene, amplitudes, fit_amplitudes, cycles, "
                        "limit_samples, jobs)",
                        where, key.str()));
  DemoSettings s;
  s.source = path;
  const auto scene = demo["scene"].value<std::string>();
  require(scene.has_value() && !scene->empty(),
          fmt::format("{}: scene must name a scene file", where));
  s.scene = (fs::path(path).parent_path() / *scene).lexically_normal().string();
  require(fs::is_regular_file(s.scene),
          fmt::format("{}: scene = \"{}\": {} does not exist", where, *scene, s.scene));
  s.amplitudes = number_list(demo, "amplitudes", where);
  s.fit_amplitudes = number_list(demo, "fit_amplitudes", where);
  for (double a : s.fit_amplitudes)
    require(std::any_of(s.amplitudes.begin(), s.amplitudes.end(),
                        [&](double b) { return same_amplitude(a, b); }),
            fmt::format("{}: fit_amplitudes holds {:g}, which is not in amplitudes", where, a));
  s.cycles = integer(demo, "cycles", 100, 3, 1'000'000, where);
  s.limit_samples = integer(demo, "limit_samples", 20, 0, 10000, where);
  s.jobs = integer(demo, "jobs", 0, 0, 1024, where);
  s.fit = fit;
  return s;
}

/// The fit file the demo hands to the fit: its [fit] table with the run lists filled in.
std::string demo_fit_file(const DemoSettings& s, const std::vector<std::string>& fit_files,
                          const std::vector<std::string>& validation_files) {
  toml::table t = s.fit;
  toml::array fit, validation;
  for (const auto& f : fit_files) fit.push_back(f);
  for (const auto& f : validation_files) validation.push_back(f);
  if (!t["fit"].as_table()) t.insert_or_assign("fit", toml::table{});
  t["fit"].as_table()->insert_or_assign("runs", fit);
  t["fit"].as_table()->insert_or_assign("validation", validation);
  std::ostringstream out;
  out << "# written by shakedown demo from " << s.source << "\n" << t << "\n";
  return out.str();
}

void demo_command(const CalibrationOptions& o) {
  Stopwatch clock, total;
  const std::string settings_path = o.settings.empty() ? default_demo_settings() : o.settings;
  const DemoSettings s = read_demo_settings(settings_path, o.quick);
  const fs::path dir =
      o.output.empty() ? fs::path(o.quick ? "demo_quick" : "demo") : fs::path(o.output);
  const dem::Scene scene = dem::read_scene(s.scene, {fmt::format("loading.cycles={}", s.cycles)});
  std::fprintf(stderr,
               "shakedown demo: settings %s%s: %d disks (%s), %zu amplitudes × %d cycles, %zu "
               "fitted; output %s\n",
               settings_path.c_str(), o.quick ? " [quick]" : "", scene.grains.count,
               s.scene.c_str(), s.amplitudes.size(), s.cycles, s.fit_amplitudes.size(),
               dir.string().c_str());
  // The fit settings are checked now, not after minutes of DEM: the parser only needs the
  // run files to exist, so the scene file stands in for them here.
  (void)parse_fit_spec(demo_fit_file(s, {fs::absolute(s.scene).string()}, {}), settings_path,
                       dir.string());
  // Everything is written under <dir>.partial and moved into place at the end; a failure
  // keeps that folder (its DEM runs took the time) and an earlier demo stays as it was.
  const auto out = staged_output_folder(dir.string());
  out->keep_on_failure();
  const fs::path staging = out->staging();
  // The error that ends a failed demo does not say where its work went: this does.
  struct KeptOnFailure {
    std::string staging;
    int exceptions = std::uncaught_exceptions();
    ~KeptOnFailure() {
      if (std::uncaught_exceptions() > exceptions)
        std::fprintf(stderr, "shakedown demo: failed; the work done so far is kept in %s\n",
                     staging.c_str());
    }
  } kept_on_failure{staging.string()};
  const fs::path dem_dir = staging / "dem";
  fs::create_directories(dem_dir);
  ReportInput report;
  report.title = o.quick ? "shakedown demo (quick)" : "shakedown demo";
  report.command = command_line();

  // 1. The sample.
  ProgressPrinter printer(scene.output.progress_seconds, o.quiet);
  const dem::Packing packing = prepare_with_progress(scene, printer, "demo");
  if (packing.report.source == "prepared")
    dem::save_packing((dem_dir / "packing.h5").string(), packing, scene);
  report.timings.emplace_back("preparation", clock.lap());

  // 2. The sweep, one run per core.
  const int jobs = o.jobs > 0 ? o.jobs
                   : s.jobs > 0
                       ? s.jobs
                       : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::fprintf(stderr, "shakedown demo: sweeping Δσ = %s, %d at a time\n",
               fmt::format("{}", fmt::join(s.amplitudes, ", ")).c_str(), jobs);
  const auto sweep = dem::run_sweep(
      scene, packing, s.amplitudes, dem_dir.string(), jobs, false,
      [&](std::size_t k, const dem::CycleProgress& p) {
        printer.update(fmt::format("amplitude {:.4g}: cycle {}/{}  gamma = {:.6g}  elapsed {}",
                                   s.amplitudes[k], p.cycle, p.cycles, p.gamma,
                                   format_duration(p.elapsed_seconds)));
      },
      &g_interrupted);
  printer.finish();
  report.timings.emplace_back("DEM sweep", clock.lap());
  // The fit file names the runs relative to itself (dem/<run>.h5), so the folder stays
  // valid when it is moved into place (or elsewhere).
  std::vector<std::string> fit_files, validation_files;
  for (std::size_t k = 0; k < sweep.size(); ++k) {
    const dem::SweepRun& r = sweep[k];
    const double amplitude = k < s.amplitudes.size() ? s.amplitudes[k] : r.amplitude;
    // An interrupted sweep returns runs that never started (no file) or stopped before a
    // cycle was done: there is nothing of them to fit or show.
    std::error_code ec;
    if (r.output.empty() || !fs::exists(r.output, ec) ||
        (!r.result.complete && !r.result.collapsed && r.result.cycles_done < 2)) {
      std::fprintf(stderr, "shakedown demo: Δσ = %g: not run far enough to use\n", amplitude);
      report.notes.push_back(
          fmt::format("Δσ = {:g} was left out: {} cycles done.", amplitude, r.result.cycles_done));
      continue;
    }
    std::fprintf(stderr, "shakedown demo: Δσ = %g: %s after %d cycles\n", r.amplitude,
                 r.result.status.c_str(), r.result.cycles_done);
    const bool fitted = std::any_of(s.fit_amplitudes.begin(), s.fit_amplitudes.end(),
                                    [&](double a) { return same_amplitude(a, r.amplitude); });
    (fitted ? fit_files : validation_files)
        .push_back((fs::path("dem") / fs::path(r.output).filename()).string());
  }
  if (g_interrupted)
    report.notes.push_back("Interrupted during the DEM sweep: the runs hold the cycles done.");

  // 3. The fit.
  if (fit_files.empty())
    throw Error(g_interrupted
                    ? "interrupted before any fitting run had two cycles; the DEM runs "
                      "done are in " +
                          dem_dir.string()
                    : "no fitting run completed a cycle; see the DEM runs in " + dem_dir.string());
  const std::string fit_text = demo_fit_file(s, fit_files, validation_files);
  {
    std::ofstream fit_toml(staging / "fit.toml");
    fit_toml << fit_text;
  }
  const FitSpec spec = parse_fit_spec(fit_text, settings_path, staging.string());
  std::vector<std::string> files = spec.fit_runs;
  files.insert(files.end(), spec.validation_runs.begin(), spec.validation_runs.end());
  std::vector<DemRun> runs = load_dem_runs(files);
  // The report names each run by where it will be: under <dir>/dem, not the staging folder.
  std::vector<std::string> final_fit_files;
  const fs::path final_dir = fs::absolute(dir);
  for (const std::string& f : fit_files) final_fit_files.push_back((final_dir / f).string());
  for (DemRun& r : runs) r.file = (final_dir / "dem" / fs::path(r.file).filename()).string();
  std::vector<DemRun> fitting, validation;
  split_runs(runs, final_fit_files, fitting, validation);
  report.runs = by_amplitude(runs);
  report.spec = spec;
  std::fprintf(stderr, "shakedown demo: fitting %d surfaces to %zu runs (%zu for validation)\n",
               spec.surfaces, fitting.size(), validation.size());
  FitResult fit = fit_model(spec, fitting, validation, fit_options(printer));
  printer.finish();
  report.timings.emplace_back("fit", clock.lap());
  report.model = fit.model;

  // 4. Limits from both sides.
  report.dem_limits = dem_limits(runs);
  for (const std::string& e : report.dem_limits->excluded) report.notes.push_back(e);
  report.timings.emplace_back("DEM limits", clock.lap());
  report.fit = std::move(fit);
  model_side(spec, *report.fit, o.limit_samples >= 0 ? o.limit_samples : s.limit_samples, report,
             printer, clock);
  report.notes.push_back(fmt::format(
      "Demo settings: {}{}; the fit file it used is fit.toml beside this report; the DEM runs "
      "and the sample are in dem/.",
      settings_path, o.quick ? " with its [quick] table" : ""));
  finish_report(*out, report, clock, "demo");
  std::fprintf(stderr, "shakedown demo: done in %s; open %s\n",
               format_duration(total.lap()).c_str(), (dir / "report.html").string().c_str());
}

}  // namespace

void add_calibration_commands(CLI::App& app) {
  auto options = std::make_shared<CalibrationOptions>();
  auto* fit = app.add_subcommand(
      "fit", "fit the nested-surface model to DEM runs and write a report folder");
  fit->add_option("fit_file", options->fit_file, "fit file (TOML, README \"Fit files\")")
      ->required()
      ->check(CLI::ExistingFile);
  fit->add_option("-o,--output", options->output, "report folder (default: <fit file>_report)");
  fit->add_flag("--compare-algorithms", options->compare_algorithms,
                "also run the fit with several NLopt optimiser pairs and compare them");
  fit->add_option("--limit-samples", options->limit_samples,
                  "parameter samples for the spread of the model's limits (default 20)")
      ->check(CLI::Range(0, 10000));
  fit->add_flag("--no-limits", options->no_limits, "skip the model's limits");
  fit->add_option("--start-from", options->start_from,
                  "continue from the best point of an earlier fit: its report folder (or "
                  "report.json), e.g. one that was interrupted or ran out of evaluations");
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
  compare->add_option("-o,--output", options->output, "report folder (default: compare_report)");
  compare->add_flag("-q,--quiet", options->quiet, "no progress output");
  compare->callback([options] { compare_command(*options); });

  auto* demo = app.add_subcommand(
      "demo",
      "the whole chain: prepare a sample, sweep amplitudes, fit, limits from both sides, report");
  demo->add_option("-o,--output", options->output,
                   "output folder (default: demo, or demo_quick with --quick)");
  demo->add_flag("--quick", options->quick,
                 "the small [quick] settings (CI smoke test, under 2 minutes)");
  demo->add_option("--settings", options->settings,
                   "demo settings file (default: examples/demo.toml)")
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
