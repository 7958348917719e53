// A tail's least-squares rate and its AR(1)-corrected standard error (detail/tail_rate.hpp).
#include "calibration/detail/tail_rate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace shakedown::calibration::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

/// R(φ) v with R_ij = φ^|i−j| (two first-order recursions, O(n)); for φ = 1 the random
/// walk's limit D v, D_ij = −|i−j|: as φ → 1, R = 11ᵀ + (1 − φ) D + O((1 − φ)²) and the
/// residual maker removes 11ᵀ, so every ratio below is continuous at 1 with D in R's place.
std::vector<double> correlated(const std::vector<double>& v, double phi) {
  const std::size_t n = v.size();
  std::vector<double> out(n, 0.0);
  if (phi >= 1.0) {
    // −Σ_j |i − j| v_j from running sums of v_j and j v_j on either side of i.
    double left0 = 0.0, left1 = 0.0, right0 = 0.0, right1 = 0.0;
    for (std::size_t j = 0; j < n; ++j) right0 += v[j], right1 += static_cast<double>(j) * v[j];
    for (std::size_t i = 0; i < n; ++i) {
      const double di = static_cast<double>(i);
      right0 -= v[i], right1 -= di * v[i];
      out[i] = -((di * left0 - left1) + (right1 - di * right0));
      left0 += v[i], left1 += di * v[i];
    }
    return out;
  }
  double forward = 0.0;
  for (std::size_t i = 0; i < n; ++i) out[i] = forward = v[i] + phi * forward;
  double backward = 0.0;
  for (std::size_t k = n; k-- > 0;) {
    backward = v[k] + phi * backward;
    out[k] += backward - v[k];
  }
  return out;
}

/// (A v)_i = (v_{i−1} + v_{i+1}) / 2: vᵀ A v = Σ v_i v_{i+1}, the lag-1 product.
std::vector<double> lagged(const std::vector<double>& v) {
  const std::size_t n = v.size();
  std::vector<double> out(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    out[i] = 0.5 * ((i > 0 ? v[i - 1] : 0.0) + (i + 1 < n ? v[i + 1] : 0.0));
  return out;
}

/// The expectations, per unit innovation variance, that the AR(1) estimate needs, for OLS
/// residuals e = M u of a line: E[eᵀe] = tr(M R), E[eᵀ A e] = tr(M A M R), and cᵀ R c with
/// c the slope's weights (times Sxx). With H = q1 q1ᵀ + q2 q2ᵀ (q orthonormal on [1, x]),
/// M = I − H and the traces reduce to products with R q_k and A q_k.
struct Moments {
  double residual = 0.0, lag = 0.0, slope = 0.0;
};
Moments moments(const std::array<std::vector<double>, 2>& q, double phi) {
  const double n = static_cast<double>(q[0].size());
  const std::array<std::vector<double>, 2> rq = {correlated(q[0], phi), correlated(q[1], phi)};
  const std::array<std::vector<double>, 2> aq = {lagged(q[0]), lagged(q[1])};
  const double trace_r = phi >= 1.0 ? 0.0 : n;
  const double trace_ar = (n - 1.0) * (phi >= 1.0 ? -1.0 : phi);
  Moments m;
  m.residual = trace_r - dot(q[0], rq[0]) - dot(q[1], rq[1]);
  double har = 0.0, hahr = 0.0;
  for (int k = 0; k < 2; ++k) {
    har += dot(aq[k], rq[k]);
    for (int l = 0; l < 2; ++l) hahr += dot(q[k], aq[l]) * dot(q[l], rq[k]);
  }
  m.lag = trace_ar - 2.0 * har + hahr;
  m.slope = dot(q[1], rq[1]);
  return m;
}

}  // namespace

double least_squares_slope(const std::vector<double>& x, const std::vector<double>& y,
                           std::size_t i0, std::size_t i1) {
  if (i1 < i0 + 2) return 0.0;
  const double n = static_cast<double>(i1 - i0);
  double mx = 0, my = 0;
  for (std::size_t i = i0; i < i1; ++i) mx += x[i], my += y[i];
  mx /= n, my /= n;
  double sxx = 0, sxy = 0;
  for (std::size_t i = i0; i < i1; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
  }
  return sxx > 0 ? sxy / sxx : 0.0;
}

std::size_t tail_length(std::size_t cycles, int tail_cycles) {
  return tail_cycles > 0 ? std::min<std::size_t>(static_cast<std::size_t>(tail_cycles), cycles)
                         : std::max(std::min<std::size_t>(3, cycles), cycles - (2 * cycles) / 3);
}

TailRate tail_rate(const std::vector<double>& x, const std::vector<double>& y, std::size_t i0,
                   std::size_t i1) {
  TailRate out;
  out.points = static_cast<int>(i1 > i0 ? i1 - i0 : 0);
  out.rate = least_squares_slope(x, y, i0, i1);
  if (out.points < 3) {
    out.std_error = out.ols_std_error = kNaN;
    return out;
  }
  const std::size_t n = i1 - i0;
  double mx = 0.0, my = 0.0;
  for (std::size_t i = i0; i < i1; ++i) mx += x[i], my += y[i];
  mx /= static_cast<double>(n), my /= static_cast<double>(n);
  std::array<std::vector<double>, 2> q = {std::vector<double>(n), std::vector<double>(n)};
  std::vector<double> e(n);
  double sxx = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    q[1][k] = x[i0 + k] - mx;
    sxx += q[1][k] * q[1][k];
    e[k] = y[i0 + k] - my - out.rate * q[1][k];
  }
  const double ssr = dot(e, e);
  out.ols_std_error = sxx > 0.0 ? std::sqrt(ssr / (static_cast<double>(n) - 2.0) / sxx) : kNaN;
  if (!(ssr > 0.0) || !(sxx > 0.0)) {  // an exact line (or one x): nothing scatters
    out.std_error = out.ols_std_error;
    return out;
  }
  for (std::size_t k = 0; k < n; ++k) {
    q[0][k] = 1.0 / std::sqrt(static_cast<double>(n));
    q[1][k] /= std::sqrt(sxx);
  }
  double r1 = 0.0;
  for (std::size_t k = 0; k + 1 < n; ++k) r1 += e[k] * e[k + 1];
  r1 /= ssr;
  // E[r_1](φ) rises with φ: bisection between its values at 0 and at the random walk's 1.
  auto expected_r1 = [&](double phi) {
    const Moments m = moments(q, phi);
    return m.lag / m.residual;
  };
  // Below 5 points the lag-1 correlation of a line's residuals carries (almost) nothing of
  // φ: at 3 they are ∝ (1, −2, 1) whatever the noise, at 4 E[r_1] spans −0.5 … −0.44 over
  // all φ, so the estimate would be a coin toss between 0 and 1. Such a tail keeps φ = 0,
  // the ordinary error.
  double phi = 0.0;
  if (n < 5) {
    phi = 0.0;
  } else if (r1 >= expected_r1(1.0)) {
    phi = 1.0;
  } else if (r1 > expected_r1(0.0)) {
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 50; ++it) {
      const double mid = 0.5 * (lo + hi);
      (expected_r1(mid) < r1 ? lo : hi) = mid;
    }
    phi = 0.5 * (lo + hi);
  }
  out.autocorrelation = phi;
  const Moments m = moments(q, phi);
  // σ² = SSR / tr(M R) and Var = σ² qᵀRq / Sxx; near φ = 1 both factors are small together.
  const double variance = phi > 0.0 ? ssr / m.residual * m.slope / sxx : ssr / (n - 2.0) / sxx;
  out.std_error = variance > 0.0 && std::isfinite(variance) ? std::sqrt(variance) : kNaN;
  return out;
}

}  // namespace shakedown::calibration::detail
