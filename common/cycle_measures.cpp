#include "common/cycle_measures.hpp"

#include <algorithm>
#include <cmath>

namespace shakedown {

void add_cycle_columns(Table& c, const std::string& S, const std::string& T) {
  c.add_column("cycle", "1", "cycle number N");
  c.add_column("t_end", T, "time at the end of the cycle");
  c.add_column("gamma", "1", "permanent deviatoric strain gamma_N at the end of the cycle");
  c.add_column("dgamma_dN", "1", "ratcheting rate gamma_N - gamma_{N-1}");
  c.add_column("eps_v", "1", "permanent volumetric strain at the end of the cycle");
  c.add_column("deps_v_dN", "1", "eps_v,N - eps_v,N-1");
  c.add_column("resilient_strain", "1", "max gamma within the cycle minus gamma_N");
  c.add_column("resilient_modulus", S,
               "(q_max - q_min) / resilient_strain; NaN when resilient_strain is 0 (the cycle "
               "recovered nothing: gamma was largest at its end, as in a collapsing run)");
  c.add_column("loop_dissipation", S, "loop area: closed integral of q dgamma over the cycle");
  c.add_column("loop_dissipation_total", S, "closed integral of (p deps_v + q dgamma)");
  c.add_column("loading_work", S, "integral of q dgamma over the rising half of the cycle");
  c.add_column("Lambda", "1", "scaled dissipation loop_dissipation / loading_work");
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
  return {static_cast<double>(m.cycle),
          m.t_end,
          m.gamma,
          m.gamma - gamma_prev,
          m.eps_v,
          m.eps_v - eps_v_prev,
          resilient,
          resilient > 0.0 ? m.q_range / resilient : NAN,
          m.loop_dissipation,
          m.loop_dissipation_total,
          m.loading_work,
          work_defined ? m.loop_dissipation / m.loading_work : NAN};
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
