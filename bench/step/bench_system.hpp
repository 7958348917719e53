#pragma once
/// @file
/// Benchmark systems of the DEM: dense polydisperse packings of N = 400 … 40'000+ disks in
/// the wall box, built in seconds, shared by bench_dem_step and the LAMMPS comparison.
///
/// How a packing is made. One 400-disk sample of the default scene (docs/physics.md §2.6) is
/// prepared once per normal law with dem::prepare_sample (central field, P0; a few seconds) and
/// cached as an HDF5 packing in the cache directory. A system of N disks is a grid of
/// nx × ny copies of that tile (nx·ny = round(N / 400), the most nearly square factor
/// pair: 400 → 1 × 1, 4000 → 2 × 5, 40'000 → 10 × 10). Neighbouring copies are mirror
/// images (odd columns flipped in x, odd rows in y), so every disk that touched a tile
/// wall touches its own mirror image across the seam: the seams are closed, not gaps. The
/// four walls enclose the grid. The disks are renumbered in serpentine cell order (as
/// dem::generate_disks does) for memory locality. Tangential springs start at zero.
///
/// The packing fraction and contacts per disk of the tile survive the tiling: φ = 0.846
/// (both laws; the linear law at kLinearConfiningPressure), 3.86–4.01 disk–disk contacts
/// per disk (4.02 with the wall contacts), mean overlap ≈ 0.02 λ, with the default scene
/// parameters; `bench_dem_step --figures` prints them per N.
///
/// Velocities. Each disk gets a Gaussian random velocity of standard deviation `speed`
/// per component (net momentum removed) and an angular velocity of standard deviation
/// speed / r. Together with the release of the zeroed tangential springs (the kinetic
/// energy first rises 2–3-fold, then decays) they keep rattlers and seam disks
/// moving, so the neighbour list is rebuilt every few hundred steps at first — measured at
/// the default time step: 0.3–0.6 rebuilds per 1000 steps at N = 400, 4–5 at 4000, 6–10 at
/// 40'000 (more disks, more fast ones) — and rarely later, as in the quasi-static biaxial
/// runs. bench_dem_step reports the rate it met; BM_ListBuild prices one rebuild.

#include <cstdint>
#include <string>

#include "dem/kernel/system.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::bench {

/// Disks in one tile (the paper's sample size).
inline constexpr int kTileDisks = 400;

/// P0 of the linear-law tile and systems [k_n]. At the paper's P0 = 6e-4 k_n the linear law
/// (stiffer than the overlap-area law at small overlaps) gives a looser packing; at this P0
/// its mean overlap matches the overlap-area tile's, and so do φ and the contacts.
inline constexpr double kLinearConfiningPressure = 1e-2;

/// Confining pressure of the tiles and systems of a normal law [k_n].
double confining_pressure(dem::NormalLaw law);

/// The skin of every benchmark tile and system: 0.3 λ, LAMMPS's default for these units and
/// what the peer decks (bench/peer/in.peer, in.liggghts) are given, so that the step and the
/// peers are timed on the same list and the benchmark figures stay comparable with the
/// committed ones. The scenes' default (IntegrationSpec::skin) is smaller: their disks barely
/// move between rebuilds.
inline constexpr double kBenchSkin = 0.3;

/// What to build.
struct BenchSystemSpec {
  int count = 4000;  ///< disks wanted; rounded to a whole number of tiles (≥ 1)
  dem::NormalLaw normal_law = dem::NormalLaw::overlap_area;
  dem::IntegratorKind integrator = dem::IntegratorKind::gear5;
  int threads = 1;            ///< OpenMP threads of the step
  double speed = 1e-3;        ///< std of random disk velocity per component [λ/t_s]
  std::uint64_t seed = 2024;  ///< seed of the random velocities
  bool energy_ledger = true;  ///< as in production runs (the ledger costs a few %)
  /// true: walls that do not move (mass 1e30, as LAMMPS's fix wall/gran planes) and
  /// attractive total normal forces allowed (as gran/hooke/history, which does not clip);
  /// false: the default scene's walls, moving under σ_1 = σ_2 = P0.
  bool lammps_equivalent = false;
};

/// A built packing and the scene to run it with.
struct BenchPacking {
  dem::Scene scene;  ///< default scene + the spec's law, integrator, threads, walls, ledger, skin
  dem::Particles particles;          ///< positions, radii, velocities; spatial order
  double width = 0.0, height = 0.0;  ///< wall box [0, width] × [0, height] [λ]
  dem::TimeStepInfo time_step;       ///< dem::derive_time_step of the scene and radii
  int tiles_x = 1, tiles_y = 1;
  std::string tile_file;  ///< cached tile the packing was made of
};

/// Geometric figures of a packing (independent of contact flags, valid before any step).
struct BenchFigures {
  std::int64_t disks = 0;
  double packing_fraction = 0.0;  ///< disk area / wall-box area
  std::int64_t contacts = 0;      ///< overlapping disk pairs
  std::int64_t wall_contacts = 0;
  double contacts_per_disk = 0.0;  ///< 2 contacts / disks (disk–disk only)
  double coordination = 0.0;       ///< (2 contacts + wall contacts) / disks
  double mean_overlap = 0.0;       ///< mean (r_i + r_j − s) / λ over contacts
};

/// Directory of cached tiles: $SHAKEDOWN_BENCH_CACHE if set, else the build tree's
/// bench_cache/ (compiled in).
std::string default_cache_dir();

/// The scene used for a spec: dem::Scene{} (the paper's parameters, reduced units) with
/// the spec's normal law, integrator, threads, ledger, (lammps_equivalent) walls, and the
/// skin kBenchSkin.
dem::Scene bench_scene(const BenchSystemSpec& spec);

/// The prepared 400-disk tile of a normal law, loaded from `cache_dir` or prepared and
/// saved there (the first call per law takes seconds and says so on stderr). The file name
/// carries a digest of the resolved tile scene, so a change of defaults prepares anew.
const dem::Packing& tile(dem::NormalLaw law, const std::string& cache_dir = default_cache_dir());

/// Builds the tiled packing of a spec (milliseconds once the tile is cached).
BenchPacking make_bench_packing(const BenchSystemSpec& spec,
                                const std::string& cache_dir = default_cache_dir());

/// A system ready to advance: the packing's particles, box and derived time step.
dem::System make_bench_system(const BenchPacking& packing);

/// Figures of the packing as it is now.
BenchFigures measure(const dem::Particles& particles, double width, double height,
                     double mean_radius);
BenchFigures measure(const BenchPacking& packing);

/// Short name of a law/integrator for tables: "area", "linear"; "gear5", "verlet".
std::string law_name(dem::NormalLaw law);
std::string integrator_name(dem::IntegratorKind integrator);

}  // namespace shakedown::bench
