#pragma once
/// @file
/// Several load amplitudes Δσ from one prepared sample, run in parallel (one run per
/// core), as in the paper's sweeps.

#include <string>
#include <vector>

#include "common/table.hpp"
#include "dem/biaxial.hpp"

namespace shakedown::dem {

/// One amplitude of a sweep.
struct SweepRun {
  std::uint64_t seed = 0;  ///< grains.seed of the sample it ran on
  double amplitude = 0.0;
  std::string output;  ///< HDF5 file written
  RunResult result;
  bool skipped = false;   ///< resume: the file was a finished run; `result` is read from it
  int resumed_after = 0;  ///< resume: the cycle of the checkpoint it continued from (0: none)
};

/// One prepared sample of an ensemble sweep and the folder its runs are written to.
struct SweepSample {
  std::uint64_t seed = 0;
  const Packing* packing = nullptr;  ///< may be null if `resume` needs no fresh run of it
  std::string folder;
};

/// Runs every amplitude on every sample, `jobs` runs at a time from one shared queue (each
/// run with one thread), writing `<sample folder>/dem_amp_<Δσ>.h5` (and CSV if `csv`).
/// Runs are in sample-major order; `progress` gets the run's index in that order. After an
/// interrupt, runs that never started keep their seed and amplitude and an empty `output`.
/// Each run writes `<output>.checkpoint.h5` every output.checkpoint_every_cycles cycles
/// (removed when the run finishes). With `resume`, a run whose file is finished is skipped
/// (its result read back), one with a checkpoint continues from it, the others start
/// (dem/checkpoint.hpp resume_state); a run of another scene under the same name is an Error.
std::vector<SweepRun> run_sweep(
    const Scene& scene, const std::vector<SweepSample>& samples,
    const std::vector<double>& amplitudes, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress = {},
    const std::atomic<bool>* interrupt = nullptr, bool resume = false);

/// The file `run_sweep` writes for `amplitude` in `folder`: `<folder>/dem_amp_<Δσ>.h5`.
std::string sweep_run_path(const std::string& folder, double amplitude);

/// The scene of one sweep run: `scene` at `seed` and `amplitude`, one thread.
Scene sweep_run_scene(const Scene& scene, std::uint64_t seed, double amplitude);

/// Runs `scene` at each amplitude from `packing`, `jobs` runs at a time (each run with
/// one thread), writing `<folder>/dem_amp_<Δσ>.h5` (and CSV if `csv`). `progress` is
/// called from worker threads (it must be thread-safe) with the amplitude's index.
std::vector<SweepRun> run_sweep(
    const Scene& scene, const Packing& packing, const std::vector<double>& amplitudes,
    const std::string& folder, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress = {},
    const std::atomic<bool>* interrupt = nullptr);

/// One row per run that started (runs an interrupt kept from starting are left out): seed,
/// amplitude, final γ, mean ratcheting rate over the last quarter
/// of the cycles, final Λ, max n_s, status flags, quasi-static verdict.
Table sweep_summary(const std::vector<SweepRun>& runs);

}  // namespace shakedown::dem
