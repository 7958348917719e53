#include "dem/protocols/quasi_static.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "common/cycle_measures.hpp"

namespace shakedown::dem {

CycleDiagnostics::CycleDiagnostics(std::int64_t steps_per_cycle, double mean_diameter,
                                   double density)
    : steps_per_cycle_(steps_per_cycle), diameter_(mean_diameter), density_(density) {
  gamma_.reserve(static_cast<std::size_t>(steps_per_cycle) + 1);
}

void CycleDiagnostics::start_cycle(double time, double gamma) {
  gamma_.clear();
  gamma_.push_back(gamma);
  last_time_ = time;
  last_gamma_ = gamma;
  ratio_max_ = 0.0;
  inertial_max_ = 0.0;
}

void CycleDiagnostics::add_step(double gamma) {
  gamma_.push_back(gamma);
}

void CycleDiagnostics::add_sample(double time, double gamma, double p, double kinetic,
                                  double elastic) {
  if (elastic > 0.0) ratio_max_ = std::max(ratio_max_, kinetic / elastic);
  const double dt = time - last_time_;
  if (dt > 0.0 && p > 0.0) {
    const double rate = std::abs(gamma - last_gamma_) / dt;
    inertial_max_ = std::max(inertial_max_, rate * diameter_ * std::sqrt(density_ / p));
  }
  last_time_ = time;
  last_gamma_ = gamma;
}

std::vector<double> CycleDiagnostics::finish() const {
  // Peak of γ itself, placed between steps by a parabola through the largest value and its
  // two neighbours. Not detrended: a rate-independent material accrues permanent strain
  // only while the load rises, so its γ peaks exactly with q whatever it ratchets (a chord
  // subtracted over the whole cycle would move that peak earlier), while a creep goes on
  // after the peak and moves it later, as it should: creep is rate dependence. A wider
  // fitted window would be biased too: a loop is flatter after its peak (elastic
  // unloading) than before it (plastic loading).
  const std::size_t n = gamma_.size() - 1;
  if (n < 2 || static_cast<std::int64_t>(n) != steps_per_cycle_)
    return {NAN, ratio_max_, inertial_max_};
  const auto best =
      static_cast<std::size_t>(std::max_element(gamma_.begin(), gamma_.end()) - gamma_.begin());
  double position = static_cast<double>(best);
  if (best > 0 && best < n) {
    const double a = gamma_[best - 1], b = gamma_[best], c = gamma_[best + 1];
    const double curvature = a - 2.0 * b + c;
    if (curvature < 0.0) position += 0.5 * (a - c) / curvature;
  }
  return {position / static_cast<double>(n) - 0.5, ratio_max_, inertial_max_};
}

void CycleDiagnostics::add_columns(Table& c) {
  c.add_column("phase_lag", "1",
               "time of the largest gamma minus time of the largest q, over the period "
               "(0 = rate-independent; > 0: the strain lags the load)");
  c.add_column("kinetic_elastic_ratio_max", "1",
               "max over the history samples of kinetic energy / stored elastic energy");
  c.add_column("inertial_number_max", "1",
               "max over the history samples of |dgamma/dt| d sqrt(rho/p), d mean diameter");
}

QuasiStaticVerdict judge_quasi_static(const Table& cycles, const QuasiStaticCriterion& criterion) {
  QuasiStaticVerdict v;
  const std::size_t n = cycles.rows();
  const std::size_t from = n >= 3 ? 1 : 0;
  std::vector<double> lag, inertial, ratio;
  for (std::size_t k = from; k < n; ++k) {
    lag.push_back(cycles.values("phase_lag")[k]);
    inertial.push_back(cycles.values("inertial_number_max")[k]);
    ratio.push_back(cycles.values("kinetic_elastic_ratio_max")[k]);
  }
  v.cycles_judged = static_cast<int>(n - from);
  v.judged = v.cycles_judged > 0;
  v.median_phase_lag = median_of_finite(lag);
  v.median_inertial_number = median_of_finite(inertial);
  v.median_kinetic_ratio = median_of_finite(ratio);
  // NaN medians (no cycle) do not flag a run: there is nothing to judge.
  const bool lag_bad = v.median_phase_lag > criterion.max_phase_lag;
  const bool inertial_bad = v.median_inertial_number > criterion.max_inertial_number;
  v.quasi_static = !(lag_bad || inertial_bad);
  v.summary = fmt::format(
      "{}: median over {} cycles of phase lag {:.3g} (limit {:.3g}), inertial number "
      "{:.3g} (limit {:.3g}), kinetic/elastic energy {:.3g}",
      n == 0           ? "not judged (no cycle)"
      : v.quasi_static ? "quasi-static"
                       : "rate-dependent",
      v.cycles_judged, v.median_phase_lag, criterion.max_phase_lag, v.median_inertial_number,
      criterion.max_inertial_number, v.median_kinetic_ratio);
  return v;
}

}  // namespace shakedown::dem
