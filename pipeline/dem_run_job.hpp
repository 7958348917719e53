#pragma once
/// @file
/// `shakedown dem run|prepare|check` as library calls: a scene's sample prepared (or loaded)
/// with its progress on a console, one cyclic biaxial test with its checkpoints and
/// `--resume`, a prepared sample saved for later runs, a scene checked. The names of every
/// file a call writes are claimed (io::OutputPlan) before any work.

#include <functional>
#include <string>

#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"
#include "pipeline/console.hpp"

namespace shakedown::pipeline {

/// dem::make_sample with its progress on `console`: tells what is prepared ("preparing a
/// 400-disk sample …") and the packing obtained (its source, packing fraction, coordination).
/// The console's interrupt during the preparation throws Error (nothing is written).
dem::Packing prepare_sample(const dem::Scene& scene, const Console& console);

/// Tells a run's set-up: disks, normal law, integrator, the time step and its fraction of the
/// shortest contact period, steps per cycle.
void tell_setup(const Console& console, const dem::Scene& scene, const dem::TimeStepInfo& step);

/// A cycle's progress line: "cycle 3/20  gamma = …  Lambda = …  elapsed …  left ~…".
std::string cycle_progress_line(const dem::CycleProgress& progress);

/// One run as `shakedown dem run` is given it; the scene holds the rest (its overrides and
/// checkpoint interval applied).
struct DemRunJob {
  std::string output;   ///< the run file; "" the scene file's stem + ".h5"
  bool csv = false;     ///< also <output>_history.csv and <output>_cycles.csv
  bool resume = false;  ///< continue from <output>.checkpoint.h5 (nothing to do if finished)
  /// Called after each cycle (the program's test hook that kills it at a given cycle); may be
  /// empty.
  std::function<void(int cycle)> after_cycle;
};

/// What run_dem() did.
struct DemRunOutcome {
  dem::RunResult result;  ///< the run (empty when `output` was finished already)
  std::string written;    ///< the run file written ("" none)
  /// 0 finished, collapsed or nothing to do; 1 stopped early; 130 interrupted.
  int exit_status = 0;
};

/// Runs the cyclic biaxial test of `scene` on a prepared (or loaded) sample, or continues it
/// from its checkpoint (`resume`), writing checkpoints as the scene asks and the run file at
/// the end (dem::publish_run: a stopped run never replaces a finished one). Tells the set-up,
/// the progress and how the run ended on `console`, whose interrupt stops the run (the file is
/// written, marked incomplete, and the checkpoint kept for `resume`). Throws Error for bad
/// input before any work.
DemRunOutcome run_dem(const dem::Scene& scene, const DemRunJob& job, const Console& console);

/// `shakedown dem prepare`: prepares the scene's sample at P0 and saves it to `output` ("":
/// packing.h5), for `preparation.from_file`.
void save_sample(const dem::Scene& scene, const std::string& output, const Console& console);

/// `shakedown dem check`: the scene resolved, as TOML (the console's answer), and the set-up
/// of a run of it, from its generated disks.
void check_scene(const dem::Scene& scene, const Console& console);

}  // namespace shakedown::pipeline
