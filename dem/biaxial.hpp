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
#include "dem/quasi_static.hpp"
#include "dem/sample.hpp"
#include "dem/scene.hpp"
#include "dem/system.hpp"

namespace shakedown::dem {

/// One /snapshots entry: the state at the end of a cycle.
struct Snapshot {
  int cycle = 0;
  double time = 0.0;
  std::vector<double> x, y, vx, vy, w, radius;
  std::vector<std::int64_t> id;                    ///< disk id of each row
  std::vector<std::int64_t> contact_i, contact_j;  ///< disk ids of touching pairs
  std::vector<double> contact_fx, contact_fy;      ///< force on disk contact_i [force/thickness]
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
  QuasiStaticVerdict quasi_static;  ///< judged from `cycles` (dem/quasi_static.hpp)
};

/// Progress of a running test: called after every cycle.
struct CycleProgress {
  int cycle = 0, cycles = 0;
  double gamma = 0.0, lambda = 0.0;
  double elapsed_seconds = 0.0;
};
using ProgressFn = std::function<void(const CycleProgress&)>;

/// Options that are not part of the physics.
struct RunOptions {
  ProgressFn progress;
  const std::atomic<bool>* interrupt = nullptr;  ///< set to stop after the current step batch
};

/// Runs the scene's cyclic loading on `system` (a prepared sample at equilibrium, strain
/// reference set). Never throws for numerical failure or collapse: they end the run and
/// are reported in RunResult. Throws Error only for programming or input errors.
RunResult run_cyclic_test(System& system, const Scene& scene, const RunOptions& options = {});

/// Writes a run to HDF5 (`/meta`, `/history`, `/cycles`, `/snapshots` if any), atomically.
/// `/meta` attributes: program, units, sign_convention, complete, collapsed, status,
/// time_step, steps_per_cycle, unit labels, the quasi-static verdict (quasi_static = 0/1,
/// quasi_static_summary, the medians and limits); `/meta/scene` is the resolved scene.
void write_run(const std::string& path, const Scene& scene, const RunResult& result);

/// Writes `<stem>_history.csv` and `<stem>_cycles.csv` beside an output path `x.h5`.
void write_run_csv(const std::string& h5_path, const RunResult& result);

}  // namespace shakedown::dem
