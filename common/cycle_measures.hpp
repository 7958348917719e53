#pragma once
/// @file
/// The per-cycle measures that the DEM test (dem/) and the continuum model (plasticity/)
/// both report, defined once so that calibration/ and users compare like with like
/// (docs/physics.md §2.5). Cycle N spans τ ∈ [(N−1) t0, N t0]; compression is positive,
/// γ = ε_2 − ε_1, ε_v = ε_1 + ε_2, q = (σ_2 − σ_1)/2, p = (σ_1 + σ_2)/2.
///
/// Columns written by add_cycle_columns(), in the order of CycleColumn:
///   cycle, t_end, gamma, dgamma_dN, eps_v, deps_v_dN, resilient_strain,
///   resilient_modulus, loop_dissipation, loop_dissipation_total, loading_work, Lambda

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "common/table.hpp"

namespace shakedown {

/// What one cycle measured. The integrals are over the cycle; the producer chooses how
/// to evaluate them (DEM: trapezoid per time step; model: exact or as ODE quadratures).
struct CycleMeasures {
  int cycle = 0;
  double t_end = 0.0;                   ///< time at the end of the cycle [time]
  double gamma = 0.0;                   ///< γ_N at the end of the cycle [1]
  double eps_v = 0.0;                   ///< ε_v at the end of the cycle [1]
  double gamma_max = 0.0;               ///< largest γ within the cycle [1]
  double q_range = 0.0;                 ///< q_max − q_min of the applied cycle [stress]
  double loop_dissipation = 0.0;        ///< ∮ q dγ [stress]
  double loop_dissipation_total = 0.0;  ///< ∮ (p dε_v + q dγ) [stress]
  double loading_work = 0.0;            ///< ∫ q dγ over the first (rising) half [stress]
};

/// The shared per-cycle columns in their order in a table (add_cycle_columns) and in a row
/// (cycle_row): each enumerator is named as its column.
enum class CycleColumn : std::size_t {
  cycle,
  t_end,
  gamma,
  dgamma_dN,
  eps_v,
  deps_v_dN,
  resilient_strain,
  resilient_modulus,
  loop_dissipation,
  loop_dissipation_total,
  loading_work,
  Lambda,
  count  ///< not a column: how many there are
};

/// Number of columns add_cycle_columns() adds.
inline constexpr int kSharedCycleColumnCount = static_cast<int>(CycleColumn::count);

/// The value of `column` in a row that starts with the shared columns (cycle_row()).
inline double cycle_value(const std::vector<double>& row, CycleColumn column) {
  return row.at(static_cast<std::size_t>(column));
}

/// Relative size below which a cycle's loading work counts as rounding noise: |W| ≤
/// kLoadingWorkNoise × q_range × (largest strain excursion of the cycle from its start or
/// its end). A loading work summed over n ≤ 1e7 steps in double precision carries a
/// rounding error of at most ~n·2⁻⁵³ ≈ 1e-9 of that scale.
inline constexpr double kLoadingWorkNoise = 1e-9;

/// Adds the shared per-cycle columns (see the file comment) to an empty table.
void add_cycle_columns(Table& table, const std::string& stress_unit, const std::string& time_unit);

/// The shared columns' values for one cycle; `gamma_prev`, `eps_v_prev` are the values at
/// the end of the previous cycle (0 before cycle 1). The resilient strain is
/// gamma_max − gamma, the resilient modulus q_range / resilient strain (NaN if the
/// resilient strain is not positive), Λ_N = loop_dissipation / loading_work (NaN if the
/// loading work is rounding noise, see kLoadingWorkNoise).
std::vector<double> cycle_row(const CycleMeasures& m, double gamma_prev, double eps_v_prev);

/// Median of the finite values of `values` (NaN if there is none; the mean of the two
/// middle values for an even count).
double median_of_finite(std::vector<double> values);

/// What the end of a run shows, from a /cycles table with the shared columns and
/// sliding_fraction_max (NaN where the table has no cycle): γ_N of the last cycle, the mean
/// dγ/dN and the median finite Λ_N over the last quarter of the cycles (at least one), the
/// largest n_s over all cycles.
struct LateMeasures {
  double gamma_final = NAN;   ///< [1]
  double eps_v_final = NAN;   ///< [1]
  double rate_late = NAN;     ///< [1 per cycle]
  double lambda_late = NAN;   ///< [1]
  double lambda_final = NAN;  ///< Λ_N of the last cycle [1]
  double sliding_max = NAN;   ///< [1]
};
LateMeasures late_measures(const Table& cycles);

}  // namespace shakedown
