#pragma once
/// @file
/// The cyclic biaxial test (docs/physics.md §2.4–2.5) and its outputs.
///
/// Loading: σ_1 = P0 on the right wall; σ_2(τ) = P0 [1 + (Δσ/2)(1 − cos(2π τ / t0))] on
/// the top wall, τ = time since the start of loading. Cycle N spans τ ∈ [(N−1) t0, N t0].
///
/// Measures (compression positive): ε_1 = (L_x0 − L_x)/L_x0, ε_2 = (L_y0 − L_y)/L_y0,
/// ε_v = ε_1 + ε_2, γ = ε_2 − ε_1, p = (σ_1 + σ_2)/2, q = (σ_2 − σ_1)/2 from the applied
/// stresses. Loop integrals are accumulated every time step (trapezoidal rule), not from
/// the sampled history:
///   loop_dissipation       ∮ q dγ over the cycle                  [stress]
///   loop_dissipation_total ∮ (p dε_v + q dγ)                        [stress]
///   loading_work           ∫ q dγ over the rising half (σ_2 increasing)
///   Lambda                 loop_dissipation / loading_work (Λ_N)
///   resilient_strain       max γ within the cycle − γ at its end
///   resilient_modulus      (q_max − q_min) / resilient_strain       [stress]
///   sliding_fraction_max   n_s: max over the cycle's steps of sliding / contacts
/// The energy ledger (per unit thickness) over the cycle: wall_work = Δkinetic +
/// Δelastic + frictional + viscous + ledger_residual; micro_dissipation = (frictional +
/// viscous) / (L_x0 L_y0), comparable with loop_dissipation_total.

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "common/table.hpp"
#include "dem/kernel/system.hpp"
#include "dem/protocols/quasi_static.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::io {
class H5Writer;
class PendingFiles;
class H5Reader;
}  // namespace shakedown::io

namespace shakedown::dem {

/// One /snapshots entry: the state at the end of a cycle.
struct Snapshot {
  int cycle = 0;
  double time = 0.0;
  std::vector<double> x, y, vx, vy, w, radius;
  std::vector<std::int64_t> id;                    ///< disk id of each row
  std::vector<std::int64_t> contact_i, contact_j;  ///< disk ids of touching pairs
  std::vector<double> contact_fx, contact_fy;      ///< force on disk contact_i [force/thickness]
  /// Normal force (along the unit vector from contact_j to contact_i, repulsion positive)
  /// and tangential force (along that normal turned +90°) on contact_i [force/thickness]:
  /// (fx, fy) = fn n + ft t.
  std::vector<double> contact_fn, contact_ft;
  std::vector<std::int64_t> contact_sliding;  ///< 1: the spring sits at the Coulomb cap μ f_n
};

/// What a cyclic run produced. Tables hold everything measured up to the end, also when
/// the run stopped early (then `complete` is false and `status` says why).
struct RunResult {
  Table history;
  Table cycles;
  std::vector<Snapshot> snapshots;
  TimeStepInfo time_step;
  std::int64_t steps_per_cycle = 0;
  int cycles_done = 0;
  bool complete = false;   ///< all requested cycles ran
  bool collapsed = false;  ///< stopped by the collapse-strain criterion
  std::string status;  ///< "complete", "incremental collapse during cycle N (t = … into it): …",
                       ///< "numerical failure: …", "interrupted at cycle N"
  double wall_seconds = 0.0;
  PreparationReport preparation;
  QuasiStaticVerdict quasi_static;  ///< judged from `cycles` (dem/protocols/quasi_static.hpp)
};

/// Progress of a running test: called after every cycle.
struct CycleProgress {
  int cycle = 0, cycles = 0;
  double gamma = 0.0, lambda = 0.0;
  double elapsed_seconds = 0.0;
};
using ProgressFn = std::function<void(const CycleProgress&)>;

/// What run_cyclic_test keeps between two cycles: with the system's complete state, all a
/// run needs to continue after cycle `cycles_done` exactly (bit for bit) as it would have
/// gone on without stopping. Written to disk by dem/io/checkpoint.hpp.
struct RunCheckpoint {
  int cycles_done = 0;      ///< closed cycles; the run continues with cycle cycles_done + 1
  double t_start = 0.0;     ///< system time at the start of the cyclic loading [time]
  double gamma_prev = 0.0;  ///< γ at the end of cycle cycles_done [1]
  double eps_v_prev = 0.0;  ///< ε_v at the end of cycle cycles_done [1]
  double kinetic_start = 0.0, elastic_start = 0.0;  ///< energies then [energy/thickness]
  EnergyLedger ledger_start;                        ///< the ledger then
  Table history, cycles;                            ///< the tables written so far
  std::vector<Snapshot> snapshots;
  double wall_seconds = 0.0;      ///< run time so far (a resumed run adds to it) [s]
  PreparationReport preparation;  ///< the sample's, for the final file
  SystemState system;
};

/// Options that are not part of the physics.
struct RunOptions {
  ProgressFn progress;
  const std::atomic<bool>* interrupt = nullptr;  ///< set to stop after the current step batch
  /// Called after every `checkpoint_every` closed cycles (0 = never; not after the last
  /// cycle, which the final file follows at once) with the run's state; typically writes
  /// it (write_checkpoint). Called before `progress` for that cycle.
  int checkpoint_every = 0;
  std::function<void(const RunCheckpoint&)> checkpoint;
  /// Continue from this checkpoint instead of starting: the system passed to
  /// run_cyclic_test must be System(scene, resume->system) and the scene the checkpoint's.
  const RunCheckpoint* resume = nullptr;
  /// The sample's report, carried into the checkpoints and RunResult::preparation (a
  /// resumed run takes the checkpoint's).
  PreparationReport preparation;
};

/// Runs the scene's cyclic loading on `system` (a prepared sample at equilibrium, strain
/// reference set). Never throws for numerical failure or collapse: they end the run and
/// are reported in RunResult. Throws Error only for programming or input errors.
RunResult run_cyclic_test(System& system, const Scene& scene, const RunOptions& options = {});

/// Writes a run to HDF5 (`/meta`, `/history`, `/cycles`, `/snapshots` if any), atomically.
/// `/meta` attributes: program, units, sign_convention, complete, collapsed, status,
/// time_step, steps_per_cycle, unit labels, the quasi-static verdict (quasi_static = 0/1,
/// quasi_static_summary, the medians and limits); `/meta/scene` is the resolved scene. With
/// output.paraview, first the snapshots as VTU/PVD in paraview_folder(path) (dem/io/paraview.hpp).
/// With `pending`, the file is renamed into place by its publish() (io::PendingFiles).
void write_run(const std::string& path, const Scene& scene, const RunResult& result,
               io::PendingFiles* pending = nullptr);

/// Writes `snapshots` as groups `<root>/cycle_NNNNNN` (the /snapshots layout of write_run).
void write_snapshots(io::H5Writer& out, const Scene& scene, const std::vector<Snapshot>& snapshots,
                     const std::string& root);
/// Reads the snapshots of `cycles` that write_snapshots wrote under `root`.
std::vector<Snapshot> read_snapshots(const io::H5Reader& in, const std::string& root,
                                     const std::vector<int>& cycles);

/// Reads back what write_run wrote, as far as a finished run's summary needs it: /meta
/// (status, flags, cycles_done, time step, wall time), /history, /cycles, the quasi-static
/// verdict judged again from /cycles. Throws Error naming the file if it is not a DEM run.
RunResult read_run(const std::string& path);

/// The CSV tables of a run file `x.h5`: `x_history.csv` and `x_cycles.csv` beside it.
std::vector<std::string> run_csv_paths(const std::string& h5_path);

/// Writes the run_csv_paths(h5_path) tables (renamed by `pending` if given).
void write_run_csv(const std::string& h5_path, const RunResult& result,
                   io::PendingFiles* pending = nullptr);

}  // namespace shakedown::dem
