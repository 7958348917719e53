#pragma once
/// @file
/// The rate of a run's tail: the least-squares slope of γ_N against N over the tail cycles,
/// with a standard error that allows for the autocorrelation of the cycles. One definition
/// for the DEM regime classification (dem_regimes.hpp, "rate") and the misfit's measure
/// tail_rate (fit.hpp, "Misfit"). Not part of the public API.
///
/// Why the error is not the ordinary one. The residuals of γ_N about the fitted line are
/// correlated from cycle to cycle: γ_N is a running sum, so a strain that a cycle gains or
/// loses is carried into every later γ_N, and whatever wander the sample does over a few
/// cycles shows as a run of residuals of one sign. The ordinary least-squares error treats
/// them as independent and understates the slope's scatter, by √((1 + φ)/(1 − φ)) for an
/// AR(1) correlation φ (a factor 1.7 at φ = 0.5, 3 at φ = 0.8). Here the residuals are
/// taken as AR(1), u_N = φ u_{N−1} + white noise, with φ ∈ [0, 1] (φ = 1 is the limit of a
/// random walk about the line):
///   - φ solves E[r_1](φ) = r_1, r_1 = Σ e_i e_{i+1} / Σ e_i² of the residuals e, with the
///     expectation that of the residuals of a fitted line (the ratio of the exact expected
///     quadratic forms, E[eᵀAe] / E[eᵀe], e = M u, M the residual maker of [1, N]). The plain
///     r_1 is biased low by ~(2 + 4φ)/n on a short tail (a 14-cycle tail at φ = 0.5 gives
///     r_1 ≈ 0.2); matching its expectation removes that. φ is clipped at 0: a negative
///     correlation never narrows the error below the ordinary one (φ = 0 gives exactly the
///     ordinary least-squares error).
///   - the residual variance σ² = Σ e² / tr(M R(φ)), unbiased under that φ (= Σ e²/(n − 2)
///     at φ = 0);
///   - Var(slope) = σ² cᵀ R(φ) c, c the slope's least-squares weights: the exact variance of
///     the slope under AR(1) residuals, not only its large-n factor (1 + φ)/(1 − φ).
/// Measured over 2000 draws of a line plus AR(1) noise of φ = 0.5 (TailRate tests): the
/// 90 % interval (Student t on n(1 − φ)/(1 + φ) − 2 degrees of freedom) covers the true
/// rate in 90.0 % of the draws over 300 tail cycles, 88 % over 100, 90 % over 34 and 86 %
/// over 14 (the ordinary error: 65–68 %); E[SE²] / Var(slope) is 1.0 from 100 cycles on, 1.4
/// at 34 and 2.1 at 14, where the error is itself rough and errs on the wide side.

#include <cstddef>
#include <vector>

namespace shakedown::calibration::detail {

/// Least-squares slope of y against x over the indices [i0, i1); 0 with fewer than 2 points.
double least_squares_slope(const std::vector<double>& x, const std::vector<double>& y,
                           std::size_t i0, std::size_t i1);

/// How many of a run's `cycles` cycles are its tail: `tail_cycles` (≤ cycles) when > 0,
/// else the last third, at least 3 when the run has them (DemClassifyOptions::tail_cycles).
std::size_t tail_length(std::size_t cycles, int tail_cycles);

/// A tail's rate and its error (see above).
struct TailRate {
  double rate = 0.0;             ///< least-squares slope of y against x [y per unit of x]
  double std_error = 0.0;        ///< its standard error under AR(1) residuals (NaN below 3 points)
  double ols_std_error = 0.0;    ///< the ordinary one, residuals independent (NaN below 3)
  double autocorrelation = 0.0;  ///< φ of the residuals, in [0, 1]
  int points = 0;                ///< i1 − i0
  /// n(1 − φ)/(1 + φ): the independent points the tail is worth for its rate.
  [[nodiscard]] double effective_points() const {
    return points * (1.0 - autocorrelation) / (1.0 + autocorrelation);
  }
};
/// The rate of y against x over the indices [i0, i1), x equally spaced (cycles N).
TailRate tail_rate(const std::vector<double>& x, const std::vector<double>& y, std::size_t i0,
                   std::size_t i1);

}  // namespace shakedown::calibration::detail
