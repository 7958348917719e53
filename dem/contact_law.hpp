#pragma once
/// @file
/// Geometry and force laws of two overlapping disks (docs/physics.md §2.1). Header-only so the
/// hot loop inlines them.
///
/// Disks of radii a, b whose centres are a distance s apart overlap when s < a + b.
/// Overlap length δ = a + b − s. Forces are per unit thickness; compression (repulsion)
/// is positive.

#include <algorithm>
#include <cmath>

#include "dem/simd.hpp"

namespace shakedown::dem {

namespace detail {
/// Taylor coefficients of g(y) = (asin x − x √(1 − x²)) / x³ in y = x²:
/// g = Σ 2 c_k y^k / (2k + 3), c_k = C(2k, k) / 4^k. 16 terms give round-off accuracy
/// for x ≤ 1/4 (the next term is below 1e-18 relative).
struct SegmentSeries {
  double coefficient[16];
  constexpr SegmentSeries() : coefficient{} {
    double c = 1.0;
    for (int k = 0; k < 16; ++k) {
      coefficient[k] = 2.0 * c / (2.0 * k + 3.0);
      c *= (2.0 * k + 1.0) / (2.0 * k + 2.0);
    }
  }
};
inline constexpr SegmentSeries kSegmentSeries{};

/// (asin x − x √(1 − x²)) / x³ for y = x² ≤ 1/16, by Estrin's scheme: the same sum as
/// Horner's rule but a dependency chain of depth 4 instead of 16, which the contact loop
/// notices (it waits on this chain). Generic in T, like segment_series_short.
template <class T>
[[gnu::always_inline]] inline T segment_series(T y) {
  const double* c = kSegmentSeries.coefficient;
  const T y2 = y * y, y4 = y2 * y2, y8 = y4 * y4;
  const T q0 = c[0] + c[1] * y, q1 = c[2] + c[3] * y, q2 = c[4] + c[5] * y, q3 = c[6] + c[7] * y,
          q4 = c[8] + c[9] * y, q5 = c[10] + c[11] * y, q6 = c[12] + c[13] * y,
          q7 = c[14] + c[15] * y;
  const T r0 = q0 + q1 * y2, r1 = q2 + q3 * y2, r2 = q4 + q5 * y2, r3 = q6 + q7 * y2;
  return (r0 + r1 * y4) + (r2 + r3 * y4) * y8;
}

/// The first 8 terms, for y ≤ 1/256 (x ≤ 1/16): the 9th is below 1e-19 relative there, so
/// this equals the 16-term sum to round-off at half the cost. Overlaps below about 2e-3 of a
/// radius (y ≈ 2δ/r) are in this range; in the shipped scenes most contacts are not (counted
/// in docs/dem.md, "The pair kernel"). Generic in T (a double or a simd::Vd of four pairs):
/// the step's pair kernel evaluates it four lanes at a time.
template <class T>
[[gnu::always_inline]] inline T segment_series_short(T y) {
  const double* c = kSegmentSeries.coefficient;
  const T y2 = y * y, y4 = y2 * y2;
  const T q0 = c[0] + c[1] * y, q1 = c[2] + c[3] * y, q2 = c[4] + c[5] * y, q3 = c[6] + c[7] * y;
  return (q0 + q1 * y2) + (q2 + q3 * y2) * y4;
}
}  // namespace detail

/// The half-chord of the lens of disks of radii a, b at centre distance s, and which series
/// gives its area (docs/physics.md §2.1). The lens is two circular segments; a segment of a
/// disk of radius r is r² (asin x − x √(1 − x²)) = h³ g(h²/r²) / r with x = h/r (h the
/// half-chord), and g is a series in y = x². It applies when neither disk lies inside the
/// other, the chord lies beyond both centres and x ≤ 1/4 on both disks; its first 8 terms
/// suffice for x ≤ 1/16 (y ≤ 1/256).
/// The reciprocals 1/a, 1/b, 1/s are those the caller has (no division). No branch, and
/// generic in T (double, or simd::Vd with lane masks): the step's pair kernel takes four
/// pairs at once, overlap_area one. For s ≥ fl(a + b) the clamped Heron product, and so h,
/// is exactly 0: (a + b − s) comes first, which is exactly ≤ 0 there.
template <class T>
struct LensSeries {
  T h2, h;   ///< half-chord squared, and half-chord
  T ya, yb;  ///< h²/a², h²/b²
  T inv_a, inv_b;
  decltype(T{} < T{}) series, short_series;  ///< the series applies; its 8 terms suffice
};

template <class T>
[[gnu::always_inline]] inline LensSeries<T> lens_series(T a, T b, T s, T inv_a, T inv_b, T inv_s) {
  using simd::max;
  LensSeries<T> l;
  const T small = simd::min(a, b);
  const T heron = max((a + b - s) * (s + a - b) * (s - a + b) * (s + a + b), T{});
  l.h2 = 0.25 * heron * inv_s * inv_s;
  const T s2 = s * s, a2 = a * a, b2 = b * b;
  l.h = simd::sqrt(l.h2);
  l.ya = l.h2 * inv_a * inv_a;
  l.yb = l.h2 * inv_b * inv_b;
  l.inv_a = inv_a;
  l.inv_b = inv_b;
  l.series =
      (s > simd::abs(a - b)) & (l.h2 <= 0.0625 * small * small) & (s2 + a2 > b2) & (s2 + b2 > a2);
  l.short_series = l.series & (max(l.ya, l.yb) <= 1.0 / 256.0);
  return l;
}

/// The area by the series, 8 or 16 terms, where lens_series says it applies.
template <class T>
[[gnu::always_inline]] inline T lens_area_short(const LensSeries<T>& l) {
  return l.h2 * l.h *
         (detail::segment_series_short(l.ya) * l.inv_a +
          detail::segment_series_short(l.yb) * l.inv_b);
}
template <class T>
[[gnu::always_inline]] inline T lens_area_long(const LensSeries<T>& l) {
  return l.h2 * l.h *
         (detail::segment_series(l.ya) * l.inv_a + detail::segment_series(l.yb) * l.inv_b);
}

/// Area of the lens shared by disks of radii a, b at centre distance s [length²].
/// 0 for s ≥ a + b; π min(a,b)² when one disk lies inside the other (s ≤ |a − b|).
/// The series where they apply (lens_series); otherwise the general formula with two acos
/// (docs/physics.md §2.1). Both agree to round-off (tests/test_contact_law.cpp).
/// The same with the reciprocals 1/a, 1/b, 1/s supplied (the hot loop has them), so that
/// the common case needs no division.
inline double overlap_area(double a, double b, double s, double inv_a, double inv_b, double inv_s) {
  const double small = std::min(a, b);
  if (s <= std::abs(a - b)) return M_PI * small * small;
  const LensSeries<double> l = lens_series(a, b, s, inv_a, inv_b, inv_s);
  if (l.short_series) return lens_area_short(l);
  if (l.series) return lens_area_long(l);
  const double heron = std::max((a + b - s) * (s + a - b) * (s - a + b) * (s + a + b), 0.0);
  const double s2 = s * s, a2 = a * a, b2 = b * b;
  const double ca = std::clamp((s2 + a2 - b2) * 0.5 * inv_s * inv_a, -1.0, 1.0);
  const double cb = std::clamp((s2 + b2 - a2) * 0.5 * inv_s * inv_b, -1.0, 1.0);
  return a2 * std::acos(ca) + b2 * std::acos(cb) - 0.5 * std::sqrt(heron);
}

/// Convenience form computing the reciprocals.
inline double overlap_area(double a, double b, double s) {
  return overlap_area(a, b, s, 1.0 / a, 1.0 / b, 1.0 / s);
}

/// The general formula alone (two acos), for tests and reference.
inline double overlap_area_reference(double a, double b, double s) {
  if (s >= a + b) return 0.0;
  const double small = std::min(a, b);
  if (s <= std::abs(a - b)) return M_PI * small * small;
  const double ca = std::clamp((s * s + a * a - b * b) / (2.0 * s * a), -1.0, 1.0);
  const double cb = std::clamp((s * s + b * b - a * a) / (2.0 * s * b), -1.0, 1.0);
  const double heron = (-s + a + b) * (s + a - b) * (s - a + b) * (s + a + b);
  return a * a * std::acos(ca) + b * b * std::acos(cb) - 0.5 * std::sqrt(std::max(heron, 0.0));
}

/// Length of the common chord of the two circles [length]; −dA/ds. 0 when not overlapping.
inline double chord_length(double a, double b, double s) {
  if (s >= a + b || s <= std::abs(a - b)) return 0.0;
  const double heron = (-s + a + b) * (s + a - b) * (s - a + b) * (s + a + b);
  return std::sqrt(std::max(heron, 0.0)) / s;
}

/// Overlap-area normal force f_n = k_n A / (d_a + d_b) = k_n A / (2 (a + b)) [force/thickness].
inline double overlap_area_force(double k_n, double a, double b, double s) {
  return k_n * overlap_area(a, b, s) / (2.0 * (a + b));
}

/// Linear normal force f_n = k_n δ [force/thickness].
inline double linear_force(double k_n, double a, double b, double s) {
  return k_n * std::max(a + b - s, 0.0);
}

/// Elastic energy stored in an overlap-area contact, ∫_s^{a+b} f_n(s') ds'
/// [energy/thickness], by 16-point Gauss–Legendre quadrature in u = √(a + b − s'), which
/// makes the integrand (∝ u⁴ near touching) smooth; relative error below 1e-12 for
/// overlaps up to the blow-up limit (tests/test_contact_law.cpp).
double overlap_area_energy(double k_n, double a, double b, double s);

/// Elastic energy of a linear contact, k_n δ² / 2.
inline double linear_energy(double k_n, double a, double b, double s) {
  const double d = std::max(a + b - s, 0.0);
  return 0.5 * k_n * d * d;
}

/// Upper bound of the normal contact stiffness −df_n/ds over all overlaps allowed
/// before a centre enters the other disk (s ≥ max(a, b)):
/// overlap area: k_n c / (2 (a + b)) ≤ k_n min(a, b) / (a + b); linear: k_n.
inline double max_normal_stiffness(bool overlap_area_law, double k_n, double a, double b) {
  return overlap_area_law ? k_n * std::min(a, b) / (a + b) : k_n;
}

}  // namespace shakedown::dem
