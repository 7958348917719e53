#include "common/cycle_measures.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace shakedown {

namespace {

/// What a shared column's unit is.
enum class Unit { one, stress, time };

/// A shared column: its enumerator (the position), name, unit and description.
struct SharedColumn {
  CycleColumn column;
  const char* name;
  Unit unit;
  const char* description;
};

constexpr std::array<SharedColumn, kSharedCycleColumnCount> kSharedColumns{{
    {CycleColumn::cycle, "cycle", Unit::one, "cycle number N"},
    {CycleColumn::t_end, "t_end", Unit::time, "time at the end of the cycle"},
    {CycleColumn::gamma, "gamma", Unit::one,
     "permanent deviatoric strain gamma_N at the end of the cycle"},
    {CycleColumn::dgamma_dN, "dgamma_dN", Unit::one, "ratcheting rate gamma_N - gamma_{N-1}"},
    {CycleColumn::eps_v, "eps_v", Unit::one, "permanent volumetric strain at the end of the cycle"},
    {CycleColumn::deps_v_dN, "deps_v_dN", Unit::one, "eps_v,N - eps_v,N-1"},
    {CycleColumn::resilient_strain, "resilient_strain", Unit::one,
     "max gamma within the cycle minus gamma_N"},
    {CycleColumn::resilient_modulus, "resilient_modulus", Unit::stress,
     "(q_max - q_min) / resilient_strain; NaN when resilient_strain is 0 (the cycle "
     "recovered nothing: gamma was largest at its end, as in a collapsing run)"},
    {CycleColumn::loop_dissipation, "loop_dissipation", Unit::stress,
     "loop area: closed integral of q dgamma over the cycle"},
    {CycleColumn::loop_dissipation_total, "loop_dissipation_total", Unit::stress,
     "closed integral of (p deps_v + q dgamma)"},
    {CycleColumn::loading_work, "loading_work", Unit::stress,
     "integral of q dgamma over the rising half of the cycle"},
    {CycleColumn::Lambda, "Lambda", Unit::one,
     "scaled dissipation loop_dissipation / loading_work"},
}};

constexpr bool columns_in_enum_order() {
  for (std::size_t i = 0; i < kSharedColumns.size(); ++i)
    if (static_cast<std::size_t>(kSharedColumns[i].column) != i) return false;
  return true;
}
static_assert(columns_in_enum_order(), "kSharedColumns must list CycleColumn in its order");

}  // namespace

void add_cycle_columns(Table& c, const std::string& S, const std::string& T) {
  for (const SharedColumn& column : kSharedColumns)
    c.add_column(column.name,
                 column.unit == Unit::stress ? S
                 : column.unit == Unit::time ? T
                                             : std::string("1"),
                 column.description);
}

std::vector<double> cycle_row(const CycleMeasures& m, double gamma_prev, double eps_v_prev) {
  const double resilient = m.gamma_max - m.gamma;
  // The loading work is rounding noise when it is below kLoadingWorkNoise of the work
  // scale q_range × (largest strain excursion of the cycle); Λ is then undefined.
  const double excursion =
      std::max({resilient, m.gamma_max - gamma_prev, std::abs(m.gamma - gamma_prev)});
  const double work_scale = std::abs(m.q_range) * excursion;
  const bool work_defined =
      m.loading_work != 0.0 && std::abs(m.loading_work) > kLoadingWorkNoise * work_scale;
  std::vector<double> row(kSharedCycleColumnCount);
  const auto at = [&row](CycleColumn column) -> double& {
    return row[static_cast<std::size_t>(column)];
  };
  at(CycleColumn::cycle) = static_cast<double>(m.cycle);
  at(CycleColumn::t_end) = m.t_end;
  at(CycleColumn::gamma) = m.gamma;
  at(CycleColumn::dgamma_dN) = m.gamma - gamma_prev;
  at(CycleColumn::eps_v) = m.eps_v;
  at(CycleColumn::deps_v_dN) = m.eps_v - eps_v_prev;
  at(CycleColumn::resilient_strain) = resilient;
  at(CycleColumn::resilient_modulus) = resilient > 0.0 ? m.q_range / resilient : NAN;
  at(CycleColumn::loop_dissipation) = m.loop_dissipation;
  at(CycleColumn::loop_dissipation_total) = m.loop_dissipation_total;
  at(CycleColumn::loading_work) = m.loading_work;
  at(CycleColumn::Lambda) = work_defined ? m.loop_dissipation / m.loading_work : NAN;
  return row;
}

double median_of_finite(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

LateMeasures late_measures(const Table& c) {
  LateMeasures m;
  const std::size_t n = c.rows();
  if (n == 0) return m;
  m.gamma_final = c.values("gamma").back();
  m.eps_v_final = c.values("eps_v").back();
  m.lambda_final = c.values("Lambda").back();
  const std::size_t from = n - std::max<std::size_t>(1, n / 4);
  const auto& rate = c.values("dgamma_dN");
  const auto& lambda = c.values("Lambda");
  m.rate_late = 0.0;
  for (std::size_t k = from; k < n; ++k) m.rate_late += rate[k];
  m.rate_late /= static_cast<double>(n - from);
  m.lambda_late = median_of_finite(
      std::vector<double>(lambda.begin() + static_cast<std::ptrdiff_t>(from), lambda.end()));
  m.sliding_max = 0.0;
  for (double v : c.values("sliding_fraction_max")) m.sliding_max = std::max(m.sliding_max, v);
  return m;
}

}  // namespace shakedown
