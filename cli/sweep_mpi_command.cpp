// `mpirun -n K shakedown dem sweep …`: the sweep's runs spread over the ranks
// (dem/sweep_mpi.hpp). Built only with SHAKEDOWN_WITH_MPI.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>

#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "cli/sweep_command.hpp"
#include "common/error.hpp"
#include "dem/checkpoint.hpp"
#include "dem/sample.hpp"
#include "dem/sweep.hpp"
#include "dem/sweep_mpi.hpp"

namespace shakedown::cli {

namespace {

/// The sweep on this rank: runs handed out by rank 0; each rank prepares the samples of
/// the runs it is given (the first time it needs one) and saves a seed's packing.h5 when it
/// makes that seed's first amplitude (one writer per file).
void mpi_sweep_on_rank(const SweepSetup& setup, const dem::mpi::Session& session) {
  const dem::Scene& scene = setup.scene;
  const std::size_t na = setup.amplitudes.size();
  // Rank 0 holds the folder's lock for the whole job; the others start once it has it.
  std::unique_ptr<io::OutputPlan> plan;
  int locked = 1;
  if (session.rank() == 0) {
    try {
      plan = claim_sweep_outputs(setup, /*merge=*/false, /*lock_folder=*/true);
      std::filesystem::create_directories(setup.folder);
    } catch (const Error& e) {
      std::fprintf(stderr, "shakedown: error: %s\n", e.what());
      locked = 0;
    }
  }
  if (!dem::mpi::broadcast_from_root(locked)) {
    set_exit_status(2);
    return;
  }
  if (session.rank() == 0)
    std::fprintf(stderr,
                 "shakedown dem: sweeping %zu amplitudes on %zu sample(s) over %d MPI ranks "
                 "(one run per rank at a time, handed out by rank 0)\n",
                 na, setup.seeds.size(), session.size());
  const std::string who = fmt::format("rank {}", session.rank());
  ProgressPrinter printer(scene.output.progress_seconds, setup.quiet);
  std::map<std::size_t, dem::Packing> packings;  // per sample index, prepared when first needed
  std::mutex hdf5_mutex;                         // one run at a time here; HDF5 is not thread-safe
  auto run = [&](std::size_t k) -> dem::mpi::RunRow {
    const std::size_t sample_index = k / na;
    const double amplitude = setup.amplitudes[k % na];
    dem::SweepSample sample{setup.seeds[sample_index], nullptr, setup.sample_folder(sample_index)};
    std::filesystem::create_directories(sample.folder);
    const std::string output = dem::sweep_run_path(sample.folder, amplitude);
    const bool fresh =
        !setup.resume ||
        dem::resume_state(output, dem::sweep_run_scene(scene, sample.seed, amplitude)) ==
            dem::ResumeState::fresh;
    if (fresh) {
      auto it = packings.find(sample_index);
      if (it == packings.end()) {
        std::vector<dem::SweepSample> one{sample};
        const std::vector<char> needed{1}, saved{static_cast<char>(k % na == 0)};
        // One sample at a time on this rank, prepared with the ensemble's scene (the thread
        // count of sweep_sample_scene for all the samples), so it equals the other forms'.
        dem::Scene ensemble_scene = scene;
        if (setup.seeds.size() > 1) ensemble_scene.integration.threads = 1;
        std::vector<dem::Packing> made = dem::prepare_sweep_samples(
            ensemble_scene, one, needed, saved, 1,
            [&](std::size_t, const std::string& phase, double t, double ke) {
              if (g_interrupted) throw Error("interrupted while preparing a sample");
              printer.update(
                  fmt::format("{} prepare seed {}: {} t = {:.4g}  kinetic energy/disk "
                              "= {:.3g}",
                              who, sample.seed, phase, t, ke));
            });
        it = packings.emplace(sample_index, std::move(made[0])).first;
      } else if (k % na == 0 && it->second.report.source == "prepared") {
        dem::save_packing((std::filesystem::path(sample.folder) / "packing.h5").string(),
                          it->second,
                          dem::sweep_sample_scene(scene, sample.seed, setup.seeds.size()));
      }
      sample.packing = &it->second;
    }
    dem::SweepRun r = dem::run_sweep_run(
        scene, sample, amplitude, setup.csv,
        [&](const dem::CycleProgress& p) {
          printer.update(fmt::format("{} seed {} amplitude {:.4g}: cycle {}/{}  gamma = {:.6g}",
                                     who, sample.seed, amplitude, p.cycle, p.cycles, p.gamma));
          maybe_kill(p.cycle);
        },
        &g_interrupted, setup.resume, hdf5_mutex);
    printer.finish();
    if (r.skipped) {
      std::fprintf(stderr, "shakedown dem: %s is a finished run; skipped\n", r.output.c_str());
    } else {
      if (r.resumed_after > 0)
        std::fprintf(stderr, "shakedown dem: %s resumed after cycle %d\n", r.output.c_str(),
                     r.resumed_after);
      report_sweep_run(r.result, r.output);
    }
    return dem::sweep_summary_row(r);
  };
  const std::vector<dem::mpi::RunRow> rows =
      dem::mpi::distribute_runs(session, setup.run_count(), run, &g_interrupted);
  if (session.rank() != 0) return;

  std::vector<std::vector<double>> summary_rows;
  std::vector<std::string> finished;
  constexpr std::size_t kComplete = 9, kCollapsed = 10;  // sweep_summary's column order
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (rows[k].empty()) {
      std::fprintf(stderr, "shakedown dem: %s: not started (interrupted)\n",
                   setup.run_path(k).c_str());
      set_exit_status(130);
      continue;
    }
    summary_rows.push_back(rows[k]);
    if (rows[k][kComplete] == 1.0 || rows[k][kCollapsed] == 1.0)
      finished.push_back(setup.run_path(k));
  }
  write_sweep_outputs(setup, dem::sweep_summary_table(summary_rows), finished);
}

}  // namespace

void mpi_sweep(const SweepSetup& setup) {
  dem::mpi::Session session;
  try {
    mpi_sweep_on_rank(setup, session);
  } catch (const std::exception& e) {
    // One rank's error: the others would wait for it forever. The run files written so far
    // are complete (atomic); --resume continues.
    std::fprintf(stderr, "shakedown: error on MPI rank %d of %d: %s\n", session.rank(),
                 session.size(), e.what());
    dem::mpi::Session::abort(2);
  }
}

}  // namespace shakedown::cli
