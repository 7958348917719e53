// `shakedown dem …`: prepare a sample, run one cyclic biaxial test, sweep amplitudes.
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "cli/sample_progress.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "dem/biaxial.hpp"
#include "dem/sample.hpp"
#include "dem/sweep.hpp"

namespace shakedown::cli {

namespace {

int g_exit_status = 0;

struct DemOptions {
  std::string scene_path;
  std::vector<std::string> overrides;
  std::string output;
  bool csv = false;
  bool quiet = false;
  std::string amplitudes;
  int jobs = 0;
};

std::vector<double> parse_amplitudes(const std::string& text) {
  std::vector<double> values;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = text.find(',', pos);
    const std::string item =
        text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    require(!item.empty() && end && *end == '\0' && std::isfinite(v) && v >= 0.0 && v <= 100.0,
            "--amplitudes: '" + item +
                "' is not a number in 0 … 100 (comma-separated list, e.g. 1e-4,0.01,0.1)");
    values.push_back(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return values;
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

void report_result(const dem::RunResult& r, const std::string& path) {
  std::fprintf(stderr, "shakedown dem: %s after %d cycles in %s; wrote %s\n", r.status.c_str(),
               r.cycles_done, format_duration(r.wall_seconds).c_str(), path.c_str());
  if (!r.complete && !r.collapsed) {
    std::fprintf(stderr, "shakedown dem: the output is marked incomplete (/meta complete = 0)\n");
    set_exit_status(g_interrupted ? 130 : 1);
  }
}

void run_command(const DemOptions& o) {
  const dem::Scene scene = dem::read_scene(o.scene_path, o.overrides);
  ProgressPrinter printer(scene.output.progress_seconds, o.quiet);
  dem::Packing packing = prepare_with_progress(scene, printer, "dem");
  dem::System system = dem::system_from_packing(scene, packing);
  const dem::TimeStepInfo step = dem::derive_time_step(scene, packing.particles);
  print_setup(scene, step, std::llround(scene.loading.period / step.dt));
  dem::RunOptions options;
  options.interrupt = &g_interrupted;
  options.progress = [&](const dem::CycleProgress& p) {
    printer.update(progress_line(p), p.cycle == p.cycles);
  };
  dem::RunResult result = dem::run_cyclic_test(system, scene, options);
  printer.finish();
  result.preparation = packing.report;
  const std::string out =
      o.output.empty() ? std::filesystem::path(o.scene_path).stem().string() + ".h5" : o.output;
  dem::write_run(out, scene, result);
  if (o.csv) dem::write_run_csv(out, result);
  report_result(result, out);
}

void prepare_command(const DemOptions& o) {
  const dem::Scene scene = dem::read_scene(o.scene_path, o.overrides);
  ProgressPrinter printer(scene.output.progress_seconds, o.quiet);
  const dem::Packing packing = prepare_with_progress(scene, printer, "dem");
  const std::string out = o.output.empty() ? "packing.h5" : o.output;
  dem::save_packing(out, packing, scene);
  std::fprintf(stderr, "shakedown dem: wrote %s (use it with preparation.from_file = \"%s\")\n",
               out.c_str(), out.c_str());
}

void sweep_command(const DemOptions& o) {
  const dem::Scene scene = dem::read_scene(o.scene_path, o.overrides);
  const std::vector<double> amplitudes = parse_amplitudes(o.amplitudes);
  ProgressPrinter printer(scene.output.progress_seconds, o.quiet);
  const dem::Packing packing = prepare_with_progress(scene, printer, "dem");
  const std::string folder = o.output.empty() ? "sweep" : o.output;
  std::filesystem::create_directories(folder);
  if (packing.report.source == "prepared")
    dem::save_packing((std::filesystem::path(folder) / "packing.h5").string(), packing, scene);
  const int jobs = o.jobs > 0 ? o.jobs : std::max(1u, std::thread::hardware_concurrency());
  std::fprintf(stderr, "shakedown dem: sweeping %zu amplitudes, %d at a time\n", amplitudes.size(),
               jobs);
  const auto runs = dem::run_sweep(
      scene, packing, amplitudes, folder, jobs, o.csv,
      [&](std::size_t k, const dem::CycleProgress& p) {
        printer.update(fmt::format("amplitude {:.4g}: {}", amplitudes[k], progress_line(p)));
      },
      &g_interrupted);
  printer.finish();
  const auto summary = dem::sweep_summary(runs);
  const std::string summary_path = (std::filesystem::path(folder) / "sweep_summary.csv").string();
  io::write_csv(summary_path, summary);
  for (const auto& r : runs) report_result(r.result, r.output);
  std::fprintf(stderr, "shakedown dem: wrote %s\n", summary_path.c_str());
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
  sweep->add_option("-o,--output", options->output, "output folder (default: sweep)");
  sweep->add_option("-j,--jobs", options->jobs, "runs at a time (default: all cores)");
  sweep->add_flag("--csv", options->csv, "also write CSV tables");
  sweep->callback([options] { sweep_command(*options); });

  auto* check =
      dem_app->add_subcommand("check", "validate a scene, print it resolved and the time step");
  common(check);
  check->callback([options] { check_command(*options); });
}

}  // namespace shakedown::cli
