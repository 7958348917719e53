#pragma once
/// @file
/// The post-compaction law of a DEM run's permanent strain, γ_N = a arctan(b N + c) + d,
/// fitted by least squares (NLopt).

#include <string>
#include <vector>

namespace shakedown::calibration {

/// The arctan law of the post-compaction phase, γ_N = a arctan(b N + c) + d.
struct ArctanFit {
  bool fitted = false;
  double a = 0, b = 0, c = 0, d = 0;
  double rms = 0.0;           ///< RMS residual [1]
  int first = 0, last = 0;    ///< cycles fitted
  double rms_relative = 0.0;  ///< rms / (γ_last − γ_first) over the window
  std::string note;           ///< why no fit was made, or "" when fitted
};

/// Least-squares fit of γ_N = a arctan(b N + c) + d to `gamma` at cycles `cycle` (equal
/// sizes, at least 4 points): variable projection on a grid of (b, b N_first + c) — b from
/// 0.1 to 100 per window length, b N_first + c ∈ [−10, 10] — with a, d solved linearly,
/// then a local least-squares polish of all four (NLopt LN_BOBYQA on the sum of squares,
/// tolerances 1e-15 relative) from the three best grid points (in cycles and strains scaled
/// to the window). b > 0 by convention (the law is odd in (a, b, c)).
ArctanFit fit_arctan_law(const std::vector<double>& cycle, const std::vector<double>& gamma);

}  // namespace shakedown::calibration
