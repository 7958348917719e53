#pragma once
/// @file
/// `shakedown dem sweep` as its user gives it — option values as typed — turned into a
/// SweepJob's settings and run in the form asked for: the whole sweep in this process, a
/// shard's slice (`--shard i/n`), the merge of the shards' runs (`--merge`), or the MPI form
/// when an MPI launcher started the process.

#include <functional>
#include <string>

#include "dem/scene/scene.hpp"
#include "pipeline/console.hpp"
#include "pipeline/sweep_job.hpp"

namespace shakedown::pipeline {

/// The options of `dem sweep`, as given (parsed and checked by sweep_settings).
struct SweepRequest {
  std::string amplitudes;  ///< "1e-4,0.01,0.1" (parse_amplitudes)
  std::string seeds;       ///< "" one sample at the scene's grains.seed; "1-8" an ensemble
  std::string folder;      ///< "" sweep
  int jobs = 0;            ///< runs at a time; 0: one per core
  bool csv = false;
  bool resume = false;
  std::string shard;    ///< "i/n": make only slice i of n; "" all
  bool merge = false;   ///< run nothing: the tables from the shards' runs
  double refine = 0.0;  ///< the width ratio refining narrows every onset to; 0: no refinement
  int refine_runs = 0;  ///< runs of the whole sweep at most; 0: no limit
  double refine_core_hours = 0.0;  ///< core-hours of the whole sweep at most; 0: no limit
  int refine_rounds = -1;          ///< rounds after the first pass at most; −1: the default
  int refine_samples = -1;         ///< samples added per round; −1: the default
  std::string refine_onsets;       ///< "ratcheting,incremental_collapse"; "" all three
  /// Called after each cycle of every run (the program's test hook); may be empty.
  std::function<void(int cycle)> after_cycle;
};

/// The settings of a sweep of `scene` (overrides and checkpoint interval applied): the
/// option values parsed and checked. Throws Error naming the option.
SweepSettings sweep_settings(dem::Scene scene, const SweepRequest& request);

/// The MPI form (pipeline::run_sweep_mpi, target shakedown::pipeline_mpi) for a program
/// built with it; empty for one built without MPI.
using MpiSweep = std::function<SweepOutcome(const SweepSettings&, const Console&)>;

/// `dem sweep`: the settings (sweep_settings), then the form the request and the process ask
/// for — `merge`, the MPI form when started by an MPI launcher (`mpi`; without it an Error
/// says to rebuild or use shards), else the sweep (or its shard) in this process. Throws
/// Error for options that contradict each other, before any work.
SweepOutcome run_sweep_request(dem::Scene scene, const SweepRequest& request,
                               const Console& console, const MpiSweep& mpi);

}  // namespace shakedown::pipeline
