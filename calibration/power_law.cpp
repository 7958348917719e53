#include "calibration/power_law.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace shakedown::calibration {

PowerLawFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y) {
  PowerLawFit fit;
  fit.exponent = fit.std_error = fit.prefactor = fit.rms_ln = NAN;
  fit.x_min = fit.x_max = NAN;
  std::vector<double> lx, ly;
  for (std::size_t i = 0; i < x.size() && i < y.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i]) && x[i] > 0 && y[i] > 0) {
      lx.push_back(std::log(x[i]));
      ly.push_back(std::log(y[i]));
    }
  fit.points = static_cast<int>(lx.size());
  if (lx.empty()) {
    fit.note = "no point with a finite positive value";
    return fit;
  }
  const auto [lo, hi] = std::minmax_element(lx.begin(), lx.end());
  fit.x_min = std::exp(*lo);
  fit.x_max = std::exp(*hi);
  // Distinct to far above round-off: one amplitude run on several samples has no slope.
  if (*hi - *lo < 1e-9) {
    fit.note = fmt::format("all {} points at one amplitude: no slope to fit", fit.points);
    return fit;
  }
  const double n = static_cast<double>(lx.size());
  double mx = 0.0, my = 0.0;
  for (std::size_t i = 0; i < lx.size(); ++i) mx += lx[i] / n, my += ly[i] / n;
  // Centred sums: no cancellation however far ln x lies from 0.
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t i = 0; i < lx.size(); ++i) {
    sxx += (lx[i] - mx) * (lx[i] - mx);
    sxy += (lx[i] - mx) * (ly[i] - my);
  }
  fit.exponent = sxy / sxx;
  fit.prefactor = std::exp(my - fit.exponent * mx);
  double ssr = 0.0;
  for (std::size_t i = 0; i < lx.size(); ++i) {
    const double r = ly[i] - (my + fit.exponent * (lx[i] - mx));
    ssr += r * r;
  }
  fit.rms_ln = std::sqrt(ssr / n);
  if (lx.size() >= 3) fit.std_error = std::sqrt(ssr / (n - 2.0) / sxx);
  fit.fitted = true;
  return fit;
}

LambdaPowerLaw lambda_power_law(const DemLimits& limits) {
  LambdaPowerLaw out;
  out.limit = std::numeric_limits<double>::infinity();
  for (const AmplitudeInterval& iv : limits.limits)
    if (iv.onset == Onset::plastic_shakedown) out.limit = iv.high;
  std::vector<double> x, y;
  double viscous_sum = 0.0;
  for (std::size_t i = 0; i < limits.runs.size(); ++i) {
    const DemClassification& c = limits.runs[i];
    const bool usable = std::isfinite(c.lambda) && c.lambda > 0.0;
    // Amplitudes within 1e-9 relative are one amplitude (dem_limits).
    if (c.amplitude >= out.limit * (1.0 - 1e-9)) {
      if (c.collapsed || !usable || c.regime == DemRegime::viscous_shakedown) continue;
      out.runs.push_back(i);
      x.push_back(c.amplitude);
      y.push_back(c.lambda);
    } else if (usable && c.regime == DemRegime::viscous_shakedown) {
      viscous_sum += c.lambda;
      ++out.viscous_runs;
    }
  }
  out.viscous_lambda = out.viscous_runs > 0 ? viscous_sum / out.viscous_runs : NAN;
  if (!std::isfinite(out.limit)) {
    out.fit = fit_power_law({}, {});
    out.fit.note =
        "no amplitude of the sweep has sliding contacts (every verdict is viscous shakedown): "
        "there is no frictional dissipation to fit";
    return out;
  }
  out.fit = fit_power_law(x, y);
  if (!out.fit.fitted)
    out.fit.note = fmt::format("above the limit (Δσ ≥ {:.4g}): {}", out.limit, out.fit.note);
  return out;
}

}  // namespace shakedown::calibration
