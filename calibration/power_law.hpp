#pragma once
/// @file
/// A power law y = C x^α fitted by least squares in log–log coordinates, and the DEM's
/// scaled dissipation Λ_F against the load amplitude Δσ: above the onset of plastic
/// shakedown the dissipation is frictional and Λ_F grows as a power of Δσ, below it the
/// dissipation is viscous and Λ_F does not depend on Δσ (docs/physics.md §2.5).

#include <cstddef>
#include <string>
#include <vector>

#include "calibration/dem_regimes.hpp"

namespace shakedown::calibration {

/// ln y = ln C + α ln x, fitted by ordinary least squares over the points with x, y finite
/// and > 0.
struct PowerLawFit {
  bool fitted = false;
  double exponent = 0.0;   ///< α [1] (NaN unless fitted)
  double std_error = 0.0;  ///< standard error of α from the residuals (NaN below 3 points)
  double prefactor = 0.0;  ///< C [the unit of y]
  double rms_ln = 0.0;     ///< RMS residual of ln y [1]
  double x_min = 0.0, x_max = 0.0;  ///< the range of x fitted
  int points = 0;                   ///< points fitted
  std::string note;                 ///< why no fit was made, or "" when fitted
};

/// Fits y = C x^α to the points (equal sizes; points with x or y not finite or ≤ 0 are left
/// out). Needs two distinct x; no fit (with a note) otherwise.
PowerLawFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y);

/// Λ_F (a run's mean Λ_N over its tail, DemClassification::lambda) against Δσ above the
/// limit: the runs whose contacts slide (regime plastic shakedown or beyond) at amplitudes at
/// or above the onset of plastic shakedown's bracket (the smallest amplitude whose verdict
/// has sliding contacts), without the runs that collapsed (their tail is the flow of a
/// failing sample, not a load cycle) and those without a finite Λ_F > 0.
struct LambdaPowerLaw {
  PowerLawFit fit;
  double limit = 0.0;  ///< the smallest Δσ fitted from: the bracket's upper end (∞: none)
  std::vector<std::size_t> runs;  ///< the runs fitted, indices into DemLimits::runs
  /// Below the limit (viscous shakedown: nothing slides): the mean Λ_F of those runs, the
  /// plateau Λ keeps while the dissipation is viscous (NaN without such a run).
  double viscous_lambda = 0.0;
  int viscous_runs = 0;
};
LambdaPowerLaw lambda_power_law(const DemLimits& limits);

}  // namespace shakedown::calibration
