// `shakedown dem …`: prepare a sample, run one cyclic biaxial test, sweep amplitudes.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "calibration/refinement.hpp"
#include "cli/commands.hpp"
#include "cli/dem_report_command.hpp"
#include "cli/progress.hpp"
#include "cli/sample_progress.hpp"
#include "pipeline/sweep_job.hpp"
#ifdef SHAKEDOWN_WITH_MPI
#include "pipeline/sweep_job_mpi.hpp"
#endif
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "common/parallel.hpp"
#include "common/plot.hpp"
#include "dem/biaxial.hpp"
#include "dem/checkpoint.hpp"
#include "dem/converge.hpp"
#include "dem/run_files.hpp"
#include "dem/sample.hpp"
#include "dem/sweep.hpp"

namespace shakedown::cli {

/// After each cycle: kills the program with SIGKILL when a test asked for it at this cycle
/// (environment variable SHAKEDOWN_KILL_AFTER_CYCLE, docs/dem.md "Checkpoints and --resume";
/// its checkpoint, if one was due, is written by then).
void maybe_kill(int cycle);

namespace {

int g_exit_status = 0;

struct DemOptions {
  std::string scene_path;
  std::vector<std::string> overrides;
  std::string output;
  bool csv = false;
  bool quiet = false;
  std::string amplitudes;
  std::string seeds;
  int jobs = 0;
  bool resume = false;
  std::string shard;          ///< dem sweep --shard i/n
  bool merge = false;         ///< dem sweep --merge
  bool report = false;        ///< dem sweep --report
  int checkpoint_every = -1;  ///< -1: the scene's output.checkpoint_every_cycles
  // dem sweep --refine
  double refine = 0.0;  ///< 0: no refinement
  int refine_runs = 0;
  double refine_core_hours = 0.0;
  int refine_rounds = -1;   ///< -1: the default
  int refine_samples = -1;  ///< -1: the default
  std::string refine_onsets;
  // dem converge
  double amplitude = 0.1;
  int cycles = 15;
  double tolerance = 0.05;
  double lambda_floor = 0.1;
  int max_doublings = 6;
  std::string time_step_factors;
};

std::vector<double> parse_list(const std::string& text, const std::string& option, double lo,
                               double hi, const std::string& example) {
  std::vector<double> values;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = text.find(',', pos);
    const std::string item =
        text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    require(!item.empty() && end && *end == '\0' && std::isfinite(v) && v >= lo && v <= hi,
            fmt::format("{}: '{}' is not a number in {} … {} (comma-separated list, e.g. {})",
                        option, item, lo, hi, example));
    values.push_back(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return values;
}

std::vector<double> parse_amplitudes(const std::string& text) {
  return parse_list(text, "--amplitudes", 0.0, 100.0, "1e-4,0.01,0.1");
}

void print_setup(const dem::Scene& scene, const dem::TimeStepInfo& step,
                 std::int64_t steps_per_cycle) {
  std::fprintf(stderr,
               "shakedown dem: %d disks, %s law, %s, dt = %.6g %s (%.4g of the shortest contact "
               "period %.6g), %lld steps per cycle\n",
               scene.grains.count,
               scene.contact.normal_law == dem::NormalLaw::overlap_area ? "overlap-area" : "linear",
               scene.integration.integrator == dem::IntegratorKind::gear5 ? "Gear 5th order"
                                                                          : "velocity Verlet",
               step.dt, scene.time_unit().c_str(), step.factor, step.shortest_period,
               static_cast<long long>(steps_per_cycle));
}

std::string progress_line(const dem::CycleProgress& p) {
  const double eta = p.cycle > 0 ? p.elapsed_seconds / p.cycle * (p.cycles - p.cycle) : NAN;
  return fmt::format("cycle {}/{}  gamma = {:.6g}  Lambda = {:.4g}  elapsed {}  left ~{}", p.cycle,
                     p.cycles, p.gamma, p.lambda, format_duration(p.elapsed_seconds),
                     format_duration(eta));
}

void report_result(const dem::RunResult& r, const std::string& path, ProgressPrinter& printer) {
  pipeline::tell_run_result(console_for(printer, "dem"), r, path);
  if (!r.complete && !r.collapsed) set_exit_status(g_interrupted ? 130 : 1);
}

/// The cycle after which a test kills the program with SIGKILL (environment variable
/// SHAKEDOWN_KILL_AFTER_CYCLE, docs/dem.md "Checkpoints and --resume"); 0 = never.
int kill_after_cycle() {
  const char* value = std::getenv("SHAKEDOWN_KILL_AFTER_CYCLE");
  return value ? std::atoi(value) : 0;
}

void run_command(const DemOptions& o) {
  dem::Scene scene = dem::read_scene(o.scene_path, o.overrides);
  if (o.checkpoint_every >= 0) scene.output.checkpoint_every_cycles = o.checkpoint_every;
  const std::string out =
      o.output.empty() ? std::filesystem::path(o.scene_path).stem().string() + ".h5" : o.output;
  io::check_output_file(out);
  io::OutputPlan plan;  // every name checked and locked until the files are written
  plan.input(o.scene_path);
  plan.input(scene.preparation.from_file);
  dem::declare_run_outputs(plan, out, scene, o.csv, /*lock=*/true);
  plan.claim();
  const std::string checkpoint_file = dem::checkpoint_path(out);
  std::optional<dem::RunCheckpoint> checkpoint;
  if (o.resume) {
    switch (dem::resume_state(out, scene)) {
      case dem::ResumeState::finished: {
        std::error_code ignored;
        std::filesystem::remove(checkpoint_file, ignored);
        std::fprintf(stderr, "shakedown dem: %s is a finished run of this scene; nothing to do\n",
                     out.c_str());
        return;
      }
      case dem::ResumeState::resumable:
        checkpoint = dem::read_checkpoint(checkpoint_file, scene);
        break;
      case dem::ResumeState::fresh:
        std::fprintf(stderr, "shakedown dem: no checkpoint %s: starting from the beginning\n",
                     checkpoint_file.c_str());
        break;
    }
  }
  ProgressPrinter printer(scene.output.progress_seconds, o.quiet);
  std::optional<dem::System> system;
  dem::RunOptions options;
  if (checkpoint) {
    system.emplace(scene, checkpoint->system);
    options.resume = &*checkpoint;
    std::fprintf(stderr, "shakedown dem: resuming %s after cycle %d of %d from %s\n", out.c_str(),
                 checkpoint->cycles_done, scene.loading.cycles, checkpoint_file.c_str());
  } else {
    const dem::Packing packing = prepare_with_progress(scene, printer, "dem");
    system.emplace(dem::system_from_packing(scene, packing));
    options.preparation = packing.report;
  }
  const dem::TimeStepInfo step = dem::derive_time_step(scene, system->particles());
  print_setup(scene, step, std::llround(scene.loading.period / step.dt));
  options.interrupt = &g_interrupted;
  options.checkpoint_every = scene.output.checkpoint_every_cycles;
  options.checkpoint = [&](const dem::RunCheckpoint& c) {
    dem::write_checkpoint(checkpoint_file, scene, c);
  };
  options.progress = [&](const dem::CycleProgress& p) {
    printer.update(progress_line(p), p.cycle == p.cycles);
    maybe_kill(p.cycle);
  };
  dem::RunResult result = dem::run_cyclic_test(*system, scene, options);
  printer.finish();
  const std::string written = dem::publish_run(out, scene, result, o.csv);
  report_result(result, written, printer);
  if (dem::interrupted(result) && std::filesystem::exists(checkpoint_file))
    std::fprintf(stderr, "shakedown dem: continue with --resume (from %s)\n",
                 checkpoint_file.c_str());
}

void prepare_command(const DemOptions& o) {
  const dem::Scene scene = dem::read_scene(o.scene_path, o.overrides);
  const std::string out = o.output.empty() ? "packing.h5" : o.output;
  io::check_output_file(out);
  io::OutputPlan plan;
  plan.input(o.scene_path);
  plan.input(scene.preparation.from_file);
  plan.file(out);
  plan.claim();
  ProgressPrinter printer(scene.output.progress_seconds, o.quiet);
  const dem::Packing packing = prepare_with_progress(scene, printer, "dem");
  dem::save_packing(out, packing, scene);
  std::fprintf(stderr, "shakedown dem: wrote %s (use it with preparation.from_file = \"%s\")\n",
               out.c_str(), out.c_str());
}

/// "1-8", "3", "1,4,9", "2-4,10": distinct seeds in the order given.
std::vector<std::uint64_t> parse_seeds(const std::string& text) {
  std::vector<std::uint64_t> seeds;
  auto number = [&](const std::string& item) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(item.c_str(), &end, 10);
    require(!item.empty() && std::isdigit(static_cast<unsigned char>(item[0])) && end &&
                *end == '\0' && errno == 0 &&
                v <= static_cast<unsigned long long>(std::numeric_limits<std::int64_t>::max()),
            "--seeds: '" + item +
                "' is not a whole number in 0 … 9223372036854775807 (grains.seed's range; "
                "e.g. --seeds 1-8)");
    return static_cast<std::uint64_t>(v);
  };
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = text.find(',', pos);
    const std::string item =
        text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    const std::size_t dash = item.find('-', 1);
    const std::uint64_t lo = number(item.substr(0, dash));
    const std::uint64_t hi = dash == std::string::npos ? lo : number(item.substr(dash + 1));
    require(lo <= hi && hi - lo < 10000,
            "--seeds: range '" + item + "' must go upwards and hold at most 10000 seeds");
    for (std::uint64_t i = 0; i <= hi - lo; ++i) {  // by count: hi may be the largest seed
      const std::uint64_t v = lo + i;
      require(std::find(seeds.begin(), seeds.end(), v) == seeds.end(),
              "--seeds: seed " + std::to_string(v) + " is given twice");
      seeds.push_back(v);
    }
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return seeds;
}

/// "narrow", "ratcheting,incremental_collapse": the onsets --refine-onsets names.
std::vector<calibration::Onset> parse_onsets(const std::string& text) {
  std::vector<calibration::Onset> onsets;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = text.find(',', pos);
    std::string item =
        text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    std::replace(item.begin(), item.end(), '_', ' ');
    const auto it = std::find_if(calibration::kOnsets.begin(), calibration::kOnsets.end(),
                                 [&](calibration::Onset o) { return to_string(o) == item; });
    require(it != calibration::kOnsets.end(),
            "--refine-onsets: '" + item +
                "' is not an onset: give some of plastic_shakedown, ratcheting, "
                "incremental_collapse, comma-separated");
    if (std::find(onsets.begin(), onsets.end(), *it) == onsets.end()) onsets.push_back(*it);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return onsets;
}

pipeline::SweepSettings read_sweep_settings(const DemOptions& o) {
  pipeline::SweepSettings s;
  s.scene = dem::read_scene(o.scene_path, o.overrides);
  if (o.checkpoint_every >= 0) s.scene.output.checkpoint_every_cycles = o.checkpoint_every;
  s.amplitudes = parse_amplitudes(o.amplitudes);
  s.ensemble = !o.seeds.empty();
  s.seeds = s.ensemble ? parse_seeds(o.seeds) : std::vector<std::uint64_t>{s.scene.grains.seed};
  require(!s.ensemble || s.scene.preparation.from_file.empty(),
          s.scene.source +
              ": --seeds prepares one sample per seed, but preparation.from_file = \"" +
              s.scene.preparation.from_file + "\" loads one; remove one of the two");
  s.folder = o.output.empty() ? "sweep" : o.output;
  s.jobs = o.jobs > 0 ? o.jobs : std::max(1u, std::thread::hardware_concurrency());
  s.csv = o.csv;
  s.resume = o.resume;
  const bool refining = o.refine > 0.0;
  require(refining || (o.refine_runs == 0 && o.refine_core_hours == 0.0 && o.refine_rounds < 0 &&
                       o.refine_samples < 0 && o.refine_onsets.empty()),
          "dem sweep: the --refine-… options need --refine RATIO (e.g. --refine 1.5)");
  if (refining) {
    calibration::RefineOptions r;
    r.ratio = o.refine;
    r.max_runs = o.refine_runs;
    r.max_core_seconds = o.refine_core_hours * 3600.0;
    if (o.refine_rounds >= 0) r.max_rounds = o.refine_rounds;
    if (o.refine_samples >= 0) r.samples_per_round = o.refine_samples;
    if (!o.refine_onsets.empty()) r.onsets = parse_onsets(o.refine_onsets);
    s.refine = r;
  }
  s.after_cycle = maybe_kill;
  return s;
}

/// Exit status of a sweep: 130 interrupted, 2 refused, 1 a run stopped early.
void set_sweep_exit_status(const pipeline::SweepOutcome& outcome) {
  if (outcome.interrupted) set_exit_status(130);
  if (outcome.refused) set_exit_status(2);
  if (outcome.stopped_early) set_exit_status(1);
}

void sweep_command(const DemOptions& o) {
  pipeline::SweepSettings settings = read_sweep_settings(o);
  require(!(o.merge && !o.shard.empty()),
          "dem sweep: --merge reads the shards' runs and --shard makes them; give one of the two");
  ProgressPrinter printer(settings.scene.output.progress_seconds, o.quiet);
  const pipeline::Console console = console_for(printer, "dem");
  if (o.merge) {
    require(!o.resume, "dem sweep: --merge runs nothing, so --resume does not apply to it");
    require(!pipeline::started_by_mpi_launcher(),
            "dem sweep --merge reads files and runs nothing: start it once, without mpirun");
    pipeline::SweepJob job(std::move(settings), console, {}, pipeline::SweepRole::merge);
    job.merge();
    return;
  }
  const dem::Shard shard = o.shard.empty() ? dem::Shard{} : dem::parse_shard(o.shard);
  if (pipeline::started_by_mpi_launcher()) {
    require(o.shard.empty(),
            "dem sweep: --shard is for job arrays without MPI; under mpirun the ranks share the "
            "runs by themselves, so leave --shard out");
#ifdef SHAKEDOWN_WITH_MPI
    set_sweep_exit_status(pipeline::run_sweep_mpi(settings, console));
    return;
#else
    throw Error(
        "dem sweep was started by an MPI launcher with several ranks, but this shakedown was "
        "built without MPI (SHAKEDOWN_WITH_MPI=OFF): each rank would make the whole sweep. "
        "Rebuild with libopenmpi-dev installed, or run the slices with --shard i/n");
#endif
  }
  pipeline::SweepJob job(std::move(settings), console, shard);
  set_sweep_exit_status(job.run());
}

/// The measures of a convergence study against the period, each over its value at the
/// longest period run, so the three share one axis.
void plot_convergence(const dem::ConvergenceStudy& study, const dem::Scene& scene,
                      const std::string& path) {
  std::vector<const dem::ConvergenceRow*> periods;
  for (const auto& r : study.rows)
    if (r.time_step_factor == scene.integration.time_step_factor) periods.push_back(&r);
  if (periods.empty()) return;
  const dem::ConvergenceRow& ref = *periods.back();
  plot::Figure f;
  f.title = fmt::format("Δσ = {:g}: measures after {} cycles against the loading period",
                        scene.loading.amplitude, scene.loading.cycles);
  f.x_label = fmt::format("loading period t0 [{}]", scene.time_unit());
  f.y_label = "value / value at the longest period [1]";
  f.log_x = true;
  plot::Series g{"gamma_K", {}, {}}, l{"Lambda (median of the last third)", {}, {}},
      e{"resilient strain (median of the last third)", {}, {}};
  for (const auto* r : periods) {
    g.x.push_back(r->period);
    g.y.push_back(r->gamma / ref.gamma);
    l.x.push_back(r->period);
    l.y.push_back(r->lambda / ref.lambda);
    e.x.push_back(r->period);
    e.y.push_back(r->resilient / ref.resilient);
  }
  f.series = {g, l, e};
  std::string why;
  if (!plot::render(f, path, &why))
    std::fprintf(stderr, "shakedown dem: warning: no plot (%s)\n", why.c_str());
}

void converge_command(const DemOptions& o) {
  dem::Scene scene = dem::read_scene(o.scene_path, o.overrides);
  require(std::isfinite(o.amplitude) && o.amplitude > 0.0 && o.amplitude <= 100.0,
          fmt::format("--amplitude {} is out of range: allowed > 0 … 100 (a zero load has no "
                      "loop to converge)",
                      o.amplitude));
  const std::string folder = o.output.empty() ? "converge" : o.output;
  prepare_output_folder(folder);
  io::OutputPlan plan;
  plan.input(o.scene_path);
  plan.input(scene.preparation.from_file);
  plan.folder(folder);
  dem::ConvergenceOptions options;
  options.amplitude = o.amplitude;
  options.cycles = o.cycles;
  options.tolerance = o.tolerance;
  options.lambda_floor = o.lambda_floor;
  options.max_doublings = o.max_doublings;
  if (!o.time_step_factors.empty())
    options.time_step_factors =
        parse_list(o.time_step_factors, "--time-step-factors", 1e-6,
                   dem::stable_time_step_factor(scene.integration.integrator), "0.05,0.025");
  options.jobs = o.jobs > 0 ? o.jobs : std::max(1u, std::thread::hardware_concurrency());
  options.interrupt = &g_interrupted;
  const auto in_folder = [&](const std::string& name) {
    return (std::filesystem::path(folder) / name).string();
  };
  plan.file(in_folder("packing.h5"), false);
  std::vector<double> factors = options.time_step_factors;
  factors.push_back(scene.integration.time_step_factor);
  for (int k = 0; k <= o.max_doublings; ++k)
    for (double f : factors)
      plan.file(
          in_folder(fmt::format("run_t0_{:g}_f_{:g}.h5", std::ldexp(scene.loading.period, k), f)),
          false);
  for (const char* name : {"converge.csv", "converge.svg", "converge.svg.gp", "converge.svg.log"})
    plan.file(in_folder(name), false);
  plan.claim();
  ProgressPrinter printer(scene.output.progress_seconds, o.quiet);
  const dem::Packing packing = prepare_with_progress(scene, printer, "dem");
  std::filesystem::create_directories(folder);  // only once the input is known to be good
  if (packing.report.source == "prepared")
    dem::save_packing((std::filesystem::path(folder) / "packing.h5").string(), packing, scene);
  std::fprintf(stderr,
               "shakedown dem: convergence at Δσ = %g over %d cycles, periods %g × 2^0…%d, "
               "tolerance %g, %d runs at a time\n",
               o.amplitude, o.cycles, scene.loading.period, o.max_doublings, o.tolerance,
               options.jobs);
  options.progress = [&](double period, const dem::CycleProgress& p) {
    printer.update(fmt::format("period {:g}: {}", period, progress_line(p)));
  };
  options.on_run = [&](const dem::Scene& s, const dem::RunResult& r) {
    const std::string path =
        (std::filesystem::path(folder) /
         fmt::format("run_t0_{:g}_f_{:g}.h5", s.loading.period, s.integration.time_step_factor))
            .string();
    dem::write_run(path, s, r);
  };
  const dem::ConvergenceStudy study = dem::run_convergence(scene, packing, options);
  printer.finish();
  const Table table = study.table(scene.time_unit());
  const std::string csv = (std::filesystem::path(folder) / "converge.csv").string();
  io::write_csv(csv, table);
  dem::Scene plotted = scene;
  plotted.loading.amplitude = o.amplitude;
  plotted.loading.cycles = o.cycles;
  plot_convergence(study, plotted, (std::filesystem::path(folder) / "converge.svg").string());
  std::printf("%10s %8s %7s %12s %9s %11s %9s %9s %9s %5s %5s %9s %8s\n", "period", "factor",
              "cycles", "gamma_K", "Lambda", "resilient", "d_gamma", "d_Lambda", "d_resil", "conv",
              "q-s", "lag", "wall_s");
  for (const auto& r : study.rows)
    std::printf("%10.6g %8.4g %7d %12.6g %9.4g %11.5g %9.3g %9.3g %9.3g %5s %5s %9.3g %8.1f\n",
                r.period, r.time_step_factor, r.result.cycles_done, r.gamma, r.lambda, r.resilient,
                r.change_gamma, r.change_lambda, r.change_resilient, r.converged ? "yes" : "no",
                r.result.quasi_static.quasi_static ? "yes" : "no",
                r.result.quasi_static.median_phase_lag, r.result.wall_seconds);
  if (study.interrupted) {
    std::fprintf(stderr, "shakedown dem: the study was interrupted; wrote %s\n", csv.c_str());
    set_exit_status(g_interrupted ? 130 : 1);
    return;
  }
  if (std::isnan(study.converged_period)) {
    std::fprintf(stderr,
                 "shakedown dem: not converged up to period %g: raise --max-doublings or "
                 "--tolerance; wrote %s\n",
                 study.rows.back().period, csv.c_str());
    set_exit_status(1);
    return;
  }
  std::printf(
      "smallest converged period: %g %s (measures within %g of those at twice the "
      "period)\n",
      study.converged_period, scene.time_unit().c_str(), o.tolerance);
  if (std::isnan(study.quasi_static_period))
    std::printf("no converged period up to %g %s passes the quasi-static criterion\n",
                study.rows.back().period, scene.time_unit().c_str());
  else
    std::printf("smallest quasi-static period: %g %s (converged and passing the criterion)\n",
                study.quasi_static_period, scene.time_unit().c_str());
  std::fprintf(stderr, "shakedown dem: wrote %s, %s/converge.svg and one run file per row\n",
               csv.c_str(), folder.c_str());
}

void check_command(const DemOptions& o) {
  const dem::Scene scene = dem::read_scene(o.scene_path, o.overrides);
  std::fputs(dem::to_toml(scene).c_str(), stdout);
  double side = 0.0;
  const dem::Particles disks = dem::generate_disks(scene, &side);
  const dem::TimeStepInfo step = dem::derive_time_step(scene, disks);
  print_setup(scene, step, std::llround(scene.loading.period / step.dt));
}

}  // namespace

void maybe_kill(int cycle) {
  static const int kill_after = kill_after_cycle();
  if (kill_after > 0 && cycle == kill_after) ::kill(::getpid(), SIGKILL);
}

dem::Packing prepare_with_progress(const dem::Scene& scene, ProgressPrinter& printer,
                                   const std::string& who) {
  if (scene.preparation.from_file.empty())
    std::fprintf(stderr,
                 "shakedown %s: preparing a %d-disk sample (central field, then P0 = %g %s)\n",
                 who.c_str(), scene.grains.count, scene.loading.p0, scene.stress_unit().c_str());
  dem::Packing packing =
      dem::make_sample(scene, [&](const std::string& phase, double t, double ke) {
        if (g_interrupted)
          throw Error("interrupted while preparing the sample; nothing was written");
        printer.update(fmt::format("prepare: {} t = {:.4g} {}  kinetic energy/disk = {:.3g}", phase,
                                   t, scene.time_unit(), ke));
      });
  printer.finish();
  std::fprintf(
      stderr, "shakedown %s: sample %s: packing fraction %.4f, coordination %.3f%s\n", who.c_str(),
      packing.report.source.c_str(), packing.report.packing_fraction,
      packing.report.coordination_number,
      packing.report.source == "prepared"
          ? fmt::format(", prepared in {:.4g} {}", packing.report.time, scene.time_unit()).c_str()
          : "");
  return packing;
}

int exit_status() {
  return g_exit_status;
}
void set_exit_status(int status) {
  g_exit_status = std::max(g_exit_status, status);
}

void add_dem_commands(CLI::App& app) {
  auto* dem_app = app.add_subcommand("dem", "2D DEM biaxial test under cyclic loading");
  dem_app->require_subcommand(1);
  auto options = std::make_shared<DemOptions>();
  auto common = [options](CLI::App* sub) {
    sub->add_option("scene", options->scene_path, "TOML scene file")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("--set", options->overrides,
                    "override a scene key, e.g. --set loading.cycles=20 (repeatable)");
    sub->add_flag("-q,--quiet", options->quiet, "no progress output");
  };

  auto* run = dem_app->add_subcommand("run", "prepare (or load) a sample and run the cyclic test");
  common(run);
  run->add_option("-o,--output", options->output, "HDF5 output file (default: <scene>.h5)");
  run->add_flag("--csv", options->csv, "also write <output>_history.csv and <output>_cycles.csv");
  run->add_flag("--resume", options->resume,
                "continue a killed run from <output>.checkpoint.h5 (nothing to do if <output> "
                "is finished; from the start if there is no checkpoint)");
  run->add_option("--checkpoint-every", options->checkpoint_every,
                  "cycles between checkpoints (default: output.checkpoint_every_cycles, 5; 0: "
                  "none)")
      ->check(CLI::Range(0, 10'000'000));
  run->callback([options] { run_command(*options); });

  auto* prepare = dem_app->add_subcommand("prepare", "prepare a sample at P0 and save it");
  common(prepare);
  prepare->add_option("-o,--output", options->output, "HDF5 packing file (default: packing.h5)");
  prepare->callback([options] { prepare_command(*options); });

  auto* sweep =
      dem_app->add_subcommand("sweep", "run several amplitudes from one sample, in parallel");
  common(sweep);
  sweep->add_option("--amplitudes", options->amplitudes, "comma-separated list of Delta sigma")
      ->required();
  sweep->add_option("--seeds", options->seeds,
                    "an ensemble: one sample per seed, e.g. 1-8 or 1,3,5 (runs in seed_<s>/)");
  sweep->add_option("-o,--output", options->output, "output folder (default: sweep)");
  sweep->add_option("-j,--jobs", options->jobs, "runs at a time (default: all cores)");
  sweep->add_flag("--csv", options->csv, "also write CSV tables");
  sweep->add_flag("--resume", options->resume,
                  "skip finished runs, continue interrupted ones from their checkpoints");
  sweep->add_option("--shard", options->shard,
                    "make only slice i of n of the runs (0 <= i < n; run k, numbered seed-major, "
                    "goes to slice k mod n), e.g. for a job array: --shard $SLURM_ARRAY_TASK_ID/8");
  sweep->add_flag("--merge", options->merge,
                  "run nothing: write sweep_summary.csv (and sweep_ensemble.csv) from the runs "
                  "the shards made in -o DIR (all must be finished)");
  sweep
      ->add_option("--refine", options->refine,
                   "after the first pass, add amplitudes and samples where the onsets are until "
                   "each onset's 90 % interval spans at most this factor (e.g. 1.5; needs "
                   "--seeds)")
      ->check(number_in(1.000001, 100.0));
  sweep
      ->add_option("--refine-runs", options->refine_runs,
                   "refine: runs of the whole sweep at most (default: no limit)")
      ->check(CLI::Range(1, 1'000'000));
  sweep
      ->add_option("--refine-core-hours", options->refine_core_hours,
                   "refine: core-hours of the whole sweep's runs at most (default: no limit; "
                   "the stopping point then depends on the machine's speed)")
      ->check(number_in(1e-6, 1e6));
  sweep
      ->add_option("--refine-rounds", options->refine_rounds,
                   "refine: rounds after the first pass at most (default 8)")
      ->check(CLI::Range(1, 100));
  sweep
      ->add_option("--refine-samples", options->refine_samples,
                   "refine: samples added per round where an ensemble splits (default 2)")
      ->check(CLI::Range(1, 1000));
  sweep->add_option("--refine-onsets", options->refine_onsets,
                    "refine: the onsets to narrow, e.g. ratcheting,incremental_collapse "
                    "(default: all three)");
  sweep
      ->add_option("--checkpoint-every", options->checkpoint_every,
                   "cycles between checkpoints of each run (default: "
                   "output.checkpoint_every_cycles, 5; 0: none)")
      ->check(CLI::Range(0, 10'000'000));
  sweep->add_flag("--report", options->report,
                  "then write the sweep's report into <-o>/report/ (as `dem report` does)");
  sweep->callback([options] {
    sweep_with_report(options->report, options->output.empty() ? "sweep" : options->output,
                      !options->shard.empty(), [&] { sweep_command(*options); });
  });

  auto* converge = dem_app->add_subcommand(
      "converge", "run one amplitude at doubling periods until the loops stop changing");
  common(converge);
  converge->add_option("--amplitude", options->amplitude, "Delta sigma of every run")->required();
  converge->add_option("--cycles", options->cycles, "K: cycles per run (default 15)")
      ->check(CLI::Range(1, 100000));
  converge
      ->add_option("--tolerance", options->tolerance,
                   "largest relative change of a converged period (default 0.05)")
      ->check(number_in(1e-6, 0.999));
  converge
      ->add_option("--lambda-floor", options->lambda_floor,
                   "Lambda changes are relative to at least this (default 0.1)")
      ->check(number_in(0.0, 10.0));
  converge
      ->add_option("--max-doublings", options->max_doublings,
                   "periods up to t0 * 2^this (default 6)")
      ->check(CLI::Range(1, 20));
  converge->add_option("--time-step-factors", options->time_step_factors,
                       "also run the converged period at these factors, e.g. 0.05,0.025");
  converge->add_option("-o,--output", options->output, "output folder (default: converge)");
  converge->add_option("-j,--jobs", options->jobs, "runs at a time (default: all cores)");
  converge->callback([options] { converge_command(*options); });

  add_dem_limits_command(*dem_app);

  auto* check =
      dem_app->add_subcommand("check", "validate a scene, print it resolved and the time step");
  common(check);
  check->callback([options] { check_command(*options); });

  add_dem_report_command(*dem_app);
}

}  // namespace shakedown::cli
