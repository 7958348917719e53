#pragma once
/// @file
/// The minimum enclosing ball of a point set (Welzl / Gärtner), the geometric core of
/// Melan's static check (melan.hpp).

#include <Eigen/Dense>

namespace shakedown::plasticity {

// ---------------------------------------------------------------------------------------
// Minimum enclosing ball
// ---------------------------------------------------------------------------------------

/// The smallest closed ball containing a point set in R^d.
struct Ball {
  Eigen::VectorXd centre;  ///< centre, d components (same units as the points)
  double radius = 0.0;     ///< radius (≥ 0)
  int support = 0;         ///< number of points on the boundary that define it (1 … d+1)
};

/// The minimum enclosing ball of the columns of `points` (d × N, d ≥ 1, N ≥ 1, finite),
/// by Welzl's algorithm in Gärtner's move-to-front form: exact up to rounding (relative
/// ~1e-14 for well-spread points), expected O(N) for fixed d, recursion depth ≤ d + 1.
/// In 1D the answer is the interval [min, max]: centre (min + max)/2, radius (max − min)/2.
/// Throws Error if `points` is empty or holds a non-finite value.
Ball minimum_enclosing_ball(const Eigen::MatrixXd& points);

}  // namespace shakedown::plasticity
