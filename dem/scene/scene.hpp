#pragma once
/// @file
/// A DEM scene: everything that defines a biaxial run, read from TOML and validated
/// before the run starts. See examples/paper_biaxial.toml for a commented scene and
/// docs/reference.md ("Scene files") for every key.
///
/// Units. A scene is written either in reduced units (`units = "reduced"`: mean radius
/// λ = density ρ = normal stiffness k_n = 1, so lengths are in λ, stresses in k_n and
/// times in t_s = λ √(ρ/k_n)) or in SI (`units = "SI"`: metres, kilograms, seconds,
/// pascals; 2D forces are per unit thickness, N/m). All quantities in this struct are in
/// the scene's own unit system; the equations are the same in both. Defaults are the
/// paper's dimensionless groups (docs/physics.md §2.6) times the scene's scales λ, ρ, k_n, so a
/// scene that only sets `units = "SI"` and the three scales gets the paper's physics.
///
/// Sign convention: compression positive for stresses and strains.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/key_reference.hpp"

namespace shakedown::dem {

enum class UnitSystem { reduced, si };
enum class NormalLaw { overlap_area, linear };
enum class IntegratorKind { gear5, velocity_verlet };

/// Grain population.
struct GrainSpec {
  int count = 400;                    ///< number of disks, 2 … 10'000'000
  double mean_radius = 1.0;           ///< λ, [length]
  double radius_std_fraction = 0.23;  ///< standard deviation / λ, 0 … 0.5
  double truncation_sigmas = 2.0;     ///< radii resampled outside mean ± this many std, 0.5 … 5
  double density = 1.0;    ///< ρ, [mass/length³] (2D: mass per unit thickness = ρ π r²)
  std::uint64_t seed = 1;  ///< random seed for radii and initial placement
};

/// Contact laws and their constants.
struct ContactSpec {
  NormalLaw normal_law = NormalLaw::overlap_area;
  double k_n = 1.0;       ///< normal stiffness [stress]; > 0
  double k_t = 0.33;      ///< tangential spring stiffness [stress]; 0 … 10 k_n (0 = no friction)
  double friction = 0.1;  ///< Coulomb coefficient μ, 0 … 10 (0 = no friction)
  double damping_rate = 0.01;  ///< ν = 1/t_r on the relative contact velocity [1/time]; ≥ 0
  bool allow_attraction =
      false;  ///< if false the total normal force (elastic + viscous) is clipped at 0
};

/// The four frictionless walls. Left and bottom walls are fixed; right and top move.
struct WallSpec {
  double mass = 0.0;  ///< mass of each moving wall [mass]; 0 = auto (√N × mean grain mass)
  double damping_rate = 0.0;  ///< extra viscous damping of the wall velocity [1/time]; ≥ 0
};

/// Sample preparation by central field (docs/physics.md §2.3).
struct PreparationSpec {
  std::string from_file;  ///< if set: load a prepared packing (HDF5 from `dem prepare`)
  double initial_packing_fraction = 0.35;  ///< random placement box, 0.05 … 0.6
  double g0 = 6.25e-8;                     ///< central field strength [1/time²]
  double gf_over_g0 = 100.0;               ///< modulation peak g_f / g0, ≥ 1
  double field_period = 1000.0;            ///< t0 of the field modulation [time], > 0
  double rest_kinetic_energy = 1e-8;       ///< "at rest": KE per disk / (P0 λ²) below this
  double stress_tolerance = 1e-3;          ///< equilibrium: |σ_internal − P0| / P0 below this
  double max_time = 2e6;                   ///< give up preparation after this time [time]
  /// Settling (docs/dem.md "Settling"): if > 0, after the relaxation the sample settles
  /// under a background damping until its strain drifts by less than this per loading
  /// period at P0 without it [1 per period]; 0 = no settling phase.
  double max_drift = 0.0;
  double settle_damping_rate = 0.05;  ///< ν of the background damping while settling [1/time]
};

/// Cyclic loading (docs/physics.md §2.4).
struct LoadingSpec {
  double p0 = 6e-4;              ///< confining pressure P0 [stress], > 0
  double amplitude = 0.01;       ///< Δσ (relative), 0 … 100
  double period = 1000.0;        ///< t0 [time], > 0
  int cycles = 10;               ///< number of load cycles, 0 … 10'000'000
  double collapse_strain = 0.2;  ///< stop as incremental collapse when |γ| or |ε_v| exceeds this
};

/// Time integration.
struct IntegrationSpec {
  IntegratorKind integrator = IntegratorKind::velocity_verlet;
  /// dt = factor × shortest contact period; 0 < factor ≤ stable limit. The default is from
  /// the error-against-run-time study (bench/accuracy/README.md).
  double time_step_factor = 0.1;
  /// Verlet-list skin / λ, 0.01 … 2. Small, because the disks of a loaded packing move by
  /// far less than a skin between rebuilds even when it collapses, and a pair within the
  /// skin but not touching costs a step as much as a contact (docs/dem.md, "The skin").
  double skin = 0.05;
  int threads = 1;  ///< OpenMP threads for one run, 1 … 256
};

/// What is written and how often.
struct OutputSpec {
  int samples_per_cycle = 50;      ///< history rows per load cycle, 4 … 100'000
  int snapshot_every_cycles = 0;   ///< 0 = no /snapshots; else every that many cycles
  bool energy_ledger = true;       ///< track the grain-scale energy ledger
  double progress_seconds = 10.0;  ///< interval of plain log lines when not on a terminal
  /// `dem run` and `dem sweep` write a checkpoint (dem/io/checkpoint.hpp) every that many
  /// cycles, from which `--resume` continues a killed run exactly; 0 = none. Not part of
  /// the physics: a run resumes under any value.
  int checkpoint_every_cycles = 5;
  /// Also write the snapshots for ParaView (dem/io/paraview.hpp): VTU files and two PVD time
  /// series (disks, contact network) in `<run file without .h5>_paraview/`. Needs
  /// snapshot_every_cycles ≥ 1. Not part of the physics: a run resumes under either value.
  bool paraview = false;
};

/// A complete, validated scene.
struct Scene {
  std::string source;  ///< file it was read from ("" if built in code)
  UnitSystem units = UnitSystem::reduced;
  GrainSpec grains;
  ContactSpec contact;
  WallSpec walls;
  PreparationSpec preparation;
  LoadingSpec loading;
  IntegrationSpec integration;
  OutputSpec output;

  /// t_s = λ √(ρ / k_n), the scene's time scale.
  [[nodiscard]] double time_scale() const;
  /// Unit label of stresses: "k_n" (reduced) or "Pa" (SI); likewise lengths and times.
  [[nodiscard]] std::string stress_unit() const;
  [[nodiscard]] std::string length_unit() const;
  [[nodiscard]] std::string time_unit() const;
  [[nodiscard]] std::string energy_unit() const;  ///< energy per unit thickness
};

/// Largest stable time-step factor (dt / shortest contact period) of each integrator,
/// for an undamped harmonic contact; validated scenes stay below it.
double stable_time_step_factor(IntegratorKind integrator);

/// Reads and validates a TOML scene. `overrides` are "section.key=value" strings
/// (the CLI's --set) applied on top of the file before validation. Throws Error naming
/// file, key and allowed range for unknown keys, wrong types and out-of-range values.
Scene read_scene(const std::string& path, const std::vector<std::string>& overrides = {});

/// Parses a scene from TOML text (`source_name` is used in error messages).
Scene parse_scene(const std::string& toml_text, const std::string& source_name,
                  const std::vector<std::string>& overrides = {});

/// Checks every value of a scene built in code; throws Error as read_scene does.
void validate(const Scene& scene);

/// The most rows of a table a run holds in memory (its /history, its snapshots' disks):
/// validate() refuses a scene whose sampling, cycles and disks need more, naming the keys.
inline constexpr double kMaxTableRows = 5e7;

/// Every key of a scene file with its type, default (reduced units), allowed range and
/// meaning, from the schema the reader, validator and writer share (`shakedown keys scene`).
std::vector<input::KeyDoc> scene_keys();

/// The resolved scene (every key, defaults filled in) as TOML text that parse_scene reads back
/// to an identical Scene.
std::string to_toml(const Scene& scene);

}  // namespace shakedown::dem
