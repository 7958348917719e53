#pragma once
/// @file
/// Several load amplitudes Δσ from one prepared sample, run in parallel (one run per
/// core), as in the paper's sweeps.

#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "common/table.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"

namespace shakedown::io {
class OutputPlan;
}  // namespace shakedown::io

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

/// One slice of a sweep's runs, for job arrays (`dem sweep --shard i/n`): the runs are
/// numbered k = sample index × amplitudes + amplitude index (sample-major, the order of
/// run_sweep), and shard i of n holds the runs with k mod n = i. The assignment depends only
/// on the run list, so n shards run one after the other (or side by side) make every run
/// exactly once. The default holds every run.
struct Shard {
  int index = 0;  ///< i, 0 ≤ i < count
  int count = 1;  ///< n ≥ 1
  [[nodiscard]] bool holds(std::size_t run) const noexcept {
    return run % static_cast<std::size_t>(count) == static_cast<std::size_t>(index);
  }
};

/// Reads "i/n" (0 ≤ i < n ≤ 100000). Throws Error naming `option` and the allowed range.
Shard parse_shard(const std::string& text, const std::string& option = "--shard");

/// The folder of one sample's runs: `folder` itself for a single sample, else
/// `<folder>/seed_<seed>` (an ensemble).
std::string sweep_sample_folder(const std::string& folder, std::uint64_t seed, bool ensemble);

/// The scene one sample of an ensemble of `samples` is prepared with: `scene` at `seed`,
/// and one thread when there are several samples (their preparations run side by side; a
/// packing does not depend on the thread count).
Scene sweep_sample_scene(const Scene& scene, std::uint64_t seed, std::size_t samples);

/// Preparation progress of sample `k` (its index in `samples`): phase, simulated time,
/// kinetic energy per disk. Called from worker threads; it may throw to stop (e.g. Error on
/// an interrupt).
using SampleProgress =
    std::function<void(std::size_t k, const std::string& phase, double t, double ke)>;

/// Prepares (or loads, preparation.from_file) the sample of every entry of `samples` whose
/// `needed[k]` is set, `jobs` at a time (sweep_sample_scene), and points its `packing` at
/// it; the others keep a null packing. A prepared sample with `saved[k]` set is saved as
/// `<folder>/packing.h5` (folders are created), on the calling thread (the HDF5 C++
/// wrappers are not thread-safe). The returned packings are the ones pointed at: keep them
/// alive and in place while the samples are used. `dem sweep` and `pipeline::run_demo` both
/// prepare their samples with it.
std::vector<Packing> prepare_sweep_samples(const Scene& scene, std::vector<SweepSample>& samples,
                                           const std::vector<char>& needed,
                                           const std::vector<char>& saved, int jobs,
                                           const SampleProgress& progress = {});

/// Runs every amplitude on every sample, `jobs` runs at a time from one shared queue (each
/// run with one thread), writing `<sample folder>/dem_amp_<Δσ>.h5` (and CSV if `csv`).
/// Runs are in sample-major order; `progress` gets the run's index in that order. After an
/// interrupt, runs that never started keep their seed and amplitude and an empty `output`.
/// Each run writes `<output>.checkpoint.h5` every output.checkpoint_every_cycles cycles
/// (removed when the run finishes). With `resume`, a run whose file is finished is skipped
/// (its result read back), one with a checkpoint continues from it, the others start
/// (dem/io/checkpoint.hpp resume_state); a run of another scene under the same name is an Error.
/// Only the runs `shard` holds are made; the others are returned as never started (empty
/// `output`), and their samples may have a null packing.
std::vector<SweepRun> run_sweep(
    const Scene& scene, const std::vector<SweepSample>& samples,
    const std::vector<double>& amplitudes, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress = {},
    const std::atomic<bool>* interrupt = nullptr, bool resume = false, const Shard& shard = {});

/// One run of a sweep given as a list: the sample (an index into the samples) and Δσ.
struct SweepPoint {
  std::size_t sample = 0;
  double amplitude = 0.0;
};

/// The runs `points`, `jobs` at a time from one shared queue (each with one thread), as
/// run_sweep makes its runs (resume, checkpoints, files); `progress` gets the index into
/// `points`. Runs an interrupt kept from starting keep their seed and amplitude and an empty
/// `output`. A sample may have a null packing if no run of it starts afresh.
std::vector<SweepRun> run_sweep_points(
    const Scene& scene, const std::vector<SweepSample>& samples,
    const std::vector<SweepPoint>& points, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress = {},
    const std::atomic<bool>* interrupt = nullptr, bool resume = false);

/// Throws Error if two amplitudes are the same to 6 digits (they would write one file).
void require_distinct_amplitudes(const std::vector<double>& amplitudes);

/// One run of a sweep: `scene` at the sample's seed and `amplitude` from the sample's
/// packing (or its checkpoint with `resume`), written to sweep_run_path(sample.folder,
/// amplitude) (and CSV if `csv`). `hdf5_mutex` serialises the HDF5 reads and writes of the
/// runs made side by side in one process. This is run_sweep's body, for callers that hand
/// out runs themselves (the MPI sweep).
SweepRun run_sweep_run(const Scene& scene, const SweepSample& sample, double amplitude, bool csv,
                       const std::function<void(const CycleProgress&)>& progress,
                       const std::atomic<bool>* interrupt, bool resume, std::mutex& hdf5_mutex);

/// The file `run_sweep` writes for `amplitude` in `folder`: `<folder>/dem_amp_<Δσ>.h5`.
std::string sweep_run_path(const std::string& folder, double amplitude);

/// The scene of one sweep run: `scene` at `seed` and `amplitude`, one thread.
Scene sweep_run_scene(const Scene& scene, std::uint64_t seed, double amplitude);

/// Declares in `plan` every name the runs and samples of a sweep into `folder` write: each
/// run's files (declare_run_outputs for its sweep_run_scene, unlocked: the caller locks the
/// folder) under sweep_run_path(sweep_sample_folder(folder, seed, ensemble), amplitude), runs
/// in sample-major order, then each sample's packing.h5. `dem sweep` and the Python module's
/// sweep claim these before any work.
void declare_sweep_outputs(io::OutputPlan& plan, const Scene& scene,
                           const std::vector<std::uint64_t>& seeds, bool ensemble,
                           const std::vector<double>& amplitudes, const std::string& folder,
                           bool csv);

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

/// The values of `run`'s row of sweep_summary (in its column order).
std::vector<double> sweep_summary_row(const SweepRun& run);

/// A sweep_summary table of rows made by sweep_summary_row (in the order given).
Table sweep_summary_table(const std::vector<std::vector<double>>& rows);

}  // namespace shakedown::dem
