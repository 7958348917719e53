#pragma once
/// @file
/// The cyclic biaxial load of the DEM test (García-Rojo & Herrmann 2005), the one definition
/// both sides use: the DEM's walls apply it (dem/protocols/biaxial.cpp), a run file keeps its
/// parameters in /meta, and the model's DEM path is built from it (plasticity/path.cpp), so
/// the two sides load with the same q(t) to the last bit.
///
///   σ_1 = P0,   σ_2 = P0 + 2 q(t),   p = P0 + q(t),
///   q(t) = (P0 Δσ / 4) (1 − cos 2π (t − t_start) / t0).

#include <cmath>

namespace shakedown {

struct CyclicLoad {
  double p0 = 0.0;         ///< confining stress P0 [stress]
  double amplitude = 0.0;  ///< Δσ: σ_2 swings from P0 to P0 (1 + Δσ) [1]
  double period = 1.0;     ///< t0 [time]
  double t_start = 0.0;    ///< the time of the first cycle's start [time]

  /// The deviatoric stress q(t), computed on its own so that a tiny Δσ is not lost against
  /// P0 (σ_2 − P0 = 2 q exactly as q is).
  [[nodiscard]] double q(double t) const {
    return 0.25 * p0 * amplitude * (1.0 - std::cos(2.0 * M_PI * (t - t_start) / period));
  }
  [[nodiscard]] double sigma1(double /*t*/) const { return p0; }
  [[nodiscard]] double sigma2(double t) const { return p0 + 2.0 * q(t); }
  [[nodiscard]] double p(double t) const { return p0 + q(t); }
  /// q_max − q_min = P0 Δσ / 2.
  [[nodiscard]] double q_range() const { return 0.5 * p0 * amplitude; }
};

}  // namespace shakedown
