#pragma once
/// @file
/// `shakedown dem sweep`'s pieces shared by its three forms: the whole sweep or one shard of
/// it in one process (cli/dem_commands.cpp), the shards' merge, and the sweep spread over
/// MPI ranks (cli/sweep_mpi_command.cpp, built only with SHAKEDOWN_WITH_MPI).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/output.hpp"

#include "common/table.hpp"
#include "dem/scene.hpp"
#include "dem/sweep.hpp"

namespace shakedown::cli {

/// A sweep as the command line gives it, checked: the runs are numbered k = sample index ×
/// amplitudes + amplitude index (sample-major), the numbering of shards and MPI ranks.
struct SweepSetup {
  dem::Scene scene;                  ///< resolved (overrides, --checkpoint-every applied)
  std::vector<double> amplitudes;    ///< Δσ of each run of a sample
  std::vector<std::uint64_t> seeds;  ///< one sample per seed (one: the scene's grains.seed)
  bool ensemble = false;             ///< --seeds given: runs in <folder>/seed_<s>/
  std::string folder;                ///< -o
  int jobs = 1;                      ///< runs at a time in one process
  bool csv = false;
  bool resume = false;
  bool quiet = false;

  [[nodiscard]] std::size_t run_count() const { return seeds.size() * amplitudes.size(); }
  [[nodiscard]] std::string sample_folder(std::size_t sample) const {
    return dem::sweep_sample_folder(folder, seeds[sample], ensemble);
  }
  /// The file run k writes.
  [[nodiscard]] std::string run_path(std::size_t k) const {
    return dem::sweep_run_path(sample_folder(k / amplitudes.size()),
                               amplitudes[k % amplitudes.size()]);
  }
};

/// Claims every name the sweep writes (io::OutputPlan): its runs' files (dem/run_files.hpp),
/// the samples' packing.h5, sweep_summary.csv, sweep_limits.csv and sweep_ensemble.csv,
/// checked against the scene and the packing it loads (`merge`: the runs are read, not
/// written), with the folder locked as a whole when `lock_folder` (a shard locks its own
/// slice). Before any work.
std::unique_ptr<io::OutputPlan> claim_sweep_outputs(const SweepSetup& setup, bool merge,
                                                    bool lock_folder);

/// Writes `<folder>/sweep_summary.csv` (`summary`, a dem::sweep_summary table),
/// `<folder>/sweep_limits.csv` (the onsets: calibration::limits_csv) and, for an ensemble,
/// `<folder>/sweep_ensemble.csv` from the run files in `finished` (complete or collapsed
/// runs), printing the onsets and the ensemble's table.
void write_sweep_outputs(const SweepSetup& setup, const Table& summary,
                         const std::vector<std::string>& finished);

/// Prints how a run ended and sets the exit status (1: stopped early, 130: interrupted).
void report_sweep_run(const dem::RunResult& result, const std::string& path);

/// After each cycle: kills the program with SIGKILL when a test asked for it at this cycle
/// (environment variable SHAKEDOWN_KILL_AFTER_CYCLE, docs/dem.md "Checkpoints and --resume";
/// its checkpoint, if one was due, is written by then).
void maybe_kill(int cycle);

/// `mpirun -n K shakedown dem sweep …` (cli/sweep_mpi_command.cpp): true when this process
/// was started by an MPI launcher with more than one rank; `mpi_sweep` then makes the sweep.
bool started_by_mpi_launcher();
void mpi_sweep(const SweepSetup& setup);

}  // namespace shakedown::cli
