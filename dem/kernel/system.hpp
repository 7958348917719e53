#pragma once
/// @file
/// The DEM state and its time step: polydisperse disks in a box of four frictionless
/// walls (left and bottom fixed at x = 0 and y = 0, right and top moving under the applied
/// stresses), contact forces of docs/physics.md §2.1, and the two integrators.
///
/// Data layout: structure of arrays (one std::vector<double> per quantity), particles in
/// spatial (cell) order. The contacts live on a Verlet neighbour list (half list, i < j,
/// rows sorted by j) built with a cell grid in O(N) and rebuilt only when some disk has
/// moved more than half the skin. Each step computes one force per pair and adds it into
/// the sums of its two disks in one fixed order (pair order), whatever the number of
/// threads, so the trajectory is bit-identical for any thread count (system_step.cpp).
/// The physics (normal law, friction, integrator, field, ledger) is chosen per call of
/// advance() as a template instantiation of the step.
///
/// Units are those of the scene; compression positive; the tangent is t = z × n with
/// n pointing from j to i; torques and angular velocities are about +z.

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "dem/scene/scene.hpp"

namespace shakedown::dem {

/// Disks, structure of arrays. Rotation angle is not tracked (no physics depends on it).
struct Particles {
  std::vector<double> x, y;        ///< centre [length]
  std::vector<double> vx, vy, w;   ///< velocity [length/time], angular velocity [1/time]
  std::vector<double> ax, ay, aw;  ///< accelerations of the last step
  /// Gear higher derivatives: 3rd, 4th, 5th time derivative of x, y and (2nd..4th of) w.
  std::vector<double> bx, by, bw, cx, cy, cw, ex, ey, ew;
  std::vector<double> radius, inv_radius, mass, inv_mass, inv_inertia;
  std::vector<std::int64_t> id;  ///< index in the order the disks were generated
  [[nodiscard]] std::size_t size() const noexcept { return x.size(); }
};

/// One moving wall (right: normal x; top: normal y). Position = origin + displacement,
/// kept apart so that strains of 1e-10 are resolved without cancellation.
struct MovingWall {
  double origin = 0.0;        ///< position at the strain reference [length]
  double displacement = 0.0;  ///< position − origin [length]
  double v = 0.0, a = 0.0, b = 0.0, c = 0.0, e = 0.0;  ///< velocity and Gear derivatives
  double mass = 1.0;
  double contact_force = 0.0;  ///< force from the disks on the wall, along +normal, last step
  [[nodiscard]] double position() const noexcept { return origin + displacement; }
};

/// Per-pair contact state on the neighbour list (a half list: i < j, rows of equal i
/// contiguous and sorted by j). The forces are not stored per pair: the step adds each
/// pair's force straight into the two disks' sums (System::contact_force gives a pair's
/// force on request).
struct PairList {
  std::vector<std::int32_t> first, second;  ///< i < j
  std::vector<std::int64_t> row_start;  ///< size N+1: pairs of i are row_start[i]…row_start[i+1]
  std::vector<double> xi;               ///< tangential spring elongation ξ [length]
  std::vector<double> vt_last;          ///< tangential contact velocity of the last step (Gear)
  std::vector<double> damping;          ///< ν m_i m_j / (m_i + m_j) of the pair [mass/time]
  std::vector<std::uint8_t> touching;   ///< 1 if the disks overlapped at the last step
  std::vector<std::uint8_t> sliding;    ///< 1 if the spring was at the Coulomb cap then
  [[nodiscard]] std::size_t size() const noexcept { return first.size(); }
};

/// Force of one disk–disk contact in the current state, on `first` from `second`
/// [force/thickness]: normal (compression positive) and tangential components along n
/// (from j to i) and t = z × n, and the same in x, y.
struct ContactForce {
  double normal = 0.0, tangential = 0.0;
  double fx = 0.0, fy = 0.0;
  bool sliding = false;  ///< the spring sits at the Coulomb cap μ f_n
};

/// Running sums of energy flows [energy/thickness] since the system was created.
struct EnergyLedger {
  double wall_work = 0.0;               ///< work of the applied stresses on the moving walls
  double frictional_dissipation = 0.0;  ///< Coulomb sliding + spring energy lost at opening
  double viscous_dissipation = 0.0;     ///< contact and wall damping
};

/// Counters of the last step, and since the last reset_counters().
struct StepCounters {
  std::int64_t contacts = 0;          ///< disk–disk contacts in the last step
  std::int64_t sliding = 0;           ///< of which at the Coulomb limit
  std::int64_t made = 0, broken = 0;  ///< contacts created / opened since reset
  double max_sliding_fraction = 0.0;  ///< max over steps since reset of sliding / contacts
  std::int64_t list_builds = 0;       ///< neighbour-list rebuilds since creation
};

/// What a history sample reads of the contacts (System::contact_measures): the internal
/// stress and the stored elastic energy of the current state, from one pass.
struct ContactMeasures {
  std::array<double, 3> stress{};  ///< as System::internal_stress(): σ_xx, σ_yy, σ_xy [stress]
  double elastic_energy = 0.0;     ///< as System::elastic_energy() [energy/thickness]
};

/// Derived constants of a scene, printed at start-up.
struct TimeStepInfo {
  double shortest_period = 0.0;  ///< 2π / ω_max over all contacts and walls [time]
  double dt = 0.0;               ///< time step actually used [time]
  double factor = 0.0;           ///< dt / shortest_period
};

/// The complete dynamic state of a System between two steps: what a checkpoint stores so
/// that a System rebuilt from it (System(scene, state)) continues bit for bit as the
/// original would have. Holds the neighbour list itself (pair order is the force sum order,
/// and the positions at its last build decide the next rebuild), the springs with their
/// contact velocity of the last step and sliding flags, the Gear derivatives, the walls,
/// the ledger, the counters and the step count the time is computed from. What System
/// derives from these (masses, inverse radii, thread blocks) is recomputed.
struct SystemState {
  Particles particles;  ///< positions, velocities, accelerations, Gear derivatives, radii, ids
  MovingWall right, top;
  PairList pairs;
  std::vector<double> x_at_build, y_at_build;  ///< disk centres at the last list build
  EnergyLedger ledger;
  StepCounters counters;
  double time = 0.0, time_origin = 0.0;  ///< time = time_origin + steps dt
  std::int64_t steps = 0;
  double dt = 0.0;
  double sigma1 = 0.0, sigma2 = 0.0;  ///< applied stresses of the last step
};

namespace detail {
struct StepContext;  // system_step.hpp
struct DiskView;     // pair_kernel.hpp

enum FailureKind : int {
  kNone = 0,
  kCentreInside = 1,
  kNotFinite = 2,
  kOutsideWalls = 3,
  kWallBox = 4,
};

inline constexpr std::int64_t kNoIndex = std::numeric_limits<std::int64_t>::max();

/// Counts, energy losses and failures of one block of a step, summed over blocks in
/// block order afterwards. The counts and the failure flags do not depend on the order;
/// the losses (ledger only) may differ in the last bits between thread counts.
struct StepTally {
  std::int64_t contacts = 0, sliding = 0, made = 0, broken = 0;
  std::int64_t failed_pair = kNoIndex, failed_particle = kNoIndex;
  int particle_kind = kNone;
  double fric_loss = 0.0, visc_loss = 0.0, wall_visc = 0.0;
  double max_disp2 = 0.0;  ///< velocity Verlet: the largest squared displacement predicted

  void add(const StepTally& o) {
    contacts += o.contacts;
    sliding += o.sliding;
    made += o.made;
    broken += o.broken;
    failed_pair = std::min(failed_pair, o.failed_pair);
    failed_particle = std::min(failed_particle, o.failed_particle);
    particle_kind = std::max(particle_kind, o.particle_kind);
    fric_loss += o.fric_loss;
    visc_loss += o.visc_loss;
    wall_visc += o.wall_visc;
    max_disp2 = std::max(max_disp2, o.max_disp2);
  }
};

/// Force and torque sums of one disk during a step; torque = Σ f_t × lever, the torque on
/// the disk is −r × torque (system_step.cpp).
struct ForceSum {
  double fx = 0.0, fy = 0.0, torque = 0.0;
};

/// Forces of a run of pairs, one entry per pair (structure of arrays, for the pair kernel's
/// vector stores, which never pass the run's last pair): the force on the pair's `first`
/// disk (x, y), f_t × lever (ForceSum's torque term), and with the energy ledger the pair's
/// frictional and viscous losses.
struct PairForces {
  std::vector<double> fx, fy, torque, fric, visc;
  void resize(std::int64_t n) {
    for (auto* v : {&fx, &fy, &torque, &fric, &visc}) v->resize(static_cast<std::size_t>(n));
  }
};
}  // namespace detail

/// The instruction set of the step's pair kernel (pair_kernel.hpp) and of the block's pass
/// around it (pair sums and correction, system_step.cpp): the build's baseline (SSE2 in the
/// default x86-64 build, two lanes per instruction, disks corrected one by one; a native
/// build with AVX2 corrects as the AVX2 pass does), AVX2 (four lanes; velocity Verlet
/// corrects four disks at a time; x86-64 only) or AVX-512 (the same four lanes, with
/// AVX-512's mask registers, 32 vector registers and narrowing moves: F, VL, DQ and BW). By
/// default the widest the processor runs; all give the same bits. Chosen here by tests and
/// benchmarks, for the whole process.
enum class PairKernel { baseline, avx2, avx512 };
[[nodiscard]] bool pair_kernel_available(PairKernel kernel);
/// Throws Error if this processor (or build) does not have `kernel`.
void use_pair_kernel(PairKernel kernel);
[[nodiscard]] PairKernel pair_kernel();
[[nodiscard]] const char* pair_kernel_name(PairKernel kernel);

/// Mass of each moving wall: the scene's walls.mass, or if that is 0 the automatic
/// √N × mean disk mass (about one row of disks) [mass].
double wall_mass(const Scene& scene, const Particles& particles);

/// Shortest contact period of a population of radii with the scene's laws (see .cpp).
double shortest_contact_period(const Scene& scene, double r_min, double wall_mass);

/// The DEM system: state, contact list, applied loads and one time step.
class System {
 public:
  /// Takes the particles (positions, radii; velocities may be zero) and the wall box
  /// [0, width] × [0, height]. `dt` must be ≤ the scene's derived step.
  System(const Scene& scene, Particles particles, double width, double height, double dt);
  /// A system in exactly the state `state` (taken by state() from a system of the same
  /// scene). Throws Error if the state's arrays do not fit together (a damaged checkpoint).
  System(const Scene& scene, SystemState state);

  /// The complete dynamic state (see SystemState).
  [[nodiscard]] SystemState state() const;

  /// Applied wall stresses σ_1 (on the right wall) and σ_2 (on the top wall) as functions
  /// of time [stress].
  std::function<double(double)> sigma1_of_t, sigma2_of_t;
  /// Central-field strength g(t) [1/time²]; empty = no field (the step then pays nothing).
  std::function<double(double)> field_of_t;

  /// Advances `steps` steps; after each, `after_step` (if given) is called and may stop
  /// the advance early by returning false. Returns the number of steps taken. Throws
  /// NumericalFailure (with time, particle or pair, and a remedy) on NaN, a disk centre
  /// inside another disk, a disk outside the walls, or a wall box that collapsed or blew up.
  /// Subnormal numbers are flushed to zero while it runs (see system.cpp).
  std::int64_t advance(std::int64_t steps, const std::function<bool()>& after_step = {});

  /// Restores tangential springs saved with a packing: for each saved pair (rows of the
  /// particle arrays) that is on the current neighbour list, ξ and the contact flag.
  void restore_springs(const std::vector<std::int64_t>& first,
                       const std::vector<std::int64_t>& second,
                       const std::vector<std::int64_t>& touching, const std::vector<double>& xi);

  /// Sets the strain reference to the current wall positions (L_x0, L_y0).
  void set_reference();

  /// Multiplies every velocity (disks: translation and spin; moving walls), and Gear's
  /// higher derivatives with it, by `factor` in [0, 1]: one operator-split step of a
  /// background damping dv/dt = −ν v with factor = exp(−ν dt). Used between steps by the
  /// preparation's settling phase; never by the physics of a run.
  void damp_motion(double factor);

  [[nodiscard]] double time() const noexcept { return time_; }
  [[nodiscard]] double dt() const noexcept { return dt_; }
  [[nodiscard]] double width() const noexcept { return right_.position(); }
  [[nodiscard]] double height() const noexcept { return top_.position(); }
  [[nodiscard]] double width0() const noexcept { return right_.origin; }
  [[nodiscard]] double height0() const noexcept { return top_.origin; }
  /// ε_1 = (L_x0 − L_x)/L_x0 and ε_2, from the displacements (no cancellation).
  [[nodiscard]] double strain1() const noexcept { return -right_.displacement / right_.origin; }
  [[nodiscard]] double strain2() const noexcept { return -top_.displacement / top_.origin; }
  [[nodiscard]] const MovingWall& right_wall() const noexcept { return right_; }
  [[nodiscard]] const MovingWall& top_wall() const noexcept { return top_; }
  /// Cells of the neighbour search's grid at its last build: at most 4 per disk + 16,
  /// however far a disk has flown.
  [[nodiscard]] std::size_t list_cells() const noexcept { return cell_start_.size() - 1; }

  [[nodiscard]] const Particles& particles() const noexcept { return p_; }
  /// The disks, to change before the next advance(): that step then predicts from them (the
  /// call drops the prediction the last step made, `predicted_`, so a reference kept across
  /// an advance() must not be written through). Read through the const overload.
  [[nodiscard]] Particles& particles() noexcept {
    drop_prediction();
    return p_;
  }
  [[nodiscard]] const PairList& pairs() const noexcept { return pairs_; }
  [[nodiscard]] const EnergyLedger& ledger() const noexcept { return ledger_; }
  [[nodiscard]] const StepCounters& counters() const noexcept { return counters_; }
  void reset_counters();

  // Diagnostics, computed on request only (not in the step).
  /// Kinetic energy of disks (translation + rotation) and moving walls [energy/thickness].
  [[nodiscard]] double kinetic_energy() const;
  /// Elastic energy in disk–disk normal and tangential springs and disk–wall contacts.
  [[nodiscard]] double elastic_energy() const;
  /// Love–Weber stress of the elastic contact forces (disk–disk normal and tangential
  /// springs, disk–wall), from the current geometry, compression positive, over the wall
  /// box area: {σ_xx, σ_yy, σ_xy (symmetric part)} [stress].
  [[nodiscard]] std::array<double, 3> internal_stress() const;
  /// internal_stress() and elastic_energy() together, bit for bit, in one pass over the
  /// pairs and the disks (each pair's distance computed once): what a history sample needs.
  [[nodiscard]] ContactMeasures contact_measures() const;
  /// Force of pair k of pairs() from the current positions, velocities and springs
  /// (elastic + damping, clipped as in the step); zero if the disks do not overlap.
  [[nodiscard]] ContactForce contact_force(std::size_t k) const;
  /// Disk area / wall-box area.
  [[nodiscard]] double packing_fraction() const;
  /// Mean contacts per disk, 2 C / N over disk–disk contacts plus disk–wall contacts/N.
  [[nodiscard]] double coordination_number() const;
  /// Number of disks touching a wall.
  [[nodiscard]] std::int64_t wall_contacts() const;

  [[nodiscard]] const Scene& scene() const noexcept { return scene_; }

 private:
  using ForceSum = detail::ForceSum;
  /// The disks begin…end of one thread (begin a multiple of four: the corrector's groups),
  /// the pairs from them into later blocks (cross pairs cross_begin…cross_end of
  /// cross_pairs_) and the cross pairs of earlier blocks into them (see system_step.cpp).
  struct Block {
    std::int64_t begin = 0, end = 0;
    std::int64_t cross_begin = 0, cross_end = 0;
    std::vector<std::int64_t> cross_in;  ///< indices into cross_pairs_, in pair order
    std::vector<std::array<double, 2>> wall_reactions;  ///< (right, top) per disk touching one
    detail::PairForces batch;  ///< pair forces of one batch (≥ the longest row)
    detail::StepTally tally;   ///< the block's counts in the current step
  };
  using StepFn = void (System::*)();
  /// The step's instantiation for a set of features (system_step.cpp).
  static StepFn step_for(bool gear, bool area, bool friction, bool field, bool ledger);

  template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger>
  void step_impl();
  template <IntegratorKind I>
  double predict_disks(std::int64_t begin, std::int64_t end, bool fused);
  /// The arrays of the step's stages (pair_kernel.hpp, DiskView): the predicted disks are
  /// next_x_ … next_w_ in a fused step (velocity Verlet predicting in the corrector pass),
  /// the state's own arrays otherwise.
  detail::DiskView step_disks(bool fused);
  template <IntegratorKind I>
  void predict_walls();
  template <IntegratorKind I, NormalLaw L, bool Friction, bool Ledger>
  void cross_forces(const detail::StepContext& c, const Block& block, detail::StepTally& tally);
  template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger>
  void forces_and_correct(const detail::StepContext& c, Block& block, detail::StepTally& tally);
  template <IntegratorKind I, bool Ledger>
  void correct_walls(const detail::StepContext& c, detail::StepTally& tally);
  /// Builds the list from the disks at (x, y): the positions the step computes forces at.
  void build_neighbour_list(const std::vector<double>& x, const std::vector<double>& y);
  /// The pass behind internal_stress, elastic_energy and contact_measures, computing what is
  /// asked for (contact_measures.cpp).
  ContactMeasures measure_contacts(bool stress, bool energy) const;
  void partition_blocks();
  void check_failure();

  Scene scene_;
  Particles p_;
  PairList pairs_;
  PairList spare_pairs_;  ///< the previous list, kept for its buffers
  MovingWall right_, top_;
  EnergyLedger ledger_;
  StepCounters counters_;
  double time_ = 0.0;
  double time_origin_ = 0.0;  ///< time = time_origin_ + steps_ dt
  std::int64_t steps_ = 0;
  double dt_ = 0.0;
  double skin_ = 0.0;
  double sigma1_ = 0.0, sigma2_ = 0.0;  ///< applied stresses used in the last step
  std::vector<double> x_at_build_, y_at_build_;
  /// Velocity Verlet's next step, predicted as each disk is corrected (system_step.cpp,
  /// stage 3): positions and velocities at t + dt and the largest squared displacement
  /// since the list was built. Used only while `predicted_` holds: anything that changes
  /// the disks between steps (damp_motion, particles()) drops it, and the next step then
  /// predicts in a pass of its own and leaves the one after to predict too (`dropped_`).
  std::vector<double> next_x_, next_y_, next_vx_, next_vy_, next_w_;
  double next_max_disp2_ = 0.0;
  bool predicted_ = false, dropped_ = false;
  void drop_prediction() noexcept {
    predicted_ = false;
    dropped_ = true;
  }
  /// Whether velocity Verlet's steps predict in the corrector pass. It saves a pass and a
  /// parallel region but streams five more arrays per step, which costs more than it saves
  /// once they leave the cache (measured, docs/dem.md "The time step"): up to 40 000 disks
  /// per thread.
  bool fuse_prediction_ = false;
  std::vector<ForceSum> sums_;  ///< per disk, zero between steps
  std::vector<Block> blocks_;   ///< one per thread
  /// Per row: the first pair whose `second` lies beyond the row's block (cross pairs are a
  /// suffix of each row, since rows are sorted by `second`).
  std::vector<std::int64_t> row_cross_;
  std::vector<std::int64_t> cross_pairs_;  ///< pairs between blocks, in pair order
  detail::PairForces cross_force_;         ///< their forces, computed first in a step
  // Cell-grid buffers of the neighbour search, reused across rebuilds.
  std::vector<std::int64_t> cell_start_, cell_of_particle_;
  std::vector<std::int32_t> cell_members_, row_buffer_;
  double max_radius_ = 0.0;

  // Failure flags set inside the parallel loops, examined after each step.
  std::int64_t failed_pair_ = -1, failed_particle_ = -1;
  int failure_kind_ = 0;
};

}  // namespace shakedown::dem
