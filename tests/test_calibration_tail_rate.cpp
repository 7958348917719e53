// The tail rate and its standard error (calibration/detail/tail_rate.hpp): closed forms of
// the least-squares slope and its ordinary error, and the coverage of the AR(1)-corrected
// error over many draws of a line plus correlated noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <vector>

#include "calibration/detail/tail_rate.hpp"

using shakedown::calibration::detail::least_squares_slope;
using shakedown::calibration::detail::tail_length;
using shakedown::calibration::detail::tail_rate;
using shakedown::calibration::detail::TailRate;

namespace {

std::vector<double> cycles(int n) {
  std::vector<double> N(static_cast<std::size_t>(n));
  std::iota(N.begin(), N.end(), 1.0);
  return N;
}

/// The two-sided quantile z of the standard normal at probability p (Acklam's rational
/// approximation, relative error below 1.2e-9: far below the coverage's binomial error).
double normal_quantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
}

/// Student's t quantile at p (0.5 < p < 0.975) on `dof` degrees of freedom: the
/// Cornish–Fisher expansion in 1/dof to the fourth term (error below 1e-3 from 3 degrees of
/// freedom on at p = 0.95, where t = 2.353; 1e-5 from 10).
double t_quantile(double p, double dof) {
  const double z = normal_quantile(p), z2 = z * z;
  const double g1 = (z2 + 1.0) * z / 4.0;
  const double g2 = ((5.0 * z2 + 16.0) * z2 + 3.0) * z / 96.0;
  const double g3 = (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) * z / 384.0;
  const double g4 =
      ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) * z / 92160.0;
  return z + g1 / dof + g2 / (dof * dof) + g3 / (dof * dof * dof) + g4 / (dof * dof * dof * dof);
}

/// Draws of γ_N = a + r N + u_N over `n` cycles, u AR(1) with φ and unit innovations
/// (stationary from the first cycle): the share of the 90 % intervals that cover r, the
/// same for the ordinary least-squares error, and E[SE²] / Var(slope) over the draws.
struct Coverage {
  double corrected = 0.0, ordinary = 0.0, variance_ratio = 0.0;
};
Coverage coverage(int n, double phi, int draws, unsigned seed) {
  constexpr double kRate = 1e-3, kOffset = 0.3;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> xi(0.0, 1.0);
  const std::vector<double> N = cycles(n);
  std::vector<double> gamma(N.size());
  int corrected = 0, ordinary = 0;
  double se_squares = 0.0, error_squares = 0.0;
  for (int d = 0; d < draws; ++d) {
    double u = xi(rng) / std::sqrt(1.0 - phi * phi);
    for (std::size_t i = 0; i < N.size(); ++i) {
      if (i > 0) u = phi * u + xi(rng);
      gamma[i] = kOffset + kRate * N[i] + u;
    }
    const TailRate t = tail_rate(N, gamma, 0, N.size());
    const double error = std::abs(t.rate - kRate);
    const double dof = std::max(1.0, t.effective_points() - 2.0);
    if (error <= t_quantile(0.95, dof) * t.std_error) ++corrected;
    if (error <= t_quantile(0.95, n - 2.0) * t.ols_std_error) ++ordinary;
    se_squares += t.std_error * t.std_error;
    error_squares += error * error;
  }
  return {static_cast<double>(corrected) / draws, static_cast<double>(ordinary) / draws,
          se_squares / error_squares};
}

}  // namespace

TEST(TailRate, ALineWithNoiseOrthogonalToItHasItsSlopeAndTheOrdinaryError) {
  // γ_N = a + r N + δ (1, −2, 1, 1, −2, 1, …): the pattern sums to 0 and to 0 against N in
  // every block of three, so the least-squares slope is r exactly and the residuals are the
  // pattern. Its lag-1 autocorrelation is −1/2, below what independent residuals give: φ = 0
  // and the error is the ordinary one, √(Σe² / (n − 2) / Sxx) with Σe² = 2nδ² and
  // Sxx = n(n² − 1)/12: δ √(24 / ((n − 2)(n² − 1))).
  constexpr int n = 30;
  constexpr double a = 2e-3, r = 4e-5, delta = 1e-6;
  const std::vector<double> N = cycles(n);
  std::vector<double> gamma(n);
  for (int i = 0; i < n; ++i) gamma[i] = a + r * N[i] + delta * (i % 3 == 1 ? -2.0 : 1.0);
  const TailRate t = tail_rate(N, gamma, 0, n);
  EXPECT_NEAR(t.rate, r, 1e-12 * r);
  EXPECT_EQ(t.autocorrelation, 0.0);
  const double expected = delta * std::sqrt(24.0 / ((n - 2.0) * (n * n - 1.0)));
  EXPECT_NEAR(t.std_error, expected, 1e-9 * expected);
  EXPECT_EQ(t.std_error, t.ols_std_error);
  EXPECT_EQ(t.points, n);
  EXPECT_DOUBLE_EQ(least_squares_slope(N, gamma, 0, n), t.rate);
  // A sub-range: the indices [i0, i1) only (the pattern's blocks from index 6 on).
  const TailRate tail = tail_rate(N, gamma, 6, n);
  EXPECT_NEAR(tail.rate, r, 1e-12 * r);
  EXPECT_EQ(tail.points, n - 6);
  // An exact line has no scatter: error 0; fewer than 3 points have no error at all.
  std::vector<double> line(n);
  for (int i = 0; i < n; ++i) line[i] = a + r * N[i];
  EXPECT_NEAR(tail_rate(N, line, 0, n).rate, r, 1e-12 * r);
  EXPECT_LT(tail_rate(N, line, 0, n).std_error, 1e-12 * r);
  EXPECT_TRUE(std::isnan(tail_rate(N, line, 0, 2).std_error));
}

TEST(TailRate, TheTailIsTheClassificationsLastThird) {
  EXPECT_EQ(tail_length(40, 0), 14u);   // cycles 27 … 40
  EXPECT_EQ(tail_length(100, 0), 34u);  // cycles 67 … 100
  EXPECT_EQ(tail_length(4, 0), 3u);     // at least 3 when the run has them
  EXPECT_EQ(tail_length(2, 0), 2u);
  EXPECT_EQ(tail_length(100, 10), 10u);  // DemClassifyOptions::tail_cycles
  EXPECT_EQ(tail_length(5, 10), 5u);
}

TEST(TailRate, TheCorrectedErrorCoversTheRateUnderAR1Noise) {
  // 2000 draws of a line plus AR(1) noise, φ = 0.5, over a tail of 300 cycles (a 900-cycle
  // run). The interval rate ± t_0.95 · SE (t on the effective n(1 − φ̂)/(1 + φ̂) − 2 degrees
  // of freedom) covers the true rate in 90 % of the draws to the binomial error
  // √(0.9 · 0.1 / 2000) = 0.0067: within 3 of those. The ordinary error covers ~66 %: its
  // interval is √3 too narrow, (1 + φ)/(1 − φ) = 3 in variance. E[SE²]/Var(slope) is 1 to
  // the spread of 2000 draws of a squared normal, √(2/2000) = 3 %, and of SE² (another few
  // %): within 10 %.
  constexpr int kDraws = 2000;
  const double binomial = std::sqrt(0.9 * 0.1 / kDraws);
  const Coverage c = coverage(300, 0.5, kDraws, 1);
  std::printf("tail 300, phi 0.5: coverage %.4f (ordinary %.4f), E[SE^2]/Var %.3f\n", c.corrected,
              c.ordinary, c.variance_ratio);
  EXPECT_NEAR(c.corrected, 0.9, 3.0 * binomial);
  EXPECT_LT(c.ordinary, 0.75);
  EXPECT_NEAR(c.variance_ratio, 1.0, 0.1);
  // White noise (φ = 0): both errors are right.
  const Coverage white = coverage(300, 0.0, kDraws, 2);
  std::printf("tail 300, phi 0:   coverage %.4f (ordinary %.4f), E[SE^2]/Var %.3f\n",
              white.corrected, white.ordinary, white.variance_ratio);
  EXPECT_NEAR(white.corrected, 0.9, 3.0 * binomial);
  EXPECT_NEAR(white.ordinary, 0.9, 3.0 * binomial);
  // The demo's tails are short (14 cycles at 40, 34 at 100): there the error is itself
  // rough and the coverage falls below 90 % (printed for docs/calibration.md §4, not
  // asserted beyond beating the ordinary error).
  for (int n : {14, 34, 100}) {
    const Coverage s = coverage(n, 0.5, kDraws, 3 + n);
    std::printf("tail %d, phi 0.5: coverage %.4f (ordinary %.4f), E[SE^2]/Var %.3f\n", n,
                s.corrected, s.ordinary, s.variance_ratio);
    EXPECT_GT(s.corrected, s.ordinary + 0.05) << n;
  }
}
