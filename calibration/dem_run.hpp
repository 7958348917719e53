#pragma once
/// @file
/// A DEM run as calibration sees it: the stress path it applied and its measured
/// response, read from a file written by `shakedown dem run|sweep` (dem/protocols/biaxial.hpp) and
/// checked. calibration/ reads the file format, not the dem library.

#include <cstdint>
#include <string>
#include <vector>

#include "common/table.hpp"
#include "plasticity/path.hpp"

namespace shakedown::calibration {

/// One DEM run file.
struct DemRun {
  std::string file;
  double p0 = 0.0;         ///< P0 [stress]
  double amplitude = 0.0;  ///< Δσ [1]
  double period = 0.0;     ///< t0 [time]
  int cycles = 0;          ///< complete cycles in the file (/meta cycles_done)
  std::string stress_unit, time_unit;
  std::int64_t sample_seed = -1;  ///< /meta sample_seed: grains.seed of the sample (−1 unknown)
  bool complete = false;          ///< /meta complete
  bool collapsed = false;         ///< /meta collapsed (incremental collapse ended the run)
  std::string status;             ///< /meta status
  double wall_seconds = 0.0;      ///< /meta wall_seconds: the run's wall-clock time on one core [s]
  int samples_per_cycle = 0;      ///< history rows per cycle (0 if no history)
  /// /meta quasi_static: the run's loops passed the quasi-static criterion
  /// (dem/protocols/quasi_static.hpp), and the one-line summary of the verdict.
  bool quasi_static_judged = false;
  bool quasi_static = true;
  std::string quasi_static_summary;
  /// Exactly the applied path (path_from_dem_file) over the `cycles` complete cycles; a run
  /// without one (collapse in cycle 1) keeps the shape with path.cycles = 1.
  plasticity::LoadPath path;
  Table cycle_table;  ///< /cycles
  Table history;      ///< /history (empty if the file has none)
};

/// Reads and checks one DEM run (common/dem_run_file.hpp): /meta, the /cycles columns
/// a reader may rely on (run_file::kCycleColumns) with one row per complete cycle, and
/// /history (run_file::kHistoryColumns). Every problem is an Error naming the file and the
/// dataset or attribute.
DemRun load_dem_run(const std::string& file);

/// The run as it stood after its first `cycles` cycles (≥ 1): /cycles and /history cut
/// there, and a run that went on past them (complete, or collapsed later) complete and not
/// collapsed, as a run of `cycles` cycles would have ended. A run with no more cycles than
/// that is returned as it is. For judging how an onset depends on the length of the runs.
DemRun first_cycles(const DemRun& run, int cycles);

/// Reads several runs and checks they are comparable: same stress and time units, same
/// P0 and period (to 1e-12 relative); no file twice, and runs at one amplitude are of
/// different samples (an ensemble: their sample_seed differ, or one is unknown). Errors name
/// both files.
std::vector<DemRun> load_dem_runs(const std::vector<std::string>& files);

}  // namespace shakedown::calibration
