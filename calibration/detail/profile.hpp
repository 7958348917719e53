#pragma once
/// @file
/// Uncertainty of a scalar derived from the fitted parameters (e.g. a shakedown limit of the
/// fitted model) from the profile of the misfit: the range of f(θ) over the parameter
/// vectors θ whose misfit is within a χ² tolerance of the best,
///
///   { θ in the bounds : misfit(θ) ≤ T },   T = misfit_best · (1 + Δχ² / (m − p)),
///
/// m residuals, p fitted parameters, Δχ² the χ² quantile of one degree of freedom at the
/// confidence `level` (1 at 68.27 %, 3.84 at 95 %). Why that T: with the noise variance
/// estimated from the fit, σ̂² = S_best / (m − p) (S = Σ e² = m · misfit), the profile
/// likelihood region of one scalar is S ≤ S_best + Δχ² σ̂². For a model linear in θ it is
/// exactly f(θ̂) ± √Δχ² · the standard error of f from σ̂² (JᵀJ)⁻¹ (the covariance of
/// Identifiability); for a nonlinear model it follows the misfit's real shape, one-sided
/// or cut by a bound where that is the case.
///
/// The range is found by minimising and maximising f on the unit cube of the fitted
/// parameters subject to misfit ≤ T, with NLopt's COBYLA (derivative-free, nonlinear
/// inequality constraints) from the best point, which is feasible. The extremes reported
/// are those of the feasible points evaluated (a constraint COBYLA ends slightly outside of
/// is never reported).

#include <functional>
#include <vector>

#include "calibration/fit.hpp"

namespace shakedown::calibration {

struct ProfileInterval {
  double value = 0.0;                      ///< f at the best point
  double lower = 0.0;                      ///< min of f over the region
  double upper = 0.0;                      ///< max of f over the region
  std::vector<double> lower_at, upper_at;  ///< where they are reached (the caller's coordinates)
  double threshold = 0.0;                  ///< T, the misfit bound
  double delta_chi2 = 0.0;                 ///< Δχ²
  int evaluations = 0;                     ///< misfit evaluations over both searches
};

/// The generic search on the unit cube [0, 1]^d: the range of `f` over {x : misfit(x) ≤
/// threshold}, both searches from `x_best` (misfit(x_best) ≤ threshold), each stopped by
/// `max_evaluations` or a relative x tolerance of 1e-6. Coordinates in and out are unit
/// coordinates. `initial_step`: COBYLA's first step per coordinate (empty: 0.05 each);
/// of the order of the region's extent, or the search may not find its inside.
ProfileInterval profile_range(const std::function<double(const std::vector<double>&)>& misfit,
                              const std::function<double(const std::vector<double>&)>& f,
                              const std::vector<double>& x_best, double threshold,
                              int max_evaluations = 400,
                              const std::vector<double>& initial_step = {});

/// Δχ² of one degree of freedom at `level` in (0, 1): z² with erf(z/√2) = level.
double chi2_quantile_1(double level);

/// The profile interval of f(parameters) (all parameter_names(), physical) for `result`, a fit
/// of `spec` to `fit_runs` (as fit_model was given them), at confidence `level`. lower_at and
/// upper_at are full physical parameter vectors. The first steps are 0.3 × the marginal
/// standard deviations of result.identifiability's covariance (unit coordinates, in
/// [1e-6, 0.05]), 0.01 without one. Throws Error if the result has no feasible
/// best point or no residual is left over (m ≤ p).
ProfileInterval profile_interval(const FitSpec& spec, const std::vector<DemRun>& fit_runs,
                                 const FitResult& result,
                                 const std::function<double(const std::vector<double>&)>& f,
                                 double level = 0.6827, int max_evaluations = 400);

}  // namespace shakedown::calibration
