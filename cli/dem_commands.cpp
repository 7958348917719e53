// `shakedown dem …`: prepare a sample, run one cyclic biaxial test, sweep amplitudes, find
// the period a run converges at, check a scene; each a call of pipeline/.
#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cli/commands.hpp"
#include "cli/dem_report_command.hpp"
#include "dem/scene/scene.hpp"
#include "pipeline/converge_job.hpp"
#include "pipeline/dem_run_job.hpp"
#include "pipeline/sweep_request.hpp"
#ifdef SHAKEDOWN_WITH_MPI
#include "pipeline/sweep_job_mpi.hpp"
#endif

namespace shakedown::cli {

namespace {

struct DemOptions {
  std::string scene_path;
  std::vector<std::string> overrides;
  bool quiet = false;
  int checkpoint_every = -1;  ///< -1: the scene's output.checkpoint_every_cycles
  std::string packing;        ///< dem prepare -o
  bool report = false;        ///< dem sweep --report
  pipeline::DemRunJob run;
  pipeline::SweepRequest sweep;
  pipeline::ConvergeJob converge;
};

/// After each cycle: kills the program with SIGKILL when a test asked for it at this cycle
/// (environment variable SHAKEDOWN_KILL_AFTER_CYCLE, docs/dem.md "Checkpoints and --resume";
/// its checkpoint, if one was due, is written by then).
void maybe_kill(int cycle) {
  static const int kill_after = [] {
    const char* value = std::getenv("SHAKEDOWN_KILL_AFTER_CYCLE");
    return value ? std::atoi(value) : 0;
  }();
  if (kill_after > 0 && cycle == kill_after) ::kill(::getpid(), SIGKILL);
}

/// The command's scene, its overrides and --checkpoint-every applied.
dem::Scene scene_of(const DemOptions& o) {
  dem::Scene scene = dem::read_scene(o.scene_path, o.overrides);
  if (o.checkpoint_every >= 0) scene.output.checkpoint_every_cycles = o.checkpoint_every;
  return scene;
}

pipeline::Console console_of(const dem::Scene& scene, const DemOptions& o) {
  return console_for("dem", scene.output.progress_seconds, o.quiet);
}

void sweep_command(DemOptions& o) {
  dem::Scene scene = scene_of(o);
  const pipeline::Console console = console_of(scene, o);
  o.sweep.after_cycle = maybe_kill;
  pipeline::MpiSweep mpi;
#ifdef SHAKEDOWN_WITH_MPI
  mpi = pipeline::run_sweep_mpi;
#endif
  set_exit_status(
      pipeline::run_sweep_request(std::move(scene), o.sweep, console, mpi).exit_status());
}

}  // namespace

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
  run->add_option("-o,--output", options->run.output, "HDF5 output file (default: <scene>.h5)");
  run->add_flag("--csv", options->run.csv,
                "also write <output>_history.csv and <output>_cycles.csv");
  run->add_flag("--resume", options->run.resume,
                "continue a killed run from <output>.checkpoint.h5 (nothing to do if <output> "
                "is finished; from the start if there is no checkpoint)");
  run->add_option("--checkpoint-every", options->checkpoint_every,
                  "cycles between checkpoints (default: output.checkpoint_every_cycles, 5; 0: "
                  "none)")
      ->check(CLI::Range(0, 10'000'000));
  run->callback([options] {
    const dem::Scene scene = scene_of(*options);
    options->run.after_cycle = maybe_kill;
    set_exit_status(
        pipeline::run_dem(scene, options->run, console_of(scene, *options)).exit_status);
  });

  auto* prepare = dem_app->add_subcommand("prepare", "prepare a sample at P0 and save it");
  common(prepare);
  prepare->add_option("-o,--output", options->packing, "HDF5 packing file (default: packing.h5)");
  prepare->callback([options] {
    const dem::Scene scene = scene_of(*options);
    pipeline::save_sample(scene, options->packing, console_of(scene, *options));
  });

  auto* sweep =
      dem_app->add_subcommand("sweep", "run several amplitudes from one sample, in parallel");
  common(sweep);
  sweep
      ->add_option("--amplitudes", options->sweep.amplitudes, "comma-separated list of Delta sigma")
      ->required();
  sweep->add_option("--seeds", options->sweep.seeds,
                    "an ensemble: one sample per seed, e.g. 1-8 or 1,3,5 (runs in seed_<s>/)");
  sweep->add_option("-o,--output", options->sweep.folder, "output folder (default: sweep)");
  sweep->add_option("-j,--jobs", options->sweep.jobs, "runs at a time (default: all cores)");
  sweep->add_flag("--csv", options->sweep.csv, "also write CSV tables");
  sweep->add_flag("--resume", options->sweep.resume,
                  "skip finished runs, continue interrupted ones from their checkpoints");
  sweep->add_option("--shard", options->sweep.shard,
                    "make only slice i of n of the runs (0 <= i < n; run k, numbered seed-major, "
                    "goes to slice k mod n), e.g. for a job array: --shard $SLURM_ARRAY_TASK_ID/8");
  sweep->add_flag("--merge", options->sweep.merge,
                  "run nothing: write sweep_summary.csv (and sweep_ensemble.csv) from the runs "
                  "the shards made in -o DIR (all must be finished)");
  sweep
      ->add_option("--refine", options->sweep.refine,
                   "after the first pass, add amplitudes and samples where the onsets are until "
                   "each onset's 90 % interval spans at most this factor (e.g. 1.5; needs "
                   "--seeds)")
      ->check(number_in(1.000001, 100.0));
  sweep
      ->add_option("--refine-runs", options->sweep.refine_runs,
                   "refine: runs of the whole sweep at most (default: no limit)")
      ->check(CLI::Range(1, 1'000'000));
  sweep
      ->add_option("--refine-core-hours", options->sweep.refine_core_hours,
                   "refine: core-hours of the whole sweep's runs at most (default: no limit; "
                   "the stopping point then depends on the machine's speed)")
      ->check(number_in(1e-6, 1e6));
  sweep
      ->add_option("--refine-rounds", options->sweep.refine_rounds,
                   "refine: rounds after the first pass at most (default 8)")
      ->check(CLI::Range(1, 100));
  sweep
      ->add_option("--refine-samples", options->sweep.refine_samples,
                   "refine: samples added per round where an ensemble splits (default 2)")
      ->check(CLI::Range(1, 1000));
  sweep->add_option("--refine-onsets", options->sweep.refine_onsets,
                    "refine: the onsets to narrow, e.g. ratcheting,incremental_collapse "
                    "(default: all three)");
  sweep
      ->add_option("--checkpoint-every", options->checkpoint_every,
                   "cycles between checkpoints of each run (default: "
                   "output.checkpoint_every_cycles, 5; 0: none)")
      ->check(CLI::Range(0, 10'000'000));
  sweep->add_flag("--report", options->report,
                  "then write the sweep's report into <-o>/report/ (as `dem report` does)");
  sweep->callback([options] {
    const std::string& folder = options->sweep.folder;
    sweep_with_report(options->report, folder.empty() ? "sweep" : folder,
                      !options->sweep.shard.empty(), [&] { sweep_command(*options); });
  });

  auto* converge = dem_app->add_subcommand(
      "converge", "run one amplitude at doubling periods until the loops stop changing");
  common(converge);
  converge->add_option("--amplitude", options->converge.amplitude, "Delta sigma of every run")
      ->required();
  converge->add_option("--cycles", options->converge.cycles, "K: cycles per run (default 15)")
      ->check(CLI::Range(1, 100000));
  converge
      ->add_option("--tolerance", options->converge.tolerance,
                   "largest relative change of a converged period (default 0.05)")
      ->check(number_in(1e-6, 0.999));
  converge
      ->add_option("--lambda-floor", options->converge.lambda_floor,
                   "Lambda changes are relative to at least this (default 0.1)")
      ->check(number_in(0.0, 10.0));
  converge
      ->add_option("--max-doublings", options->converge.max_doublings,
                   "periods up to t0 * 2^this (default 6)")
      ->check(CLI::Range(1, 20));
  converge->add_option("--time-step-factors", options->converge.time_step_factors,
                       "also run the converged period at these factors, e.g. 0.05,0.025");
  converge->add_option("-o,--output", options->converge.folder,
                       "output folder (default: converge)");
  converge->add_option("-j,--jobs", options->converge.jobs, "runs at a time (default: all cores)");
  converge->callback([options] {
    const dem::Scene scene = scene_of(*options);
    const pipeline::Console console = console_of(scene, *options);
    set_exit_status(pipeline::run_converge(scene, options->converge, console).exit_status);
  });

  add_dem_limits_command(*dem_app);

  auto* check =
      dem_app->add_subcommand("check", "validate a scene, print it resolved and the time step");
  common(check);
  check->callback([options] {
    const dem::Scene scene = scene_of(*options);
    pipeline::check_scene(scene, console_of(scene, *options));
  });

  add_dem_report_command(*dem_app);
}

}  // namespace shakedown::cli
