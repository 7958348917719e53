#pragma once
/// @file
/// The DEM run file: one contract for its writer (dem::write_run) and every reader
/// (calibration's DEM runs, the model's DEM path), so that names, units and meanings
/// live in one place. Layout (HDF5, readable by h5py):
///   /meta           attributes: DemRunMeta below (units, sign convention, status, the
///                   loading, the time step, the preparation, the quasi-static verdict)
///   /meta/scene     the resolved scene as TOML text (for people and for re-running; readers
///                   take the loading from the attributes, not from this text)
///   /history        the time history (common/table.hpp layout: one dataset per column)
///   /cycles         the per-cycle table (common/cycle_measures.hpp columns first)
///   /snapshots/…    optional per-cycle states
/// Compression positive: ε_1 = (L_x0 − L_x)/L_x0, ε_2 = (L_y0 − L_y)/L_y0, γ = ε_2 − ε_1,
/// ε_v = ε_1 + ε_2, q = (σ_2 − σ_1)/2.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "common/hdf5_io.hpp"

namespace shakedown::run_file {

inline constexpr const char* kMeta = "/meta";
inline constexpr const char* kSceneText = "scene";  ///< text dataset in /meta
inline constexpr const char* kHistory = "/history";
inline constexpr const char* kCycles = "/cycles";
inline constexpr const char* kSnapshots = "/snapshots";

/// /meta kind of a DEM run file.
inline constexpr const char* kDemKind = "dem cyclic biaxial test";
/// /meta sign_convention of a DEM run file.
inline constexpr const char* kDemSignConvention =
    "compression positive: eps1 = (Lx0-Lx)/Lx0, eps2 = (Ly0-Ly)/Ly0, gamma = eps2 - eps1, "
    "eps_v = eps1 + eps2, q = (sigma2 - sigma1)/2";

/// /history columns a reader may rely on (the writer has more).
inline constexpr const char* kHistoryColumns[] = {"t", "sigma1", "sigma2", "q", "gamma", "eps_v"};
/// /cycles columns a reader may rely on.
inline constexpr const char* kCycleColumns[] = {"cycle",
                                                "gamma",
                                                "dgamma_dN",
                                                "eps_v",
                                                "resilient_strain",
                                                "loop_dissipation",
                                                "loop_dissipation_total",
                                                "loading_work",
                                                "Lambda",
                                                "sliding_fraction_max"};

/// Two loading values of runs (amplitudes Δσ, P0, periods) are the same loading when they
/// agree to 1e-9 relative: far above the round-off of a value written to /meta and read
/// back, far below any intended difference of loadings.
inline bool same_loading_value(double a, double b) {
  return std::abs(a - b) <= 1e-9 * std::max({std::abs(a), std::abs(b), 1e-300});
}

/// The /meta attributes of a DEM run, typed. Units are the scene's (`stress_unit`, …).
struct DemRunMeta {
  std::string program;            ///< "shakedown <version>"
  std::string units;              ///< "reduced" or "SI"
  std::string units_description;  ///< what the unit system means
  std::string stress_unit, length_unit, time_unit, energy_unit;
  std::string sign_convention = kDemSignConvention;
  // The loading (dem/protocols/biaxial.hpp): σ_1 = P0, σ_2 = P0 [1 + (Δσ/2)(1 − cos 2πτ/t0)].
  double p0 = 0.0;                     ///< P0 [stress]
  double amplitude = 0.0;              ///< Δσ [1]
  double period = 0.0;                 ///< t0 [time]
  std::int64_t cycles_requested = 0;   ///< loading.cycles
  std::int64_t samples_per_cycle = 0;  ///< /history rows per cycle
  // How the run ended.
  bool complete = false;   ///< every requested cycle ran
  bool collapsed = false;  ///< stopped as incremental collapse (a result)
  std::string status;  ///< "complete", "incremental collapse during cycle N (t = … into it): …", …
  std::int64_t cycles_done = 0;
  double wall_seconds = 0.0;
  // Time step.
  double time_step = 0.0, time_step_factor = 0.0, shortest_contact_period = 0.0;
  std::int64_t steps_per_cycle = 0;
  // The sample.
  std::string preparation_source;  ///< "prepared" or the packing file
  /// grains.seed of the sample (samples of an ensemble differ in it); −1 when unknown (a
  /// file written before shakedown stored it, or a sample loaded from a packing file).
  std::int64_t sample_seed = -1;
  double initial_packing_fraction = 0.0, initial_coordination_number = 0.0;
  double preparation_drift_per_period = 0.0;  ///< NaN if the sample was not settled
  // The quasi-static verdict (dem/protocols/quasi_static.hpp).
  bool quasi_static_judged = false;  ///< the run had a cycle to judge
  bool quasi_static = true;          ///< meaningful only if judged
  std::string quasi_static_summary;
  double quasi_static_median_phase_lag = 0.0, quasi_static_median_inertial_number = 0.0,
         quasi_static_median_kinetic_ratio = 0.0;
  double quasi_static_max_phase_lag = 0.0, quasi_static_max_inertial_number = 0.0;
};

/// Writes `meta` as the /meta attributes (kind = kDemKind).
void write_dem_run_meta(io::H5Writer& out, const DemRunMeta& meta);

/// Reads /meta of a DEM run file and checks it is one: kind, a compression-positive sign
/// convention, the loading. Throws Error naming the file and the attribute; a file written
/// before the loading was stored in /meta (shakedown < 0.2) is named as such.
DemRunMeta read_dem_run_meta(const io::H5Reader& in);

/// Checks the /cycles and /history tables of DEM run `file` column by column against what
/// each quantity can be, so that a damaged or edited file is refused instead of read as a
/// different result (a NaN rate dropped from a misfit, a negative sliding fraction flipping
/// a regime). /cycles: `cycle` counts 1, 2, …; `t_end` > 0 and increasing; γ, ε_v, their
/// rates, the loop dissipations and the loading work finite; the resilient strain ≥ 0;
/// sliding_fraction_max in [0, 1]; the resilient modulus ≥ 0 or NaN where the resilient
/// strain is 0; Λ finite or NaN (undefined); /history: `t` ≥ 0 and increasing, σ1, σ2 > 0
/// (compression positive), q, γ, ε_v finite. Only columns present are checked (the
/// readers require theirs). Throws Error naming the file, the column, the row and the bound.
void check_run_tables(const Table& cycles, const Table& history, const std::string& file);

}  // namespace shakedown::run_file
