#pragma once
/// @file
/// The files one DEM run writes, named and published in one place for `dem run`, `dem sweep`
/// and every other caller: the run file `x.h5`, with `--csv` its tables `x_history.csv` and
/// `x_cycles.csv`, its checkpoint `x.checkpoint.h5` (dem/io/checkpoint.hpp), with
/// output.paraview its folder `x_paraview`, and, for a run that did not finish while `x.h5`
/// holds one that did, the same set under `x.incomplete.h5` (io::incomplete_path): a stopped
/// run never replaces a finished one.

#include <string>

#include "dem/protocols/biaxial.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::io {
class OutputPlan;
}  // namespace shakedown::io

namespace shakedown::dem {

/// Declares in `plan` every name a run writing `output` may write (the file comment's set,
/// for `output` and its incomplete name, each with its `.partial`). `lock`: lock each file
/// (a run on its own); a sweep locks its folder instead.
void declare_run_outputs(io::OutputPlan& plan, const std::string& output, const Scene& scene,
                         bool csv, bool lock);

/// A run that finished: complete, or ended by incremental collapse (a result too).
inline bool finished(const RunResult& result) {
  return result.complete || result.collapsed;
}

/// A run stopped by an interrupt (its checkpoint continues it with --resume).
inline bool interrupted(const RunResult& result) {
  return result.status.starts_with("interrupted");
}

/// Writes `result`: the run file and, with `csv`, its CSV tables together (io::PendingFiles:
/// all or none), under io::result_path(output, finished(result)). Then removes the run's
/// checkpoint unless it was interrupted. Returns the run file written.
std::string publish_run(const std::string& output, const Scene& scene, const RunResult& result,
                        bool csv);

}  // namespace shakedown::dem
