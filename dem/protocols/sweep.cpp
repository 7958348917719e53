#include "dem/protocols/sweep.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <optional>

#include <fmt/format.h>

#include "common/cycle_measures.hpp"
#include "common/error.hpp"
#include "common/output.hpp"
#include "common/parallel.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/run_files.hpp"

namespace shakedown::dem {

std::vector<SweepRun> run_sweep(
    const Scene& scene, const Packing& packing, const std::vector<double>& amplitudes,
    const std::string& folder, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress,
    const std::atomic<bool>* interrupt) {
  return run_sweep(scene, {SweepSample{scene.grains.seed, &packing, folder}}, amplitudes, jobs, csv,
                   progress, interrupt);
}

void declare_sweep_outputs(io::OutputPlan& plan, const Scene& scene,
                           const std::vector<std::uint64_t>& seeds, bool ensemble,
                           const std::vector<double>& amplitudes, const std::string& folder,
                           bool csv) {
  for (const std::uint64_t seed : seeds)
    for (const double amplitude : amplitudes)
      declare_run_outputs(plan,
                          sweep_run_path(sweep_sample_folder(folder, seed, ensemble), amplitude),
                          sweep_run_scene(scene, seed, amplitude), csv, /*lock=*/false);
  for (const std::uint64_t seed : seeds)
    plan.file((std::filesystem::path(sweep_sample_folder(folder, seed, ensemble)) / "packing.h5")
                  .string(),
              /*lock=*/false);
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

Shard parse_shard(const std::string& text, const std::string& option) {
  const std::string help = fmt::format(
      "{} '{}': give i/n, the slice i of n (whole numbers, 0 <= i < n <= 100000; run k of the "
      "sweep goes to slice k mod n), e.g. {} 0/4 … {} 3/4",
      option, text, option, option);
  const std::size_t slash = text.find('/');
  require(slash != std::string::npos, help);
  auto number = [&](const std::string& item) {
    require(!item.empty() && item.size() <= 6 &&
                std::all_of(item.begin(), item.end(), [](char c) { return c >= '0' && c <= '9'; }),
            help);
    return std::stoi(item);
  };
  Shard shard;
  shard.index = number(text.substr(0, slash));
  shard.count = number(text.substr(slash + 1));
  require(shard.count >= 1 && shard.count <= 100000 && shard.index < shard.count, help);
  return shard;
}

std::string sweep_sample_folder(const std::string& folder, std::uint64_t seed, bool ensemble) {
  return ensemble ? (std::filesystem::path(folder) / fmt::format("seed_{}", seed)).string()
                  : folder;
}

Scene sweep_sample_scene(const Scene& scene, std::uint64_t seed, std::size_t samples) {
  Scene s = scene;
  s.grains.seed = seed;
  if (samples > 1) s.integration.threads = 1;
  return s;
}

std::vector<Packing> prepare_sweep_samples(const Scene& scene, std::vector<SweepSample>& samples,
                                           const std::vector<char>& needed,
                                           const std::vector<char>& saved, int jobs,
                                           const SampleProgress& progress) {
  require(needed.size() == samples.size() && saved.size() == samples.size(),
          "prepare_sweep_samples: one needed and one saved flag per sample");
  std::vector<Packing> packings(samples.size());
  parallel_for(samples.size(), jobs, [&](std::size_t k) {
    if (!needed[k]) return;
    PreparationProgress report;
    if (progress)
      report = [&, k](const std::string& phase, double t, double ke) { progress(k, phase, t, ke); };
    packings[k] = make_sample(sweep_sample_scene(scene, samples[k].seed, samples.size()), report);
  });
  for (std::size_t k = 0; k < samples.size(); ++k) {
    std::filesystem::create_directories(samples[k].folder);
    samples[k].packing = needed[k] ? &packings[k] : nullptr;
    if (needed[k] && saved[k] && packings[k].report.source == "prepared")
      save_packing((std::filesystem::path(samples[k].folder) / "packing.h5").string(), packings[k],
                   sweep_sample_scene(scene, samples[k].seed, samples.size()));
  }
  return packings;
}

SweepRun run_sweep_run(const Scene& scene, const SweepSample& sample, double amplitude, bool csv,
                       const std::function<void(const CycleProgress&)>& progress,
                       const std::atomic<bool>* interrupt, bool resume, std::mutex& hdf5_mutex) {
  SweepRun run;
  run.seed = sample.seed;
  run.amplitude = amplitude;
  const Scene s = sweep_run_scene(scene, sample.seed, amplitude);
  const std::string output = sweep_run_path(sample.folder, amplitude);
  const std::string checkpoint_file = checkpoint_path(output);
  std::optional<RunCheckpoint> checkpoint;
  if (resume) {
    std::lock_guard lock(hdf5_mutex);
    const ResumeState state = resume_state(output, s);
    if (state == ResumeState::finished) {
      run.result = read_run(output);
      run.output = output;
      run.skipped = true;
      std::error_code ignored;
      std::filesystem::remove(checkpoint_file, ignored);
      return run;
    }
    if (state == ResumeState::resumable) checkpoint = read_checkpoint(checkpoint_file, s);
  }
  RunOptions options;
  std::optional<System> system;
  if (checkpoint) {
    system.emplace(s, checkpoint->system);
    options.resume = &*checkpoint;
    run.resumed_after = checkpoint->cycles_done;
  } else {
    require(sample.packing != nullptr,
            fmt::format("dem sweep: no sample for seed {} (run {} starts "
                        "afresh)",
                        sample.seed, output));
    system.emplace(system_from_packing(s, *sample.packing));
    options.preparation = sample.packing->report;
  }
  options.interrupt = interrupt;
  options.checkpoint_every = s.output.checkpoint_every_cycles;
  options.checkpoint = [&](const RunCheckpoint& c) {
    std::lock_guard lock(hdf5_mutex);
    write_checkpoint(checkpoint_file, s, c);
  };
  if (progress) options.progress = progress;
  RunResult result = run_cyclic_test(*system, s, options);
  std::lock_guard lock(hdf5_mutex);
  run.output = publish_run(output, s, result, csv);
  run.result = std::move(result);
  return run;
}

void require_distinct_amplitudes(const std::vector<double>& amplitudes) {
  for (std::size_t a = 0; a < amplitudes.size(); ++a)
    for (std::size_t b = a + 1; b < amplitudes.size(); ++b)
      require(fmt::format("{:.6g}", amplitudes[a]) != fmt::format("{:.6g}", amplitudes[b]),
              fmt::format("dem sweep: amplitudes {} and {} are the same to 6 digits (they "
                          "would write the same file); give distinct values",
                          amplitudes[a], amplitudes[b]));
}

std::vector<SweepRun> run_sweep_points(
    const Scene& scene, const std::vector<SweepSample>& samples,
    const std::vector<SweepPoint>& points, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress,
    const std::atomic<bool>* interrupt, bool resume) {
  for (const SweepPoint& p : points)
    require(p.sample < samples.size(), "dem sweep: a run names a sample that is not given");
  for (const SweepSample& sample : samples) std::filesystem::create_directories(sample.folder);
  std::vector<SweepRun> runs(points.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    runs[k].seed = samples[points[k].sample].seed;
    runs[k].amplitude = points[k].amplitude;
  }
  // The HDF5 C++ wrappers are not thread-safe: one file is written at a time.
  std::mutex write_mutex;
  parallel_for(
      points.size(), jobs,
      [&](std::size_t k) {
        std::function<void(const CycleProgress&)> report;
        if (progress) report = [&, k](const CycleProgress& p) { progress(k, p); };
        runs[k] = run_sweep_run(scene, samples[points[k].sample], points[k].amplitude, csv, report,
                                interrupt, resume, write_mutex);
      },
      interrupt);  // no new run starts after Ctrl-C
  return runs;
}

std::vector<SweepRun> run_sweep(
    const Scene& scene, const std::vector<SweepSample>& samples,
    const std::vector<double>& amplitudes, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress,
    const std::atomic<bool>* interrupt, bool resume, const Shard& shard) {
  require(!amplitudes.empty(), "dem sweep: no amplitudes given");
  require(!samples.empty(), "dem sweep: no sample given");
  require_distinct_amplitudes(amplitudes);
  const std::size_t na = amplitudes.size();
  std::vector<SweepRun> runs(samples.size() * na);
  std::vector<std::size_t> held;  // the run indices of this shard
  std::vector<SweepPoint> points;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    runs[k].seed = samples[k / na].seed;
    runs[k].amplitude = amplitudes[k % na];
    if (!shard.holds(k)) continue;
    held.push_back(k);
    points.push_back({k / na, amplitudes[k % na]});
  }
  std::function<void(std::size_t, const CycleProgress&)> report;
  if (progress) report = [&](std::size_t h, const CycleProgress& p) { progress(held[h], p); };
  std::vector<SweepRun> made =
      run_sweep_points(scene, samples, points, jobs, csv, report, interrupt, resume);
  for (std::size_t h = 0; h < held.size(); ++h) runs[held[h]] = std::move(made[h]);
  return runs;
}

Table sweep_summary_table(const std::vector<std::vector<double>>& rows) {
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
  for (const auto& row : rows) t.append_row(row);
  return t;
}

std::vector<double> sweep_summary_row(const SweepRun& r) {
  const LateMeasures m = late_measures(r.result.cycles);
  return {static_cast<double>(r.seed),
          r.amplitude,
          static_cast<double>(r.result.cycles_done),
          m.gamma_final,
          m.rate_late,
          m.eps_v_final,
          m.lambda_final,
          m.lambda_late,
          m.sliding_max,
          r.result.complete ? 1.0 : 0.0,
          r.result.collapsed ? 1.0 : 0.0,
          r.result.quasi_static.quasi_static ? 1.0 : 0.0};
}

Table sweep_summary(const std::vector<SweepRun>& runs) {
  std::vector<std::vector<double>> rows;
  for (const SweepRun& r : runs)
    if (!r.output.empty())  // never started (interrupted sweep): nothing to sum up
      rows.push_back(sweep_summary_row(r));
  return sweep_summary_table(rows);
}

}  // namespace shakedown::dem
