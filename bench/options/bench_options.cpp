/// @file
/// What each output option of a scene costs, so that what a scene does not need can be
/// seen to cost nothing: from one prepared packing of a scene it times
///   step        System::advance alone, under the constant load P0 (the physics step);
///   run, bare   the cyclic test with the energy ledger off, no snapshots, 4 history
///               samples per cycle;
///   + ledger    the same with the energy ledger on;
///   + snapshots the bare run with a snapshot after every cycle;
///   + history   the bare run with 1000 history samples per cycle;
///   as scene    the scene's own output settings,
/// each for the same number of cycles, and what one /history sample computes alone (in
/// microseconds and in steps), and prints seconds per cycle, nanoseconds per
/// disk-step and the cost relative to `step`. The cycle cost and the wall time of 1000
/// cycles (extrapolated from the measured cycles) are what the speed study's table quotes
/// (bench/peer/README.md).
///
/// Sample runs:
///   bench_options examples/quasistatic_biaxial.toml --cycles 3            # one thread
///   bench_options examples/quasistatic_biaxial.toml --cycles 3 --threads 2
/// The packing is prepared once and cached beside the build (bench_cache/).

#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "dem/kernel/system.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"

namespace {

namespace dem = shakedown::dem;

double seconds_of(const std::function<void()>& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cost of each output option of a scene (bench/options/bench_options.cpp)"};
  std::string scene_path;
  int cycles = 3, threads = 1;
  app.add_option("scene", scene_path, "scene file")->required()->check(CLI::ExistingFile);
  app.add_option("--cycles", cycles, "cycles per variant")->check(CLI::Range(1, 10000));
  app.add_option("--threads", threads, "threads of the step")->check(CLI::Range(1, 64));
  CLI11_PARSE(app, argc, argv);
  try {
    const std::vector<std::string> base_overrides = {
        "loading.cycles=" + std::to_string(cycles),
        "integration.threads=" + std::to_string(threads)};
    const dem::Scene scene = dem::read_scene(scene_path, base_overrides);
    const std::filesystem::path cache =
        std::filesystem::path(SHAKEDOWN_BENCH_CACHE_DIR) /
        ("options_" + std::filesystem::path(scene_path).stem().string() + ".h5");
    std::filesystem::create_directories(cache.parent_path());
    dem::Packing packing;
    if (std::filesystem::exists(cache)) {
      packing = dem::load_packing(cache.string(), scene);
    } else {
      fmt::print("preparing the packing of {} once (cached in {}) ...\n", scene_path,
                 cache.string());
      const double s = seconds_of([&] { packing = dem::prepare_sample(scene); });
      dem::save_packing(cache.string(), packing, scene);
      fmt::print("prepared in {:.1f} s\n", s);
    }
    const auto n = static_cast<double>(packing.particles.size());

    struct Variant {
      std::string name;
      std::vector<std::string> overrides;  // empty name of the first = the step alone
    };
    const std::vector<std::string> bare = {"output.energy_ledger=false",
                                           "output.snapshot_every_cycles=0",
                                           "output.samples_per_cycle=4"};
    auto with = [&](std::vector<std::string> extra) {
      std::vector<std::string> v = bare;
      v.insert(v.end(), extra.begin(), extra.end());
      return v;
    };
    const std::vector<Variant> variants = {
        {"run, bare", bare},
        {"+ ledger", with({"output.energy_ledger=true"})},
        {"+ snapshots", with({"output.snapshot_every_cycles=1"})},
        {"+ history 1000", with({"output.samples_per_cycle=1000"})},
        {"as scene", {}},
    };

    // The step alone: the bare scene's time step, constant load.
    std::vector<std::string> step_overrides = base_overrides;
    step_overrides.insert(step_overrides.end(), bare.begin(), bare.end());
    const dem::Scene step_scene = dem::read_scene(scene_path, step_overrides);
    dem::System step_system = dem::system_from_packing(step_scene, packing);
    const double t0 = step_scene.loading.period;
    const auto steps_per_cycle = static_cast<std::int64_t>(std::llround(t0 / step_system.dt()));
    const double step_s =
        seconds_of([&] { step_system.advance(steps_per_cycle * cycles); }) / cycles;
    const double step_ns = step_s / steps_per_cycle / n * 1e9;
    fmt::print("{} disks, {} threads, {} steps per cycle, {} cycles per variant\n",
               packing.particles.size(), threads, steps_per_cycle, cycles);
    fmt::print("{:<16} {:>10} {:>12} {:>10} {:>14}\n", "variant", "s/cycle", "ns/disk-step",
               "vs step", "1000 cycles");
    auto row = [&](const std::string& name, double per_cycle, std::int64_t spc) {
      const double ns = per_cycle / spc / n * 1e9;
      fmt::print("{:<16} {:>10.3f} {:>12.1f} {:>9.3f}x {:>12.1f} s\n", name, per_cycle, ns,
                 ns / step_ns, 1000.0 * per_cycle);
    };
    row("step", step_s, steps_per_cycle);
    // What a /history row computes from the state (its contacts' stress and elastic energy,
    // and the kinetic energy), alone, on the state the step reached: its cost in steps.
    constexpr int kSamples = 2000;
    double sink = 0.0;
    const double sample_s = seconds_of([&] {
                              for (int k = 0; k < kSamples; ++k) {
                                const dem::ContactMeasures m = step_system.contact_measures();
                                sink +=
                                    m.elastic_energy + m.stress[0] + step_system.kinetic_energy();
                              }
                            }) /
                            kSamples;
    fmt::print("{:<16} {:>10.2f} us {:>9.2f} steps{}\n", "one sample", sample_s * 1e6,
               sample_s / (step_s / static_cast<double>(steps_per_cycle)), sink == 0.0 ? " " : "");
    for (const Variant& v : variants) {
      std::vector<std::string> o = base_overrides;
      o.insert(o.end(), v.overrides.begin(), v.overrides.end());
      const dem::Scene s = dem::read_scene(scene_path, o);
      dem::System system = dem::system_from_packing(s, packing);
      dem::RunResult result;
      const double total = seconds_of([&] { result = dem::run_cyclic_test(system, s); });
      shakedown::require(result.complete, v.name + ": the run did not complete: " + result.status);
      row(v.name, total / cycles, result.steps_per_cycle);
    }
  } catch (const shakedown::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
