// Contact geometry and normal laws of two disks (dem/detail/contact_law.hpp, docs/physics.md §2.1),
// checked against an independent long-double quadrature of the lens and against closed-form limits.
//
// The reference lens area. With disk a centred at the origin and disk b at (s, 0), the two
// circles cross on the line x = x_c = (s² + a² − b²)/(2 s). Left of it the lens is bounded by
// circle b, right of it by circle a, so the lens is two circular segments, of heights
// L_b = x_c − (s − b) = δ (a + s − b)/(2 s) (a segment of disk b) and L_a = a − x_c =
// δ (b + s − a)/(2 s) (of disk a), δ = a + b − s. A segment of height L of a disk of radius r
// has area ∫_0^L 2 √(u (2r − u)) du (width of the lens at depth u), which we integrate by
// tanh–sinh quadrature in long double. Tanh–sinh handles the square-root end-point
// singularities and gives both u and L − u without cancellation, so the reference keeps its
// ~1e-18 relative accuracy down to δ = 1e-12 r, where the acos formula has lost everything.
// No closed form is used: the test is independent of both branches of overlap_area.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "dem/detail/contact_law.hpp"

namespace shakedown::dem {
namespace {

using Real = long double;
constexpr double kEps = std::numeric_limits<double>::epsilon();

/// Nodes of tanh–sinh quadrature on [0, 1] with step `h` in t ∈ [−4.5, 4.5]: u = 1/(1 +
/// e^{−2z}), 1 − u = 1/(1 + e^{2z}), z = (π/2) sinh t, weight (π/4) cosh t sech² z. At |t| = 4.5
/// the weight is below 1e-50 of its peak, so truncating there is exact to long-double
/// precision.
struct TanhSinhRule {
  std::vector<Real> u, v, weight;
  explicit TanhSinhRule(Real h) {
    const Real half_pi = std::numbers::pi_v<Real> / 2;
    const int k_max = static_cast<int>(std::ceil(4.5L / h));
    for (int k = -k_max; k <= k_max; ++k) {
      const Real t = k * h;
      const Real z = half_pi * std::sinh(t);
      const Real sech = 1 / std::cosh(z);
      const Real w = h * sech * sech * half_pi * std::cosh(t) / 2;
      if (w == 0) continue;
      u.push_back(1 / (1 + std::exp(-2 * z)));
      v.push_back(1 / (1 + std::exp(2 * z)));
      weight.push_back(w);
    }
  }
  static const TanhSinhRule& with_step(Real h) {
    static const TanhSinhRule r32(1.0L / 32), r64(1.0L / 64), r128(1.0L / 128);
    return h == 1.0L / 32 ? r32 : h == 1.0L / 64 ? r64 : r128;
  }
};

/// ∫_0^L g(u, L − u) du by tanh–sinh quadrature (h = 1/32, 1/64 or 1/128); g gets both the
/// distance from the left end and from the right end, each without cancellation.
template <class G>
Real tanh_sinh(Real length, G&& g, Real h = 1.0L / 64) {
  const TanhSinhRule& rule = TanhSinhRule::with_step(h);
  Real sum = 0;
  for (std::size_t k = 0; k < rule.u.size(); ++k)
    sum += rule.weight[k] * g(length * rule.u[k], length * rule.v[k]);
  return sum * length;
}

/// Area of a circular segment of height `height` of a disk of radius r, by quadrature of its
/// width 2 √(u (2r − u)) over the depth u.
Real segment_area_quadrature(Real r, Real height, Real h = 1.0L / 64) {
  return tanh_sinh(
      height, [r](Real u, Real) { return 2 * std::sqrt(u * (2 * r - u)); }, h);
}

/// Lens area by quadrature (see the file comment); needs |a − b| < s < a + b.
Real lens_area_quadrature(Real a, Real b, Real s, Real h = 1.0L / 64) {
  const Real delta = a + b - s;
  const Real height_b = delta * (a + s - b) / (2 * s);
  const Real height_a = delta * (b + s - a) / (2 * s);
  return segment_area_quadrature(b, height_b, h) + segment_area_quadrature(a, height_a, h);
}

/// Elastic energy U(s) = ∫_s^{a+b} k A(s')/(2(a + b)) ds' by tanh–sinh over s' of the
/// quadrature lens area (the integrand ∝ (a + b − s')^{3/2} at touching, which tanh–sinh
/// integrates to full precision).
Real energy_quadrature(Real k_n, Real a, Real b, Real s) {
  const Real reach = a + b;
  return tanh_sinh(
      reach - s,
      [&](Real u, Real) {
        // u = a + b − s' (distance from touching)
        return k_n * lens_area_quadrature(a, b, reach - u, 1.0L / 32) / (2 * reach);
      },
      1.0L / 32);
}

struct Pair {
  double a, b;
};

/// Radius pairs: equal, mildly and strongly polydisperse (the paper's 2σ truncation gives
/// ratios up to 1.46/0.54 ≈ 2.7), in both orders, and not of order one.
const std::vector<Pair> kPairs = {{1.0, 1.0},   {1.0, 0.8},  {0.8, 1.0},   {1.46, 0.54},
                                  {0.54, 1.46}, {1.0, 0.25}, {3e-3, 2e-3}, {2.5e4, 1.7e4}};

/// Relative overlaps δ / min(a, b): from a near touch to deep overlaps where the chord lies
/// beyond the centre of the smaller disk (s² < max² − min²: for b/a = 0.25 from δ/b ≈ 1.13,
/// for 1.46/0.54 from 1.19); values with s ≤ |a − b| are skipped.
const std::vector<double> kRelativeOverlaps = {1e-12, 1e-9, 1e-6, 1e-4, 1e-3, 0.01, 0.03, 0.06, 0.1,
                                               0.2,   0.35, 0.5,  0.8,  0.95, 1.2,  1.5,  1.8};

/// Whether overlap_area takes its polynomial branch (its own test, lens_chord, with the
/// reciprocals the convenience form computes).
bool uses_polynomial(double a, double b, double s) {
  if (s <= std::abs(a - b)) return false;
  return lens_chord(a, b, s, 1.0 / a, 1.0 / b, 1.0 / s).fits;
}

/// Bound of the round-off of the two-acos formula relative to A. The cosines
/// c_a = (s² + a² − b²)/(2 s a) carry ~3 eps (s² + a² + b²)/(2 s a) of rounding, which acos
/// amplifies by 1/sin θ_a = a/h (h the half-chord); times a² that is
/// 3 eps a² (s² + a² + b²)/(2 s h), likewise for b. Plus a few eps of each term a² θ_a.
/// The 1/h makes this formula ill-conditioned at small overlaps and near internal tangency
/// (θ → π), and for strongly unequal radii (θ_a = h/a small for the larger disk): 1.7e-12 at
/// a/b = 2.7 just past the polynomial switch.
double acos_formula_error(double a, double b, double s) {
  const double heron = (-s + a + b) * (s + a - b) * (s - a + b) * (s + a + b);
  const double h = 0.5 * std::sqrt(heron) / s;
  const double area = overlap_area(a, b, s);
  const double conditioning = 3 * kEps * (a * a + b * b) * (s * s + a * a + b * b) / (2 * s * h);
  const double terms = 4 * kEps * M_PI * (a * a + b * b);
  return (conditioning + terms) / area;
}

/// Relative accuracy to expect of overlap_area: a few ulps of evaluation; the rounding of
/// a + b (by up to eps (a + b)/2) inside δ = a + b − s, a relative error eps (a + b)/(2δ) in δ
/// and 3/2 of that in A ∝ δ^{3/2}; and on the acos branch the conditioning above.
double overlap_area_tolerance(double a, double b, double s) {
  const double tol = 8 * kEps + 2 * kEps * (a + b) / (a + b - s);
  return uses_polynomial(a, b, s) ? tol : tol + acos_formula_error(a, b, s);
}

/// A power of two near `target`: s ± h and s ± 2h are then exact for |s| ≲ 2^52 h, so a
/// finite difference does not suffer from the rounding of its abscissae.
double exact_step(double target) {
  return std::ldexp(1.0, std::ilogb(target));
}

TEST(OverlapArea, QuadratureReferenceIsConverged) {
  // Halving the tanh–sinh step must not change the reference beyond long-double round-off
  // (~1e-19 times the number of terms); otherwise the reference is not a reference.
  for (const Pair& p : kPairs) {
    for (double rel : {1e-9, 0.01, 0.5, 0.95}) {
      const Real s = p.a + p.b - rel * std::min(p.a, p.b);
      if (s <= std::abs(p.a - p.b)) continue;
      const Real coarse = lens_area_quadrature(p.a, p.b, s, 1.0L / 32);
      const Real fine = lens_area_quadrature(p.a, p.b, s, 1.0L / 128);
      EXPECT_LT(std::abs(coarse - fine) / fine, 1e-17L) << p.a << " " << p.b << " " << rel;
    }
  }
  // And the segment quadrature reproduces π r² / 2 for the half disk (L = r) and π r² for the
  // full disk (L = 2r, square-root singularity at both ends).
  EXPECT_NEAR(static_cast<double>(segment_area_quadrature(1.0L, 1.0L)), M_PI / 2, 2 * kEps);
  EXPECT_NEAR(static_cast<double>(segment_area_quadrature(1.0L, 2.0L)), M_PI, 4 * kEps);
}

TEST(OverlapArea, AgreesWithQuadratureForAllRadiiAndOverlaps) {
  for (const Pair& p : kPairs) {
    for (double rel : kRelativeOverlaps) {
      const double s = p.a + p.b - rel * std::min(p.a, p.b);
      if (s <= std::abs(p.a - p.b)) continue;
      const double exact = static_cast<double>(lens_area_quadrature(p.a, p.b, s));
      const double area = overlap_area(p.a, p.b, s);
      EXPECT_LT(std::abs(area - exact) / exact, overlap_area_tolerance(p.a, p.b, s))
          << "a = " << p.a << ", b = " << p.b << ", δ/min = " << rel;
    }
  }
}

TEST(OverlapArea, DeepOverlapWithTheChordBeyondACentre) {
  // a = 1, b = 0.5, s = 0.6: s² + b² < a², so the chord lies beyond the centre of b and more
  // than half of b is inside a. The polynomial branch must not be taken (it assumes the chord on
  // the near side of both centres); the result must still match the quadrature.
  const double a = 1.0, b = 0.5, s = 0.6;
  ASSERT_LT(s * s + b * b, a * a);
  const double exact = static_cast<double>(lens_area_quadrature(a, b, s));
  ASSERT_FALSE(uses_polynomial(a, b, s));
  EXPECT_NEAR(overlap_area(a, b, s), exact, overlap_area_tolerance(a, b, s) * exact);
  EXPECT_NEAR(overlap_area(b, a, s), exact, overlap_area_tolerance(b, a, s) * exact);
  // More than half of disk b is covered.
  EXPECT_GT(exact, 0.5 * M_PI * b * b);
  EXPECT_LT(exact, M_PI * b * b);
}

TEST(OverlapArea, SmallOverlapAsymptotics) {
  // Leading order: each segment of height L has area (4/3) √(2 r) L^{3/2}; with L_b ≈ δ a/(a + b)
  // and L_a ≈ δ b/(a + b) the two add up to
  //   A ≈ (4/3) √(2 r_eff) δ^{3/2},   r_eff = a b/(a + b).
  // First correction: with √(1 − u/2r) ≈ 1 − u/4r a segment is (4/3)√(2r)L^{3/2}(1 − 3L/20r),
  // and L_b = δ a/(a+b) (1 − δ/2a + δ/(a+b) + O(δ²)), so A/A_0 = 1 + C δ + O(δ²) with
  //   C = [a c_b + b c_a]/(a + b),
  //   c_b = −3/(4a) + 3/(2(a+b)) − 3a/(20 b (a+b)),  c_a = the same with a ↔ b.
  // For a = b = 1, C = −3/40. The test checks C itself, i.e. that (A/A_0 − 1)/δ tends to C:
  // that pins both the leading law and its first correction.
  for (const Pair& p : kPairs) {
    const double a = p.a, b = p.b, r_eff = a * b / (a + b);
    const double c_b = -3.0 / (4 * a) + 3.0 / (2 * (a + b)) - 3.0 * a / (20 * b * (a + b));
    const double c_a = -3.0 / (4 * b) + 3.0 / (2 * (a + b)) - 3.0 * b / (20 * a * (a + b));
    const double coefficient = (a * c_b + b * c_a) / (a + b);
    for (double rel : {1e-3, 1e-4}) {
      const double delta = rel * std::min(a, b);
      // Evaluate at s = (a + b) − δ formed in long double so that δ is exact.
      const Real s = static_cast<Real>(a) + b - delta;
      const double area = static_cast<double>(lens_area_quadrature(a, b, s));
      const double leading = 4.0 / 3.0 * std::sqrt(2.0 * r_eff) * std::pow(delta, 1.5);
      const double measured = (area / leading - 1.0) / delta;
      // The remainder is O(δ) relative to C δ: |measured − C| = C' δ with C' = O(1/min²). The
      // δ² coefficient is a sum of products of the kind in C (3/20 · 3/4, ...); measured
      // C' min² between −0.003 (a = b) and −0.015 (a/b = 4), the same at both δ (so the law
      // and C are right); asserted |C'| min² ≤ 0.1.
      EXPECT_NEAR(measured, coefficient, 0.1 * delta / (std::min(a, b) * std::min(a, b)))
          << "a = " << a << ", b = " << b << ", δ = " << delta;
    }
    if (a == 1.0 && b == 1.0) {
      EXPECT_DOUBLE_EQ(coefficient, -3.0 / 40.0);
    }
    // And overlap_area itself follows the leading law at a tiny overlap (relative 1e-8, where
    // the correction C δ is ~1e-9 and the rounding of a + b contributes ≲ 3e-8).
    const double delta = 1e-8 * std::min(a, b);
    const double s = a + b - delta;
    const double actual_delta = static_cast<double>(static_cast<Real>(a) + b - s);
    const double leading = 4.0 / 3.0 * std::sqrt(2.0 * r_eff) * std::pow(actual_delta, 1.5);
    EXPECT_NEAR(overlap_area(a, b, s) / leading, 1.0, 1e-7) << "a = " << a << ", b = " << b;
  }
}

TEST(OverlapArea, TouchingAndSeparated) {
  // A pair whose radius sum is rounded down: (−s + a + b) at s = fl(a + b) would be its
  // rounding error (> 0) and the area 4e-24 instead of 0; written (a + b − s) it is 0.
  EXPECT_EQ(
      overlap_area(1.2637746189766141, 0.7550690257394217, 1.2637746189766141 + 0.7550690257394217),
      0.0);
  for (const Pair& p : kPairs) {
    const double reach = p.a + p.b;
    EXPECT_EQ(overlap_area(p.a, p.b, reach), 0.0);
    EXPECT_EQ(overlap_area(p.a, p.b, reach * (1 + 1e-12)), 0.0);
    EXPECT_EQ(overlap_area(p.a, p.b, 10 * reach), 0.0);
    EXPECT_EQ(overlap_area_reference(p.a, p.b, reach), 0.0);
    EXPECT_EQ(chord_length(p.a, p.b, reach), 0.0);
    EXPECT_EQ(overlap_area_force(1.0, p.a, p.b, reach), 0.0);
    EXPECT_EQ(overlap_area_energy(1.0, p.a, p.b, reach), 0.0);
    // One ulp inside the reach the area is positive, tiny and continuous with zero.
    const double inside = std::nextafter(reach, 0.0);
    const double area = overlap_area(p.a, p.b, inside);
    EXPECT_GE(area, 0.0);
    EXPECT_LT(area, 1e-20 * reach * reach);
  }
}

TEST(OverlapArea, FullOverlapIsTheSmallerDisk) {
  for (const Pair& p : kPairs) {
    const double small = std::min(p.a, p.b), gap = std::abs(p.a - p.b);
    const double full = M_PI * small * small;
    EXPECT_DOUBLE_EQ(overlap_area(p.a, p.b, gap), full);
    EXPECT_DOUBLE_EQ(overlap_area(p.a, p.b, 0.5 * gap), full);
    EXPECT_DOUBLE_EQ(overlap_area_reference(p.a, p.b, 0.5 * gap), full);
    EXPECT_EQ(chord_length(p.a, p.b, 0.5 * gap), 0.0);
    if (gap == 0.0) continue;
    // Continuity at internal tangency: just outside s = |a − b| the part of the small disk
    // that pokes out is a lens of δ' = s − |a − b| ~ 1e-6 · small, of area ∝ δ'^{3/2} ~ 1e-9
    // relative; then the area approaches π min² from below.
    const double s = gap + 1e-6 * small;
    const double area = overlap_area(p.a, p.b, s);
    EXPECT_LT(area, full);
    EXPECT_NEAR(area / full, 1.0, 1e-7);
    const double exact = static_cast<double>(lens_area_quadrature(p.a, p.b, s));
    EXPECT_NEAR(area, exact, overlap_area_tolerance(p.a, p.b, s) * exact);
  }
}

/// s at which the half-chord equals min(a, b)/√8: the polynomial/acos switch inside
/// overlap_area.
double switch_distance(double a, double b) {
  const double target = std::min(a, b) / std::sqrt(8.0);
  // h(s) decreases monotonically from s = √|a² − b²| (h = min) to s = a + b (h = 0).
  double lo = std::sqrt(std::abs(a * a - b * b)), hi = a + b;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    const double heron = (-mid + a + b) * (mid + a - b) * (mid - a + b) * (mid + a + b);
    const double h = 0.5 * std::sqrt(heron) / mid;
    (h > target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(OverlapArea, ContinuousAcrossThePolynomialSwitch) {
  for (const Pair& p : kPairs) {
    const double s_switch = switch_distance(p.a, p.b);
    const double scale = p.a + p.b;
    // Walk across the switch in steps of 64 ulps on both sides: every value agrees with the
    // quadrature (polynomial side: a few ulps; acos side: within its conditioning, see
    // acos_formula_error) and with the general formula, so there is no jump at the switch.
    int polynomial_side = 0, acos_side = 0;
    for (int k = -16; k <= 16; ++k) {
      const double s = s_switch + k * 64 * kEps * scale;
      const double exact = static_cast<double>(lens_area_quadrature(p.a, p.b, s));
      const double area = overlap_area(p.a, p.b, s);
      const double reference = overlap_area_reference(p.a, p.b, s);
      (uses_polynomial(p.a, p.b, s) ? polynomial_side : acos_side)++;
      EXPECT_LT(std::abs(area - exact) / exact, overlap_area_tolerance(p.a, p.b, s))
          << "a = " << p.a << ", k = " << k;
      EXPECT_LT(std::abs(area - reference) / exact,
                overlap_area_tolerance(p.a, p.b, s) + acos_formula_error(p.a, p.b, s))
          << "a = " << p.a << ", k = " << k;
    }
    EXPECT_GT(polynomial_side, 0);  // the walk really crosses the switch
    EXPECT_GT(acos_side, 0);
    // The two values straddling the switch differ by the area change c · Δs (c the chord)
    // plus at most the acos branch's round-off: no step at the switch.
    const double below = std::nextafter(s_switch, 0.0), above = std::nextafter(s_switch, 1e300);
    const double jump = overlap_area(p.a, p.b, below) - overlap_area(p.a, p.b, above);
    const double expected = chord_length(p.a, p.b, s_switch) * (above - below);
    const double area = overlap_area(p.a, p.b, s_switch);
    // (Which of the two is on which side depends on the rounding of h²: the acos branch's
    // error is allowed for both.)
    EXPECT_NEAR(
        jump, expected,
        (overlap_area_tolerance(p.a, p.b, below) + acos_formula_error(p.a, p.b, below)) * area)
        << "a = " << p.a << ", b = " << p.b;
  }
}

TEST(OverlapArea, ReferenceFormulaAgreesWhereItIsAccurate) {
  // The general formula cancels catastrophically at small overlaps (relative error ~ eps r/h,
  // see acos_formula_error), so compare only from δ = 0.03 min on, where that is ≲ 1e-12.
  for (const Pair& p : kPairs) {
    for (double rel : {0.03, 0.06, 0.1, 0.2, 0.35, 0.5, 0.8, 0.95}) {
      const double s = p.a + p.b - rel * std::min(p.a, p.b);
      if (s <= std::abs(p.a - p.b)) continue;
      const double area = overlap_area(p.a, p.b, s);
      EXPECT_NEAR(overlap_area_reference(p.a, p.b, s), area,
                  (overlap_area_tolerance(p.a, p.b, s) + acos_formula_error(p.a, p.b, s)) * area)
          << "a = " << p.a << ", b = " << p.b << ", δ/min = " << rel;
    }
  }
}

TEST(OverlapArea, ReciprocalFormIsTheSameFunction) {
  for (const Pair& p : kPairs) {
    for (double rel : kRelativeOverlaps) {
      const double s = p.a + p.b - rel * std::min(p.a, p.b);
      EXPECT_EQ(overlap_area(p.a, p.b, s, 1 / p.a, 1 / p.b, 1 / s), overlap_area(p.a, p.b, s));
    }
  }
}

TEST(ChordLength, IsMinusTheDerivativeOfTheArea) {
  // Fourth-order central difference −[A(s+2h) − 8A(s+h) + 8A(s−h) − A(s−2h)]/(12h) with
  // h = 1e-3 δ: truncation error ~ h⁴ A⁽⁵⁾/30 ~ (h/δ)⁴ c = 1e-12 c (A ∝ δ^{3/2}, each derivative
  // brings 1/δ); asserted 1e-9 c. Plus the round-off of the four values, which is not smooth
  // in s (the acos branch: acos_formula_error, up to ~1e-13 A) and is amplified by
  // (1 + 8 + 8 + 1)/(12 h): for a/b = 4 at δ = 0.06 b that alone is ~1e-8 c.
  for (const Pair& p : kPairs) {
    for (double rel : {1e-6, 1e-4, 1e-3, 0.01, 0.06, 0.1, 0.3, 0.6, 0.9}) {
      const double delta = rel * std::min(p.a, p.b);
      const double s = p.a + p.b - delta;
      if (s <= std::abs(p.a - p.b)) continue;
      const double h = exact_step(1e-3 * delta);
      const double derivative =
          (overlap_area(p.a, p.b, s + 2 * h) - 8 * overlap_area(p.a, p.b, s + h) +
           8 * overlap_area(p.a, p.b, s - h) - overlap_area(p.a, p.b, s - 2 * h)) /
          (12 * h);
      const double chord = chord_length(p.a, p.b, s);
      const double noise =
          1.5 * overlap_area(p.a, p.b, s) * overlap_area_tolerance(p.a, p.b, s) / h;
      EXPECT_NEAR(derivative, chord, 1e-9 * chord + noise)
          << "a = " << p.a << ", b = " << p.b << ", δ/min = " << rel;
    }
  }
}

TEST(ChordLength, ClosedFormGeometry) {
  // Equal disks: half-chord h = √(r² − (s/2)²). Chord through the centre of the smaller disk
  // (s² = a² − b²): c = 2b, the largest chord.
  EXPECT_NEAR(chord_length(1.0, 1.0, 1.2), 2 * std::sqrt(1.0 - 0.36), 4 * kEps);
  const double a = 1.0, b = 0.5, s = std::sqrt(a * a - b * b);
  EXPECT_NEAR(chord_length(a, b, s), 2 * b, 8 * kEps);
}

TEST(NormalStiffness, BoundHoldsOverTheAllowedOverlaps) {
  // k_n c / (2 (a + b)) ≤ k_n min(a, b)/(a + b) for s ≥ max(a, b), because a chord of the
  // smaller disk is at most its diameter; linear law: exactly k_n.
  const double k_n = 2.0;
  for (const Pair& p : kPairs) {
    const double bound = max_normal_stiffness(true, k_n, p.a, p.b);
    EXPECT_DOUBLE_EQ(bound, k_n * std::min(p.a, p.b) / (p.a + p.b));
    EXPECT_EQ(max_normal_stiffness(false, k_n, p.a, p.b), k_n);
    double largest = 0.0;
    const double s_min = std::max(p.a, p.b), s_max = p.a + p.b;
    for (int k = 0; k <= 1000; ++k) {
      const double s = s_min + (s_max - s_min) * k / 1000.0;
      largest = std::max(largest, k_n * chord_length(p.a, p.b, s) / (2 * (p.a + p.b)));
    }
    EXPECT_LE(largest, bound * (1 + 4 * kEps));
    // For equal disks the bound is reached at s = max(a, b) (chord 2 · (√3/2) r): not tight by
    // more than a factor 1/0.866.
    if (p.a == p.b) {
      EXPECT_NEAR(largest / bound, std::sqrt(3.0) / 2, 1e-12);
    }
  }
}

/// Σ_i w_i t_i^{3/2} t_i^k over a rule's nodes (and its Radau node t = 1), in long double.
template <std::size_t N>
Real rule_moment(const detail::EnergyRule<N>& rule, int k) {
  Real sum = rule.end;
  for (std::size_t i = 0; i < N; ++i) {
    const Real t = rule.node[i];
    sum += static_cast<Real>(rule.weight[i]) * std::pow(t, 1.5L) * std::pow(t, k);
  }
  return sum;
}

/// The Jacobi polynomial P_n^{(α,β)}(x) on [−1, 1] (weight (1 − x)^α (1 + x)^β) by its
/// three-term recurrence, in long double.
Real jacobi(int n, Real alpha, Real beta, Real x) {
  Real previous = 1, current = (alpha + 1) + (alpha + beta + 2) * (x - 1) / 2;
  if (n == 0) return previous;
  for (int k = 2; k <= n; ++k) {
    const Real c = 2 * k + alpha + beta;
    const Real next = ((c - 1) * ((alpha * alpha - beta * beta) + c * (c - 2) * x) * current -
                       2 * (k + alpha - 1) * (k + beta - 1) * c * previous) /
                      (2 * k * (k + alpha + beta) * (c - 2));
    previous = current;
    current = next;
  }
  return current;
}
/// Its derivative, (n + α + β + 1)/2 P_{n−1}^{(α+1, β+1)}.
Real jacobi_derivative(int n, Real alpha, Real beta, Real x) {
  return n == 0 ? 0 : (n + alpha + beta + 1) / 2 * jacobi(n - 1, alpha + 1, beta + 1, x);
}
/// The zero of P_n^{(α,β)} next to t_guess, as t = (1 + x)/2 ∈ [0, 1], by Newton's method.
Real jacobi_zero(int n, Real alpha, Real beta, Real t_guess) {
  Real x = 2 * t_guess - 1;
  for (int k = 0; k < 20; ++k)
    x -= jacobi(n, alpha, beta, x) / jacobi_derivative(n, alpha, beta, x);
  return (1 + x) / 2;
}

TEST(OverlapAreaEnergy, RulesAreTheGaussAndRadauRulesOfTheirWeight) {
  // Computed independently of the tables' generator: the N Gauss nodes of the weight t^{3/2}
  // on [0, 1] are the zeros of the Jacobi polynomial P_N^{(0, 3/2)} (x = 2t − 1), with
  // weights 1 / ((1 − x²) P_N'(x)²) (the Gauss–Jacobi formula mapped to [0, 1]); the free
  // nodes of the Radau rule with t = 1 fixed are the zeros of P_{N}^{(1, 3/2)}. Newton in long
  // double from each table entry converges to the zero next to it, so a wrong digit anywhere
  // in a node or a Gauss weight moves it by more than the one ulp of rounding allowed here.
  const Real beta = 1.5L;
  auto ulps = [](Real exact, double table) {
    const double rounded = static_cast<double>(exact);
    return std::abs(static_cast<double>((static_cast<Real>(table) - exact) /
                                        (std::nextafter(rounded, 2 * rounded) - rounded)));
  };
  const auto& gauss = detail::kEnergyGauss;
  const int n = static_cast<int>(gauss.node.size());
  for (int i = 0; i < n; ++i) {
    const Real t = jacobi_zero(n, 0, beta, gauss.node[i]);
    EXPECT_LE(ulps(t, gauss.node[i]), 1.0) << "Gauss node " << i;
    const Real x = 2 * t - 1, d = jacobi_derivative(n, 0, beta, x);
    const Real w = 1 / ((1 - x * x) * d * d);
    EXPECT_LE(ulps(w / std::pow(t, 1.5L), gauss.weight[i]), 2.0) << "Gauss weight " << i;
  }
  const auto& radau = detail::kEnergyRadau;
  const int m = static_cast<int>(radau.node.size());
  for (int i = 0; i < m; ++i)
    EXPECT_LE(ulps(jacobi_zero(m, 1, beta, radau.node[i]), radau.node[i]), 1.0)
        << "Radau node " << i;
}

TEST(OverlapAreaEnergy, RulesIntegrateTheirMomentsExactly) {
  // A rule for the weight t^{3/2} on [0, 1] integrates t^{3/2} t^k exactly up to its degree:
  // ∫_0^1 t^{k + 3/2} dt = 2/(2k + 5); below 2N for N Gauss nodes, below 2N + 1 for N free
  // nodes and the Radau node t = 1. The tables hold each node and weight rounded to double
  // (half an ulp each); a node's error enters t^{k + 3/2} k + 3/2 times, so the moment is
  // asserted to (k + 3) eps relative. That checks the Radau weights (the test above checks
  // the nodes and the Gauss weights entry by entry) to about the 14th digit, and the next
  // moment, which the rule does not integrate, misses by far more (2e-4 for the Radau rule,
  // 9e-10 for eight Gauss nodes).
  auto check = [](const auto& rule, int degree, const char* what) {
    for (int k = 0; k <= degree + 1; ++k) {
      const Real exact = 2.0L / (2 * k + 5);
      const double relative = static_cast<double>(rule_moment(rule, k) / exact) - 1.0;
      if (k <= degree) {
        EXPECT_NEAR(relative, 0.0, (k + 3) * kEps) << what << ", k = " << k;
      } else {
        EXPECT_GT(std::abs(relative), 1e3 * (k + 3) * kEps) << what << ", k = " << k;
      }
    }
  };
  check(detail::kEnergyRadau, 6, "Radau, three free nodes");
  check(detail::kEnergyGauss, 15, "eight Gauss nodes");
}

TEST(OverlapAreaEnergy, AgreesWithTheQuadratureOfTheForce) {
  // The library claims a relative error below 1e-12 up to the blow-up limit s = max(a, b);
  // the long-double reference is accurate to ~1e-18. The rules' own error is far below
  // round-off (docs/dem.md, "Stored energy"): what is left is the rounding of δ and of the
  // areas at the nodes, up to a few hundred eps where the general lens formula cancels
  // (δ ~ 0.1 min(a, b) with disparate radii).
  const double k_n = 3.0;
  for (const Pair& p : kPairs) {
    for (double rel : {1e-6, 1e-3, 0.01, 0.1, 0.3, 0.6, 0.9, 1.0}) {
      const double s = std::max(p.a + p.b - rel * std::min(p.a, p.b), std::max(p.a, p.b));
      const double energy = overlap_area_energy(k_n, p.a, p.b, s);
      const double exact = static_cast<double>(energy_quadrature(k_n, p.a, p.b, s));
      // Plus the rounding of δ = a + b − s in double (U ∝ δ^{5/2}).
      const double tol = 1e-12 + 3 * kEps * (p.a + p.b) / (p.a + p.b - s);
      EXPECT_LT(std::abs(energy - exact) / exact, tol)
          << "a = " << p.a << ", b = " << p.b << ", δ/min = " << rel;
    }
  }
}

TEST(OverlapAreaEnergy, ManyContactsAtOnceHaveTheBitsOfOneAtATime) {
  // overlap_area_energies takes a vector of contacts at a time, each lane with the
  // operations of overlap_area_energy: the same bits, with and without fused multiply–adds,
  // for every count (full and short groups) and for open contacts (energy 0).
  struct Restore {
    bool fused = fused_polynomial();
    ~Restore() { use_fused_polynomial(fused); }
  } restore;
  std::vector<double> a, b, s;
  for (const Pair& p : kPairs) {
    for (double rel : {-0.1, 0.0, 1e-6, 1e-3, 0.1, 0.6, 1.0}) {
      a.push_back(p.a);
      b.push_back(p.b);
      s.push_back(std::max(p.a + p.b - rel * std::min(p.a, p.b), std::max(p.a, p.b)));
    }
  }
  const double k_n = 3.0;
  for (const bool fused : {true, false}) {
    use_fused_polynomial(fused);
    for (std::size_t count :
         {std::size_t{1}, std::size_t{3}, std::size_t{4}, std::size_t{9}, a.size()}) {
      std::vector<double> energy(count, -1.0);
      overlap_area_energies(k_n, a.data(), b.data(), s.data(), energy.data(), count);
      for (std::size_t c = 0; c < count; ++c)
        EXPECT_EQ(energy[c], overlap_area_energy(k_n, a[c], b[c], s[c]))
            << "fused " << fused << ", contact " << c << " of " << count;
    }
  }
}

TEST(OverlapAreaEnergy, DerivativeIsMinusTheForce) {
  // dU/ds = −f_n. Fourth-order central difference with h = 1e-3 δ: truncation (h/δ)⁴ ~ 1e-12
  // relative; the rules' own error (below 5e-16 relative, smooth in s but for a step of that
  // size where the rule changes at δ = 0.1 min(a, b), which the difference turns into
  // < 1e-13 f) differentiates to the same order; asserted 1e-9 f. Plus round-off that is not smooth
  // in s: the nodes s' = (a + b) − δ t are rounded by eps (a + b), a relative error (5/2) eps (a +
  // b)/δ in U ∝ δ^{5/2}, amplified by (1 + 8 + 8 + 1)/(12 h) (≈ 2e-9 f for a/b = 4 at δ = 1e-4 b).
  const double k_n = 1.0;
  for (const Pair& p : kPairs) {
    for (double rel : {1e-4, 1e-3, 0.01, 0.1, 0.3, 0.6, 0.9}) {
      const double delta = rel * std::min(p.a, p.b);
      const double s = p.a + p.b - delta;
      if (s - 2e-3 * delta < std::max(p.a, p.b)) continue;
      const double h = exact_step(1e-3 * delta);
      auto u = [&](double x) { return overlap_area_energy(k_n, p.a, p.b, x); };
      const double derivative =
          (u(s + 2 * h) - 8 * u(s + h) + 8 * u(s - h) - u(s - 2 * h)) / (12 * h);
      const double force = overlap_area_force(k_n, p.a, p.b, s);
      const double noise = 1.5 * u(s) * 3 * kEps * (p.a + p.b) / delta / h;
      EXPECT_NEAR(derivative, force, 1e-9 * force + noise)
          << "a = " << p.a << ", b = " << p.b << ", δ/min = " << rel;
    }
  }
}

TEST(OverlapAreaForce, IsTheAreaOverTheDiameterSum) {
  // f_n = k_n A / (d_a + d_b), docs/physics.md §2.1.
  const double k_n = 2e6, a = 1.2, b = 0.7, s = 1.85;
  EXPECT_DOUBLE_EQ(overlap_area_force(k_n, a, b, s), k_n * overlap_area(a, b, s) / (2 * a + 2 * b));
}

TEST(LinearLaw, ForceAndEnergy) {
  const double k_n = 5.0, a = 1.0, b = 0.6;
  for (double delta : {1e-9, 1e-3, 0.1, 0.5}) {
    const double s = a + b - delta;
    const double actual = (a + b) - s;  // δ as the double arithmetic sees it
    EXPECT_DOUBLE_EQ(linear_force(k_n, a, b, s), k_n * actual);
    EXPECT_DOUBLE_EQ(linear_energy(k_n, a, b, s), 0.5 * k_n * actual * actual);
    // U is quadratic, so the central difference is exact up to round-off eps U/h.
    const double h = exact_step(1e-3 * delta);
    const double derivative =
        (linear_energy(k_n, a, b, s + h) - linear_energy(k_n, a, b, s - h)) / (2 * h);
    EXPECT_NEAR(-derivative, linear_force(k_n, a, b, s), 1e-9 * k_n * delta);
  }
  EXPECT_EQ(linear_force(k_n, a, b, a + b + 0.1), 0.0);
  EXPECT_EQ(linear_energy(k_n, a, b, a + b + 0.1), 0.0);
}

}  // namespace
}  // namespace shakedown::dem

namespace shakedown::dem {
namespace {

// The economised polynomial against g(y) = (asin x − x √(1 − x²)) / x³ summed from its
// Taylor series in long double (60 terms: the tail is below 1e-55 at y ≤ 1/8), on 1025
// points of [0, 1/8], in both forms (fused multiply–adds or not). The truncation is below
// 2.4e-18 relative (asserted at compile time). Horner's rule ends with c_0 + y Q(y), which
// rounds at the size of g, by half an ulp of g ≥ 2/3: 0.375 eps relative (eps = 2^-52);
// y Q(y) is below 4 % of g, so the few eps of its own rounding and the rounding of c_0 add
// at most 0.5 eps: 1 eps is the bound (measured: 0.64 eps fused, 0.65 not). A wrong
// coefficient c_k shows as an error of order c_k 8^{-k} ≥ 1e-11 at y = 1/8 for any k ≤ 10.
template <bool Fused>
void expect_polynomial_matches_the_series() {
  for (int k = 0; k <= 1024; ++k) {
    const double y = k / 1024.0 / 8.0;
    long double exact = 0.0L, term = 1.0L, power = 1.0L;
    for (int n = 0; n < 60; ++n) {
      exact += 2.0L * term / (2.0L * n + 3.0L) * power;
      term *= (2.0L * n + 1.0L) / (2.0L * n + 2.0L);
      power *= y;
    }
    const double value = detail::segment_polynomial<Fused>(y);
    EXPECT_LT(static_cast<double>(std::abs((value - exact) / exact)), kEps)
        << "y = " << y << (Fused ? " fused" : " not fused");
  }
}

// The scalar overlap_area follows the choice of fused multiply–adds (use_fused_polynomial),
// as the pair kernels do: its polynomial-branch value has the bits of lens_area in the form
// chosen, on both disks' segments, for every pair of radii and overlaps up to y = 1/8.
TEST(OverlapArea, FollowsTheChoiceOfFusedMultiplyAdds) {
  const bool before = fused_polynomial();
  int compared = 0, forms_differ = 0;
  for (const Pair& p : kPairs) {
    for (int k = 1; k <= 200; ++k) {
      const double rel = 0.06 * k / 200;
      const double s = p.a + p.b - rel * std::min(p.a, p.b);
      const LensChord<double> l = lens_chord(p.a, p.b, s, 1.0 / p.a, 1.0 / p.b, 1.0 / s);
      if (!l.fits) continue;
      const double fused = lens_area<true>(l), unfused = lens_area<false>(l);
      use_fused_polynomial(true);
      EXPECT_EQ(overlap_area(p.a, p.b, s), fused) << "a = " << p.a << ", δ/r = " << rel;
      use_fused_polynomial(false);
      EXPECT_EQ(overlap_area(p.a, p.b, s), unfused) << "a = " << p.a << ", δ/r = " << rel;
      ++compared;
      forms_differ += fused != unfused;
    }
  }
  use_fused_polynomial(before);
  EXPECT_GT(compared, 1000);
#if !defined(SHAKEDOWN_FP_CONTRACT)
  // The two forms' areas differ in the last bit at a few of these points (6 of 1600), so
  // the test sees the choice (in a -march=native build GCC contracts the unfused form too).
  EXPECT_GT(forms_differ, 0);
#endif
}

TEST(SegmentPolynomial, MatchesTheTaylorSeriesToRoundOffOverItsRange) {
  expect_polynomial_matches_the_series<true>();
  expect_polynomial_matches_the_series<false>();
}

}  // namespace
}  // namespace shakedown::dem
