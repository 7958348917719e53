#pragma once
/// @file
/// `shakedown dem sweep` as a library job: the runs of a sweep (its design), which samples to
/// prepare and save, the shards' slices and their merge, the refinement rounds
/// (calibration/refinement.hpp), and the tables it writes. The command line, the main job
/// and the MPI form (pipeline/sweep_job_mpi.hpp) all drive it.
///
/// The design starts as the grid seeds × amplitudes in seed-major order (run k = sample
/// index × amplitudes + amplitude index); each refinement round appends its runs in the
/// order the plan gives them. Shard i of n makes the design's runs with k mod n = i. A
/// round is planned only from the files of the runs before it, and a run's file depends only
/// on its scene, seed and amplitude, so the design and every file are the same for any
/// `-j`, shard split or MPI rank count.
///
/// Folder: `<folder>/[seed_<s>/]dem_amp_<Δσ>.h5` per run, `packing.h5` per sample,
/// sweep_summary.csv (one row per run in design order), sweep_limits.csv (the onsets),
/// sweep_ensemble.csv (an ensemble: one row per amplitude), sweep_design.csv (one row per run:
/// its round and why it was added) and, when refining, sweep_refinement.json (why it stopped,
/// each onset's width) and sweep_refine_options.txt (the options a replay must repeat).

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "calibration/refinement.hpp"
#include "common/output.hpp"
#include "dem/protocols/sweep.hpp"
#include "dem/scene/scene.hpp"
#include "pipeline/console.hpp"

namespace shakedown::pipeline {

/// A sweep as its user gives it, checked (read_sweep_settings-style callers fill it).
struct SweepSettings {
  dem::Scene scene;                  ///< resolved (overrides and checkpoint interval applied)
  std::vector<double> amplitudes;    ///< Δσ of the first pass, on every sample
  std::vector<std::uint64_t> seeds;  ///< one sample per seed (one: the scene's grains.seed)
  bool ensemble = false;             ///< runs in <folder>/seed_<s>/ (needed to refine)
  std::string folder;                ///< where everything goes
  int jobs = 1;                      ///< runs (and preparations) at a time in one process
  bool csv = false;                  ///< also write each run's CSV tables
  bool resume = false;               ///< skip finished runs, continue from checkpoints
  /// Refine after the first pass (needs an ensemble); none: the grid only.
  std::optional<calibration::RefineOptions> refine;
  /// Called after each cycle of every run made here (the command line's test hook that
  /// kills the program at a given cycle); may be empty.
  std::function<void(int cycle)> after_cycle;
};

/// What a SweepJob is for.
enum class SweepRole {
  make,        ///< make runs (the whole sweep or a shard's slice)
  merge,       ///< read the runs the shards made and write the tables
  mpi_worker,  ///< make the runs an MPI rank is handed; claims nothing (rank 0 does)
};

/// One run of the design.
struct DesignRun {
  std::uint64_t seed = 0;
  double amplitude = 0.0;
  int round = 0;       ///< 0: the first pass
  std::string reason;  ///< why it was added ("grid" in the first pass)
};

/// How a job ended.
struct SweepOutcome {
  bool written = false;        ///< the tables were written (the sweep, or what it finished)
  bool interrupted = false;    ///< stopped by the console's interrupt (exit 130)
  bool stopped_early = false;  ///< a run stopped early without collapsing (exit 1)
  /// A shard that made its slice of a round whose other runs are not all finished yet: the
  /// refinement goes on when the shards are run again with --resume.
  bool waiting = false;
  bool refused = false;  ///< the MPI form: rank 0 refused the settings and said why (exit 2)
  int rounds = 0;        ///< refinement rounds in the design
  std::optional<calibration::RefinePlan> stop;  ///< how the refinement stopped (refining only)
  /// The exit status a program gives it: 130 interrupted, 2 refused, 1 a run stopped early.
  [[nodiscard]] int exit_status() const {
    return interrupted ? 130 : refused ? 2 : stopped_early ? 1 : 0;
  }
};

class SweepJob {
 public:
  /// Checks the settings (an Error names the option and range) and claims every name of
  /// the first pass (runs, packings, tables; the folder locked as a whole unless `shard`
  /// splits it, when the shard locks its own slice; merge: the runs are read, not written).
  SweepJob(SweepSettings settings, const Console& console, const dem::Shard& shard = {},
           SweepRole role = SweepRole::make);
  ~SweepJob();
  SweepJob(const SweepJob&) = delete;
  SweepJob& operator=(const SweepJob&) = delete;

  /// The sweep in this process: every run of the design (the shard's slice), round after
  /// round, then the tables (a shard writes none: `merge` does).
  SweepOutcome run();
  /// The tables of a sweep made by shards (or any mix of forms): every run of the design,
  /// replayed round by round, must be a finished run of this scene, else an Error names the
  /// missing ones and nothing is written.
  SweepOutcome merge();

  // The pieces the forms are made of (the MPI form drives them from its ranks).
  [[nodiscard]] const SweepSettings& settings() const { return settings_; }
  [[nodiscard]] const std::vector<DesignRun>& design() const { return design_; }
  [[nodiscard]] const std::vector<std::uint64_t>& seeds() const { return seeds_; }
  /// Refinement rounds in the design so far.
  [[nodiscard]] int rounds() const { return static_cast<int>(round_starts_.size()) - 1; }
  /// The first design index of round `round` (design().size() past the last).
  [[nodiscard]] std::size_t round_begin(int round) const;
  /// The file run k writes.
  [[nodiscard]] std::string run_path(std::size_t k) const;
  /// The folder of a sample's runs.
  [[nodiscard]] std::string sample_folder(std::uint64_t seed) const;
  /// The scene of run k.
  [[nodiscard]] dem::Scene run_scene(std::size_t k) const;
  /// The runs of [begin, end) whose files are not finished runs of their scenes.
  [[nodiscard]] std::vector<std::size_t> unfinished(std::size_t begin, std::size_t end) const;
  /// Plans the next round from the files of every run so far (all finished): appends its runs
  /// and returns true, or records why the refinement stops and returns false. False at once
  /// when not refining.
  bool plan_next_round();
  /// Appends a round planned elsewhere (the MPI form's rank 0), with its new samples.
  void add_round(const std::vector<calibration::PlannedRun>& runs,
                 const std::vector<std::uint64_t>& new_seeds);
  /// The last plan (refining, after plan_next_round).
  [[nodiscard]] const std::optional<calibration::RefinePlan>& last_plan() const { return plan_; }
  /// Claims the names of the runs of [begin, end) (a later round's), checked against the inputs.
  void claim_runs(std::size_t begin, std::size_t end);
  /// Writes the tables from every finished run of the design (see the file comment) and
  /// prints the onsets and the ensemble through the console.
  void write_tables(bool interrupted = false);
  /// Makes run k alone (one at a time: the MPI form), preparing its sample the first time one
  /// of its runs starts afresh here; `hdf5_mutex` serialises the HDF5 reads and writes.
  dem::SweepRun make_run(std::size_t k, std::mutex& hdf5_mutex);
  /// Tells how a run made here ended (status, time, file; a rate-dependence warning) and
  /// notes a run that stopped early.
  void describe_run(const dem::SweepRun& run);
  /// True once a run made here stopped early without collapsing (exit status 1).
  [[nodiscard]] bool stopped_early() const { return stopped_early_; }

 private:
  /// Makes the shard's runs of [begin, end) in this process, preparing the samples they
  /// need; false when interrupted.
  bool make_runs(std::size_t begin, std::size_t end);
  /// The design index of the first run of `seed`.
  [[nodiscard]] std::size_t first_run_of(std::uint64_t seed) const;
  /// The scene a sample is prepared with: sweep_sample_scene at the design's sample count.
  [[nodiscard]] dem::Scene sample_scene(std::uint64_t seed) const;
  void write_refinement_json(bool interrupted) const;
  /// Records the refinement's options (sweep_refine_options.txt) for a sweep made afresh, and
  /// checks a replay (--resume, --merge) gives the same ones.
  void check_refine_options(bool merge);
  /// The file run k's results are read from: what it left here if it finished, else a
  /// finished run of its scene under its name; empty if neither.
  [[nodiscard]] std::string finished_file(std::size_t k) const;
  void note_made(std::size_t k, const dem::SweepRun& run);

  SweepSettings settings_;
  Console console_;
  dem::Shard shard_;
  std::vector<DesignRun> design_;
  std::vector<std::uint64_t> seeds_;  ///< every sample of the design, in order
  std::vector<std::size_t> round_starts_;
  std::optional<calibration::RefinePlan> plan_;
  std::unique_ptr<io::OutputPlan> claim_;
  std::vector<std::unique_ptr<io::OutputPlan>> round_claims_;
  std::unique_ptr<io::OutputLock> shard_lock_;
  struct Samples;  ///< the packings prepared in this process, by seed
  std::unique_ptr<Samples> samples_;
  bool stopped_early_ = false;
  std::vector<std::string> made_;    ///< by design index: the file a run made here left
  std::vector<char> made_finished_;  ///< … and whether it is a finished run under its name
  std::vector<char> attempted_;      ///< … and whether this process was to make it
};

/// Tells how a DEM run ended: its status, cycles, time and file; that a finished run beside a
/// stopped one is kept; a rate-dependence warning; an output marked incomplete.
void tell_run_result(const Console& console, const dem::RunResult& result, const std::string& path);

/// True when this process was started by an MPI launcher with more than one rank (Open MPI's
/// OMPI_COMM_WORLD_SIZE, PMI launchers' PMI_SIZE): the sweep is then run_sweep_mpi's
/// (pipeline/sweep_job_mpi.hpp), or refused by a build without MPI.
bool started_by_mpi_launcher();

}  // namespace shakedown::pipeline
