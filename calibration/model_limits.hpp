#pragma once
/// @file
/// The fitted model's shakedown limits (plasticity/shakedown.hpp) at the best fit and their
/// spread over parameter vectors drawn from the fit's covariance.

#include <array>
#include <string>
#include <vector>

#include "calibration/fit.hpp"
#include "plasticity/shakedown.hpp"

namespace shakedown::calibration {

/// The fitted model's limits, with their spread under the parameter uncertainty.
struct ModelLimits {
  plasticity::ShakedownLimits best;  ///< at the best-fit parameters
  int samples = 0;                   ///< parameter samples drawn from the covariance
  /// Per transition (elastic, shakedown, ratcheting, collapse, melan_shakedown,
  /// melan_failure): 16th, 50th and 84th percentile of the estimate over the samples.
  std::vector<std::string> names;
  std::vector<std::array<double, 3>> percentiles;
  double seconds = 0.0;
  /// Per transition: the fraction of the evaluated samples whose bracket was inside the
  /// searched range (found()); percentiles of the others use the finite range end.
  std::vector<double> found_fraction;
  int failed = 0;                 ///< samples whose model was invalid or whose search threw
  double p0 = 0.0, period = 0.0;  ///< the DEM path the limits are on
};
/// `samples` parameter vectors are drawn (seeded with spec.seed, std::mt19937) from
/// N(optimum, covariance) in the optimiser's coordinates, clipped to the bounds.
///
/// The optimiser's coordinates are those of fit.hpp: each fitted parameter (in the order of
/// parameter_names(), = fit.identifiability.names) mapped to [0, 1],
/// u = (ln v − ln lower)/(ln upper − ln lower) on a log scale, (v − lower)/(upper − lower) on
/// a linear one. A sample is u* + L z with z ~ N(0, I) and L L^T = covariance (symmetric
/// eigen-decomposition, negative eigenvalues of a near-singular covariance set to 0), each
/// component clipped to [0, 1], mapped back, model_from_parameters(), find_limits(). With
/// samples = 0, or no fitted parameter, every percentile is the best-fit estimate.
/// Percentiles interpolate linearly between order statistics (Hyndman–Fan type 7).
/// This form takes P0 and the period from the fit: the stress σ_1 of the first fitting
/// comparison's model history and the t_end of its first cycle, else from the first file
/// of spec.fit_runs. Throws Error when neither exists, the covariance does not match the
/// fitted parameters, or the best-fit search fails. Samples whose model is invalid or whose
/// search throws are counted in `failed` and left out.
ModelLimits model_limits(const FitSpec& spec, const FitResult& fit, int samples,
                         const plasticity::LimitOptions& options = {});
/// The same on the DEM path with confining stress p0 and period given.
ModelLimits model_limits(const FitSpec& spec, const FitResult& fit, double p0, double period,
                         int samples, const plasticity::LimitOptions& options = {});

}  // namespace shakedown::calibration
