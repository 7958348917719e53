#pragma once
/// @file
/// Sample preparation (docs/physics.md §2.3) and prepared packings on disk.
///
/// Radii are Gaussian with mean λ and standard deviation `radius_std_fraction`·λ;
/// draws outside mean ± `truncation_sigmas`·std are drawn again (so the distribution is
/// the Gaussian conditioned on that interval). The disks are placed at random without
/// overlap in a square box at `initial_packing_fraction` and numbered in spatial (cell)
/// order. The central field and the walls at P0 then compact the sample:
///   g(t) = g0 for t < t0; g0 + ½ (g_f − g0)(1 + cos(100 π t / t0)) for t0 ≤ t < 2 t0;
///   g0 after 2 t0 until the disks are at rest; then the field is switched off and the
///   sample relaxes at σ_1 = σ_2 = P0 until the internal stress equals P0;
///   if preparation.max_drift > 0 it then settles: one loading period under a background
///   damping (velocities × exp(−ν dt) after every step), one period without it to measure
///   the strain drift (largest excursion of γ, ε_v within it), repeated until that drift is
///   below max_drift.

#include <cmath>
#include <functional>
#include <optional>
#include <string>

#include "dem/kernel/system.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {

/// Indices of the disks at (x, y) in a box [0, width] × [0, height], sorted along
/// serpentine rows of square cells of side `cell`: the order that keeps contact neighbours
/// close in memory (stable, so equal cells keep their input order).
std::vector<std::size_t> spatial_order(const std::vector<double>& x, const std::vector<double>& y,
                                       double width, double height, double cell);

/// Radii and non-overlapping random positions in a square box of side `box_side`.
Particles generate_disks(const Scene& scene, double* box_side);

/// The most steps a loading cycle, or the preparation's central-field phase, may take: 1e8
/// steps are 5e3 … 5e4 cycles of the examples (2e3 … 2e4 steps each), and
/// a cycle's diagnostics keep 8 bytes a step. derive_time_step() and
/// preparation_time_step() refuse more, naming the keys.
inline constexpr double kMaxStepsPerPeriod = 1e8;

/// Time step of the preparation: factor × shortest contact period (independent of the
/// loading, so a seed's sample is the same whatever period or sampling the runs use).
TimeStepInfo preparation_time_step(const Scene& scene, const Particles& particles);

/// Time step: the largest dt ≤ factor × shortest contact period that divides the loading
/// period into a whole number of steps, itself a multiple of samples_per_cycle, so that
/// cycle ends and history samples fall exactly on steps.
TimeStepInfo derive_time_step(const Scene& scene, const Particles& particles);

/// Figures of a finished preparation.
struct PreparationReport {
  double time = 0.0;  ///< simulated preparation time [time]
  std::int64_t steps = 0;
  double packing_fraction = 0.0;  ///< disk area / box area at the end
  double coordination_number = 0.0;
  double stress_xx = 0.0, stress_yy = 0.0;  ///< internal stress at the end [stress]
  double kinetic_energy = 0.0;
  /// Largest excursion of γ and ε_v within one loading period at P0 at the end of
  /// preparation, from their values at its start (measured without the settling damping);
  /// NaN if not measured [1 per period].
  double drift_per_period = NAN;
  std::string source;  ///< "prepared" or the packing file it was loaded from
};

/// Progress callback: (phase name, simulated time, kinetic energy per disk).
using PreparationProgress = std::function<void(const std::string&, double, double)>;

/// A prepared sample in the form it is stored: the canonical starting state of every run,
/// whether it was prepared in this process or loaded from a file (so both give
/// bit-identical runs). Accelerations and Gear derivatives start at zero.
struct Packing {
  Particles particles;               ///< positions, radii, velocities, ids (in file order)
  double width = 0.0, height = 0.0;  ///< wall box [length]
  std::vector<std::int64_t> spring_first, spring_second, spring_touching;
  std::vector<double> spring_xi;  ///< tangential springs of the neighbour pairs
  PreparationReport report;
};

/// Captures a system's state as a Packing.
Packing capture_packing(const System& system, const PreparationReport& report);
/// A system in the state a Packing describes, with the scene's laws and integrator and
/// the strain reference at the packing's walls.
System system_from_packing(const Scene& scene, const Packing& packing);

/// Runs the preparation protocol and returns the sample at equilibrium under P0.
/// Throws Error if it does not reach equilibrium within preparation.max_time,
/// NumericalFailure on a blow-up.
Packing prepare_sample(const Scene& scene, const PreparationProgress& progress = {});

/// Prepares or loads (preparation.from_file) the sample a scene asks for.
Packing make_sample(const Scene& scene, const PreparationProgress& progress = {});

/// Saves a prepared system (positions, radii, velocities, tangential springs, walls) and
/// the scene that made it to HDF5 (`/packing`, `/meta`).
void save_packing(const std::string& path, const Packing& packing, const Scene& scene);

/// Reads a packing saved by save_packing, checking it against `scene` (grain count,
/// length unit). The radii come from the file.
Packing load_packing(const std::string& path, const Scene& scene);

}  // namespace shakedown::dem
