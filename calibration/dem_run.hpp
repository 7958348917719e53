#pragma once
/// @file
/// A DEM run as calibration sees it: the stress path it applied and its measured
/// response, read from a file written by `shakedown dem run|sweep` (dem/biaxial.hpp) and
/// checked. calibration/ reads the file format, not the dem library.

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
  bool complete = false;      ///< /meta complete
  bool collapsed = false;     ///< /meta collapsed (incremental collapse ended the run)
  std::string status;         ///< /meta status
  int samples_per_cycle = 0;  ///< history rows per cycle (0 if no history)
  /// /meta quasi_static: the run's loops passed the quasi-static criterion
  /// (dem/quasi_static.hpp); files written before the criterion existed count as passed
  /// with quasi_static_summary "not judged (file without the quasi-static criterion)".
  bool quasi_static = true;
  std::string quasi_static_summary;
  /// Exactly the applied path (path_from_dem_file) over the `cycles` complete cycles; a run
  /// without one (collapse in cycle 1) keeps the shape with path.cycles = 1.
  plasticity::LoadPath path;
  Table cycle_table;  ///< /cycles
  Table history;      ///< /history (empty if the file has none)
};

/// Reads and checks one DEM run: /meta attributes (stress_unit, time_unit,
/// sign_convention "compression positive", complete, collapsed, status, cycles_done),
/// /meta/scene, the /cycles columns the calibration compares (gamma, dgamma_dN, eps_v,
/// resilient_strain, loop_dissipation, loop_dissipation_total, loading_work, Lambda,
/// sliding_fraction_max) with one row per complete cycle, and /history (t, q, gamma,
/// eps_v). Every problem is an Error naming the file and the dataset or attribute.
DemRun load_dem_run(const std::string& file);

/// Reads several runs and checks they are comparable: same stress and time units, same
/// P0 and period (to 1e-12 relative); amplitudes distinct. Errors name both files.
std::vector<DemRun> load_dem_runs(const std::vector<std::string>& files);

}  // namespace shakedown::calibration
