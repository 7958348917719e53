#include "dem/sweep.hpp"

#include <atomic>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <optional>

#include <fmt/format.h>

#include "common/cycle_measures.hpp"
#include "common/error.hpp"
#include "common/parallel.hpp"
#include "dem/checkpoint.hpp"

namespace shakedown::dem {

std::vector<SweepRun> run_sweep(
    const Scene& scene, const Packing& packing, const std::vector<double>& amplitudes,
    const std::string& folder, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress,
    const std::atomic<bool>* interrupt) {
  return run_sweep(scene, {SweepSample{scene.grains.seed, &packing, folder}}, amplitudes, jobs, csv,
                   progress, interrupt);
}

std::string sweep_run_path(const std::string& folder, double amplitude) {
  return (std::filesystem::path(folder) / fmt::format("dem_amp_{:.6g}.h5", amplitude)).string();
}

Scene sweep_run_scene(const Scene& scene, std::uint64_t seed, double amplitude) {
  Scene s = scene;
  s.grains.seed = seed;
  s.loading.amplitude = amplitude;
  s.integration.threads = 1;
  validate(s);
  return s;
}

std::vector<SweepRun> run_sweep(
    const Scene& scene, const std::vector<SweepSample>& samples,
    const std::vector<double>& amplitudes, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress,
    const std::atomic<bool>* interrupt, bool resume) {
  require(!amplitudes.empty(), "dem sweep: no amplitudes given");
  require(!samples.empty(), "dem sweep: no sample given");
  for (std::size_t a = 0; a < amplitudes.size(); ++a)
    for (std::size_t b = a + 1; b < amplitudes.size(); ++b)
      require(fmt::format("{:.6g}", amplitudes[a]) != fmt::format("{:.6g}", amplitudes[b]),
              fmt::format("dem sweep: amplitudes {} and {} are the same to 6 digits (they "
                          "would write the same file); give distinct values",
                          amplitudes[a], amplitudes[b]));
  for (const SweepSample& sample : samples) std::filesystem::create_directories(sample.folder);
  std::vector<SweepRun> runs(samples.size() * amplitudes.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    runs[k].seed = samples[k / amplitudes.size()].seed;
    runs[k].amplitude = amplitudes[k % amplitudes.size()];
  }
  // The HDF5 C++ wrappers are not thread-safe: one file is written at a time.
  std::mutex write_mutex;
  parallel_for(
      runs.size(), jobs,
      [&](std::size_t k) {
        const SweepSample& sample = samples[k / amplitudes.size()];
        const Scene s = sweep_run_scene(scene, sample.seed, runs[k].amplitude);
        const std::string output = sweep_run_path(sample.folder, runs[k].amplitude);
        const std::string checkpoint_file = checkpoint_path(output);
        std::optional<RunCheckpoint> checkpoint;
        if (resume) {
          std::lock_guard lock(write_mutex);
          const ResumeState state = resume_state(output, s);
          if (state == ResumeState::finished) {
            runs[k].result = read_run(output);
            runs[k].output = output;
            runs[k].skipped = true;
            std::error_code ignored;
            std::filesystem::remove(checkpoint_file, ignored);
            return;
          }
          if (state == ResumeState::resumable) checkpoint = read_checkpoint(checkpoint_file, s);
        }
        RunOptions options;
        std::optional<System> system;
        if (checkpoint) {
          system.emplace(s, checkpoint->system);
          options.resume = &*checkpoint;
          runs[k].resumed_after = checkpoint->cycles_done;
        } else {
          require(sample.packing != nullptr,
                  fmt::format("dem sweep: no sample for seed {} (run {} starts afresh)",
                              sample.seed, output));
          system.emplace(system_from_packing(s, *sample.packing));
          options.preparation = sample.packing->report;
        }
        options.interrupt = interrupt;
        options.checkpoint_every = s.output.checkpoint_every_cycles;
        options.checkpoint = [&](const RunCheckpoint& c) {
          std::lock_guard lock(write_mutex);
          write_checkpoint(checkpoint_file, s, c);
        };
        if (progress) options.progress = [&, k](const CycleProgress& p) { progress(k, p); };
        RunResult result = run_cyclic_test(*system, s, options);
        std::lock_guard lock(write_mutex);
        write_run(output, s, result);
        if (csv) write_run_csv(output, result);
        if (!result.status.starts_with("interrupted")) {
          std::error_code ignored;
          std::filesystem::remove(checkpoint_file, ignored);
        }
        runs[k].result = std::move(result);
        runs[k].output = output;
      },
      interrupt);  // no new run starts after Ctrl-C
  return runs;
}

Table sweep_summary(const std::vector<SweepRun>& runs) {
  Table t("sweep", "one row per run of a DEM sweep (sample seed and load amplitude)");
  t.add_column("seed", "1", "grains.seed of the sample");
  t.add_column("amplitude", "1", "relative load amplitude Delta sigma");
  t.add_column("cycles_done", "1", "cycles completed");
  t.add_column("gamma_final", "1", "permanent deviatoric strain after the last cycle");
  t.add_column("rate_late", "1", "mean dgamma/dN over the last quarter of the cycles");
  t.add_column("eps_v_final", "1", "permanent volumetric strain after the last cycle");
  t.add_column("Lambda_final", "1", "scaled dissipation of the last cycle");
  t.add_column("Lambda_late", "1", "median Lambda_N over the last quarter of the cycles");
  t.add_column("sliding_fraction_max", "1", "max n_s over all cycles");
  t.add_column("complete", "1", "1 if all cycles ran");
  t.add_column("collapsed", "1", "1 if stopped as incremental collapse");
  t.add_column("quasi_static", "1", "1 if the loops pass the quasi-static criterion");
  for (const SweepRun& r : runs) {
    if (r.output.empty()) continue;  // never started (interrupted sweep): nothing to sum up
    const LateMeasures m = late_measures(r.result.cycles);
    t.append_row({static_cast<double>(r.seed), r.amplitude,
                  static_cast<double>(r.result.cycles_done), m.gamma_final, m.rate_late,
                  m.eps_v_final, m.lambda_final, m.lambda_late, m.sliding_max,
                  r.result.complete ? 1.0 : 0.0, r.result.collapsed ? 1.0 : 0.0,
                  r.result.quasi_static.quasi_static ? 1.0 : 0.0});
  }
  return t;
}

}  // namespace shakedown::dem
