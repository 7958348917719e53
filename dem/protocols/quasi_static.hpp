#pragma once
/// @file
/// Is a cyclic run quasi-static? Per-cycle diagnostics and the run-level criterion
/// (docs/dem.md, "Quasi-static loops").
///
/// A rate-independent material under a stress cycle reaches its largest strain when the
/// load peaks; inertia and viscosity make the strain lag behind. Three measures per cycle:
///   phase_lag                  (τ at the largest γ − τ at the largest q) / t0, in
///                              [−0.5, 0.5]; q peaks at τ = t0/2. A rate-independent
///                              material peaks with the load, however it ratchets; inertia,
///                              viscosity and creep delay the peak (lag > 0).
///   kinetic_elastic_ratio_max  max over the history samples of (kinetic energy of disks
///                              and walls) / (elastic energy stored in the contacts)
///   inertial_number_max        max over the history samples of I = |dγ/dt| d √(ρ / p),
///                              dγ/dt over one sample interval, d the mean diameter,
///                              ρ the grain density, p the mean applied stress
/// A run is flagged rate-dependent when, over its cycles (the first left out when there
/// are three or more), the median phase_lag (signed: only a delay is rate dependence) or
/// the median inertial number exceeds its limit in QuasiStaticCriterion.

#include <cstdint>
#include <string>
#include <vector>

#include "common/table.hpp"

namespace shakedown::dem {

/// Limits of the quasi-static criterion. The defaults and why: docs/dem.md.
struct QuasiStaticCriterion {
  double max_phase_lag = 0.02;        ///< |lag| as a fraction of the period
  double max_inertial_number = 1e-3;  ///< the quasi-static limit of dense granular flow
};

/// Accumulates one cycle's diagnostics; start_cycle, then add_step every time step and
/// add_sample at every history sample, then finish.
class CycleDiagnostics {
 public:
  /// `steps_per_cycle` steps per cycle, `mean_diameter` [length], `density` [mass/length³].
  CycleDiagnostics(std::int64_t steps_per_cycle, double mean_diameter, double density);

  /// A new cycle starts at deviatoric strain `gamma` and time `time`.
  void start_cycle(double time, double gamma);
  /// After each step: the deviatoric strain γ.
  void add_step(double gamma);
  /// At a history sample: time, γ, mean applied stress p, kinetic and elastic energy.
  void add_sample(double time, double gamma, double p, double kinetic, double elastic);

  /// The three per-cycle columns, in the order of add_columns.
  [[nodiscard]] std::vector<double> finish() const;

  /// Adds the three columns (phase_lag, kinetic_elastic_ratio_max, inertial_number_max).
  static void add_columns(Table& cycles);

 private:
  std::int64_t steps_per_cycle_;
  double diameter_, density_;
  std::vector<double> gamma_;  ///< γ after each step of the cycle, [0] = at its start
  double last_time_ = 0.0, last_gamma_ = 0.0;
  double ratio_max_ = 0.0, inertial_max_ = 0.0;
};

/// The run-level verdict from a /cycles table with the diagnostic columns.
struct QuasiStaticVerdict {
  bool judged = false;                  ///< the run had a cycle to judge
  bool quasi_static = true;             ///< meaningful only if judged
  double median_phase_lag = 0.0;        ///< median phase_lag over the judged cycles
  double median_inertial_number = 0.0;  ///< median inertial_number_max
  double median_kinetic_ratio = 0.0;    ///< median kinetic_elastic_ratio_max (reported)
  int cycles_judged = 0;
  std::string summary;  ///< one line: the medians against the limits, and the verdict
};

/// Judges a run's cycles table (NaN measures are left out of the medians).
QuasiStaticVerdict judge_quasi_static(const Table& cycles,
                                      const QuasiStaticCriterion& criterion = {});

}  // namespace shakedown::dem
