#include "pipeline/dem_run_job.hpp"

#include <cmath>
#include <filesystem>
#include <optional>

#include <fmt/format.h>
#include <fmt/printf.h>

#include "common/error.hpp"
#include "common/output.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/run_files.hpp"
#include "pipeline/sweep_job.hpp"

namespace shakedown::pipeline {

dem::Packing prepare_sample(const dem::Scene& scene, const Console& console) {
  if (scene.preparation.from_file.empty())
    console.tell(fmt::sprintf("preparing a %d-disk sample (central field, then P0 = %g %s)",
                              scene.grains.count, scene.loading.p0, scene.stress_unit()));
  dem::Packing packing =
      dem::make_sample(scene, [&](const std::string& phase, double t, double ke) {
        if (console.interrupted())
          throw Error("interrupted while preparing the sample; nothing was written");
        console.update(fmt::format("prepare: {} t = {:.4g} {}  kinetic energy/disk = {:.3g}", phase,
                                   t, scene.time_unit(), ke));
      });
  console.done();
  const dem::PreparationReport& r = packing.report;
  console.tell(fmt::sprintf("sample %s: packing fraction %.4f, coordination %.3f%s", r.source,
                            r.packing_fraction, r.coordination_number,
                            r.source == "prepared"
                                ? fmt::format(", prepared in {:.4g} {}", r.time, scene.time_unit())
                                : ""));
  return packing;
}

void tell_setup(const Console& console, const dem::Scene& scene, const dem::TimeStepInfo& step) {
  console.tell(fmt::sprintf(
      "%d disks, %s law, %s, dt = %.6g %s (%.4g of the shortest contact period %.6g), %lld steps "
      "per cycle",
      scene.grains.count,
      scene.contact.normal_law == dem::NormalLaw::overlap_area ? "overlap-area" : "linear",
      scene.integration.integrator == dem::IntegratorKind::gear5 ? "Gear 5th order"
                                                                 : "velocity Verlet",
      step.dt, scene.time_unit(), step.factor, step.shortest_period,
      static_cast<long long>(std::llround(scene.loading.period / step.dt))));
}

std::string cycle_progress_line(const dem::CycleProgress& p) {
  const double eta = p.cycle > 0 ? p.elapsed_seconds / p.cycle * (p.cycles - p.cycle) : NAN;
  return fmt::format("cycle {}/{}  gamma = {:.6g}  Lambda = {:.4g}  elapsed {}  left ~{}", p.cycle,
                     p.cycles, p.gamma, p.lambda, format_duration(p.elapsed_seconds),
                     format_duration(eta));
}

DemRunOutcome run_dem(const dem::Scene& scene, const DemRunJob& job, const Console& console) {
  const std::string out = !job.output.empty() ? job.output
                          : scene.source.empty()
                              ? std::string("run.h5")  // a scene built in code
                              : std::filesystem::path(scene.source).stem().string() + ".h5";
  io::check_output_file(out);
  io::OutputPlan plan;  // every name checked and locked until the files are written
  plan.input(scene.source);
  plan.input(scene.preparation.from_file);
  dem::declare_run_outputs(plan, out, scene, job.csv, /*lock=*/true);
  plan.claim();
  const std::string checkpoint_file = dem::checkpoint_path(out);
  std::optional<dem::RunCheckpoint> checkpoint;
  DemRunOutcome outcome;
  if (job.resume) {
    switch (dem::resume_state(out, scene)) {
      case dem::ResumeState::finished: {
        std::error_code ignored;
        std::filesystem::remove(checkpoint_file, ignored);
        console.tell(out + " is a finished run of this scene; nothing to do");
        return outcome;
      }
      case dem::ResumeState::resumable:
        checkpoint = dem::read_checkpoint(checkpoint_file, scene);
        break;
      case dem::ResumeState::fresh:
        console.tell("no checkpoint " + checkpoint_file + ": starting from the beginning");
        break;
    }
  }
  std::optional<dem::System> system;
  dem::RunOptions options;
  if (checkpoint) {
    system.emplace(scene, checkpoint->system);
    options.resume = &*checkpoint;
    console.tell(fmt::format("resuming {} after cycle {} of {} from {}", out,
                             checkpoint->cycles_done, scene.loading.cycles, checkpoint_file));
  } else {
    const dem::Packing packing = prepare_sample(scene, console);
    system.emplace(dem::system_from_packing(scene, packing));
    options.preparation = packing.report;
  }
  tell_setup(console, scene, dem::derive_time_step(scene, system->particles()));
  options.interrupt = console.interrupt;
  options.checkpoint_every = scene.output.checkpoint_every_cycles;
  options.checkpoint = [&](const dem::RunCheckpoint& c) {
    dem::write_checkpoint(checkpoint_file, scene, c);
  };
  options.progress = [&](const dem::CycleProgress& p) {
    console.update(cycle_progress_line(p), /*now=*/p.cycle == p.cycles);
    if (job.after_cycle) job.after_cycle(p.cycle);
  };
  outcome.result = dem::run_cyclic_test(*system, scene, options);
  console.done();
  const dem::RunResult& r = outcome.result;
  outcome.written = dem::publish_run(out, scene, r, job.csv);
  tell_run_result(console, r, outcome.written);
  if (!r.complete && !r.collapsed) outcome.exit_status = console.interrupted() ? 130 : 1;
  if (dem::interrupted(r) && std::filesystem::exists(checkpoint_file))
    console.tell("continue with --resume (from " + checkpoint_file + ")");
  return outcome;
}

void save_sample(const dem::Scene& scene, const std::string& output, const Console& console) {
  const std::string out = output.empty() ? "packing.h5" : output;
  io::check_output_file(out);
  io::OutputPlan plan;
  plan.input(scene.source);
  plan.input(scene.preparation.from_file);
  plan.file(out);
  plan.claim();
  const dem::Packing packing = prepare_sample(scene, console);
  dem::save_packing(out, packing, scene);
  console.tell(fmt::format("wrote {} (use it with preparation.from_file = \"{}\")", out, out));
}

void check_scene(const dem::Scene& scene, const Console& console) {
  std::string text = dem::to_toml(scene);
  if (text.ends_with('\n')) text.pop_back();
  console.print(text);
  double side = 0.0;
  const dem::Particles disks = dem::generate_disks(scene, &side);
  tell_setup(console, scene, dem::derive_time_step(scene, disks));
}

}  // namespace shakedown::pipeline
