#pragma once
/// @file
/// Geometry and force laws of two overlapping disks (docs/physics.md §2.1). Header-only so the
/// hot loop inlines them.
///
/// Disks of radii a, b whose centres are a distance s apart overlap when s < a + b.
/// Overlap length δ = a + b − s. Forces are per unit thickness; compression (repulsion)
/// is positive.

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "dem/detail/simd.hpp"

namespace shakedown::dem {

namespace detail {
/// g(y) = (asin x − x √(1 − x²)) / x³ with y = x² ≤ 1/8, by one polynomial of degree 10:
/// the Taylor series g = Σ 2 c_k y^k / (2k + 3), c_k = C(2k, k) / 4^k, economised on
/// [0, 1/8] (Chebyshev). The coefficients are computed here at compile time, in long
/// double, from the series' first 40 terms:
///   1. substitute y = H (1 + t), H = 1/16, so that t ∈ [−1, 1];
///   2. write each t^k in Chebyshev polynomials T_j(t) (all terms positive);
///   3. drop T_11 and above, whose coefficients bound the error: `bound`, relative to g(0),
///      is 2.3e-18 (asserted below 2^-56, a twelfth of an ulp of g);
///   4. expand T_0 … T_10 back into powers of y.
/// The Taylor series itself needs 16 terms for round-off accuracy on y ≤ 1/16 only; this
/// polynomial has 11 coefficients and covers twice that range, which holds the overlaps of
/// a loaded dense packing (docs/dem.md, "The pair kernel").
struct SegmentPolynomial {
  static constexpr int kDegree = 10;
  static constexpr int kTaylorTerms = 40;
  double coefficient[kDegree + 1];
  long double bound;
  constexpr SegmentPolynomial() : coefficient{}, bound{} {
    constexpr int n = kTaylorTerms;
    constexpr long double half_range = 1.0L / 16.0L;
    // 1. Taylor coefficients in y, then in t (binomial expansion of H^k (1 + t)^k).
    long double taylor[n] = {}, in_t[n] = {};
    long double c = 1.0L;
    for (int k = 0; k < n; ++k) {
      taylor[k] = 2.0L * c / (2.0L * k + 3.0L);
      c *= (2.0L * k + 1.0L) / (2.0L * k + 2.0L);
    }
    long double binomial[n][n] = {};
    for (int k = 0; k < n; ++k) {
      binomial[k][0] = 1.0L;
      for (int j = 1; j <= k; ++j) binomial[k][j] = binomial[k - 1][j - 1] + binomial[k - 1][j];
    }
    long double power = 1.0L;
    for (int k = 0; k < n; ++k, power *= half_range)
      for (int j = 0; j <= k; ++j) in_t[j] += taylor[k] * power * binomial[k][j];
    // 2. t^k = 2^{1−k} Σ_{i < k/2} C(k, i) T_{k−2i}, plus 2^{−k} C(k, k/2) T_0 for even k.
    long double chebyshev[n] = {};
    long double scale = 2.0L;  // 2^{1−k}
    for (int k = 0; k < n; ++k, scale *= 0.5L) {
      for (int i = 0; 2 * i < k; ++i) chebyshev[k - 2 * i] += in_t[k] * scale * binomial[k][i];
      if (k % 2 == 0) chebyshev[0] += in_t[k] * 0.5L * scale * binomial[k][k / 2];
    }
    // 3. The dropped Chebyshev terms (|T_j| ≤ 1), and the Taylor terms beyond the 40th
    // (each below the last times y ≤ 1/8: a geometric tail).
    for (int j = kDegree + 1; j < n; ++j) bound += chebyshev[j] < 0 ? -chebyshev[j] : chebyshev[j];
    long double last = taylor[n - 1];
    for (int k = 0; k < n - 1; ++k) last *= 2.0L * half_range;
    bound += last / (1.0L - 2.0L * half_range);
    bound /= taylor[0];
    // 4. T_j(t) with t = y/H − 1, by T_{j+1} = 2t T_j − T_{j−1}, as polynomials in y.
    long double previous[kDegree + 1] = {1.0L}, current[kDegree + 1] = {-1.0L, 1.0L / half_range};
    long double sum[kDegree + 1] = {chebyshev[0] - chebyshev[1], chebyshev[1] / half_range};
    for (int j = 1; j < kDegree; ++j) {
      long double next[kDegree + 1] = {};
      for (int k = 0; k <= j; ++k) {
        next[k + 1] += 2.0L * current[k] / half_range;
        next[k] += -2.0L * current[k] - previous[k];
      }
      for (int k = 0; k <= kDegree; ++k) {
        previous[k] = current[k];
        current[k] = next[k];
        sum[k] += chebyshev[j + 1] * next[k];
      }
    }
    for (int k = 0; k <= kDegree; ++k) coefficient[k] = static_cast<double>(sum[k]);
  }
};
inline constexpr SegmentPolynomial kSegmentPolynomial{};
static_assert(kSegmentPolynomial.bound < 0x1p-56L, "the economised lens polynomial is too short");

/// g(y) for 0 ≤ y ≤ 1/8 by kSegmentPolynomial, by Horner's rule: ten multiply–adds, each
/// on terms below the last, so only the last step rounds at the size of g. Fused: each step
/// is one fused multiply–add (simd::fma, rounded once, so the same bits with or without the
/// instruction); measured against the series summed in long double, at most 0.64 eps
/// relative (0.9 ulp of g; tests/test_contact_law.cpp). Not fused: a multiply and an add,
/// at most 0.65 eps. Which one runs is fused_polynomial(). Not Estrin's scheme (a chain of
/// depth 5 instead of 10, but three more multiplies): the pair kernel is bound by its
/// operation count more than by this chain. Generic in T (a double or a simd::Vd of
/// four pairs): the step's pair kernel evaluates it four lanes at a time.
template <bool Fused, class T>
[[gnu::always_inline]] inline T segment_polynomial(T y) {
  const double* c = kSegmentPolynomial.coefficient;
  const T zero{};  // zero + c[i]: the coefficient as a T (a double, or in every lane)
  static_assert(SegmentPolynomial::kDegree == 10);
  // Written out: as a loop GCC keeps it rolled in the pair kernel, 6 % slower there.
  using simd::mul_add;
  T r = mul_add<Fused>(zero + c[10], y, zero + c[9]);
  r = mul_add<Fused>(r, y, zero + c[8]);
  r = mul_add<Fused>(r, y, zero + c[7]);
  r = mul_add<Fused>(r, y, zero + c[6]);
  r = mul_add<Fused>(r, y, zero + c[5]);
  r = mul_add<Fused>(r, y, zero + c[4]);
  r = mul_add<Fused>(r, y, zero + c[3]);
  r = mul_add<Fused>(r, y, zero + c[2]);
  r = mul_add<Fused>(r, y, zero + c[1]);
  return mul_add<Fused>(r, y, zero + c[0]);
}

/// Whether this processor has FMA (asked once).
inline bool processor_has_fma() {
#if defined(__x86_64__)
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("fma") != 0;
  }();
  return has;
#elif defined(__aarch64__)
  return true;  // fmadd is in the base instruction set
#else
  return false;
#endif
}
/// Whether this processor has AVX2 and FMA, which the step's AVX2 kernel and the energy's
/// AVX2 clone are compiled for (asked once, on first use, so that a step run from a static
/// initialiser elsewhere sees the answer too).
inline bool processor_has_avx2_fma() {
#if defined(__x86_64__)
  static const bool has = processor_has_fma() && __builtin_cpu_supports("avx2") != 0;
  return has;
#else
  return false;
#endif
}
/// Whether this processor also has the AVX-512 subsets the step's AVX-512 kernel is compiled
/// for (F, VL, DQ, BW: every AVX-512 processor since Skylake-SP; not the Xeon Phi).
inline bool processor_has_avx512() {
#if defined(__x86_64__)
  static const bool has = processor_has_avx2_fma() && __builtin_cpu_supports("avx512f") != 0 &&
                          __builtin_cpu_supports("avx512vl") != 0 &&
                          __builtin_cpu_supports("avx512dq") != 0 &&
                          __builtin_cpu_supports("avx512bw") != 0;
  return has;
#else
  return false;
#endif
}
/// −1 until first asked, else 1 (fused) or 0 (use_fused_polynomial).
inline std::atomic<int> fused_choice{-1};
}  // namespace detail

/// Whether the lens polynomial is evaluated in fused multiply–adds: by default where the
/// processor has FMA. Fused, the area law's step is 5–6 % faster (docs/dem.md, "The pair
/// kernel"); without the instruction the C library's exact fma is some 40 times slower per
/// call, so a processor without it takes a multiply and an add, and its area-law
/// trajectories differ from an FMA processor's at round-off. Every path (every kernel,
/// any thread count, the scalar overlap_area, the energy) reads this one choice.
inline bool fused_polynomial() {
  int choice = detail::fused_choice.load(std::memory_order_relaxed);
  if (choice < 0) {
    // First use: the processor's answer, unless an override got there first.
    int expected = -1;
    const int answer = detail::processor_has_fma() ? 1 : 0;
    choice =
        detail::fused_choice.compare_exchange_strong(expected, answer, std::memory_order_relaxed)
            ? answer
            : expected;
  }
  return choice == 1;
}
/// Overrides the choice, for tests and benchmarks (fused without FMA is exact but slow).
/// Call it between runs: a step reads the choice once, the scalar paths at every call. In a
/// -march=native build GCC contracts the unfused form too, so there the choice changes no
/// bit.
inline void use_fused_polynomial(bool fused) {
  detail::fused_choice.store(fused ? 1 : 0, std::memory_order_relaxed);
}

/// The half-chord of the lens of disks of radii a, b at centre distance s, and whether the
/// polynomial gives its area (docs/physics.md §2.1). The lens is two circular segments; a
/// segment of a disk of radius r is r² (asin x − x √(1 − x²)) = h³ g(h²/r²) / r with x = h/r
/// (h the half-chord), and g is a polynomial in y = x² (detail::segment_polynomial). It
/// applies when neither disk lies inside the other, the chord lies beyond both centres and
/// y ≤ 1/8 on both disks (x ≤ 0.354).
/// The reciprocals 1/a, 1/b, 1/s are those the caller has (no division). No branch, and
/// generic in T (double, or simd::Vd with lane masks): the step's pair kernel takes four
/// pairs at once, overlap_area one. For s ≥ fl(a + b) the clamped Heron product, and so h,
/// is exactly 0: (a + b − s) comes first, which is exactly ≤ 0 there.
template <class T>
struct LensChord {
  T h2, h;   ///< half-chord squared, and half-chord
  T ya, yb;  ///< h²/a², h²/b²
  T inv_a, inv_b;
  decltype(T{} < T{}) fits;  ///< the polynomial applies
};

template <class T>
[[gnu::always_inline]] inline LensChord<T> lens_chord(T a, T b, T s, T inv_a, T inv_b, T inv_s) {
  LensChord<T> l;
  const T reach = a + b, d = a - b;
  const T heron = simd::max((reach - s) * (reach + s) * (s + d) * (s - d), T{});
  l.h2 = 0.25 * heron * inv_s * inv_s;
  l.h = simd::sqrt(l.h2);
  l.ya = l.h2 * inv_a * inv_a;
  l.yb = l.h2 * inv_b * inv_b;
  l.inv_a = inv_a;
  l.inv_b = inv_b;
  // s² > |a² − b²| puts the chord beyond both centres (s² + a² > b² and s² + b² > a²) and
  // implies s > |a − b| (neither disk inside the other).
  const auto beyond_centres = s * s > simd::abs(reach * d);
  const auto in_range = simd::max(l.ya, l.yb) <= 0.125;
  l.fits = beyond_centres & in_range;
  return l;
}

/// The area by the polynomial, where lens_chord says it fits; Fused as fused_polynomial().
template <bool Fused, class T>
[[gnu::always_inline]] inline T lens_area(const LensChord<T>& l) {
  return l.h2 * l.h *
         (detail::segment_polynomial<Fused>(l.ya) * l.inv_a +
          detail::segment_polynomial<Fused>(l.yb) * l.inv_b);
}

/// Area of the lens shared by disks of radii a, b at centre distance s [length²].
/// 0 for s ≥ a + b; π min(a,b)² when one disk lies inside the other (s ≤ |a − b|).
/// The polynomial where it fits (lens_chord); otherwise the general formula with two acos
/// (docs/physics.md §2.1). Both agree to round-off (tests/test_contact_law.cpp).
/// The same with the reciprocals 1/a, 1/b, 1/s supplied (the hot loop has them), so that
/// the common case needs no division.
inline double overlap_area(double a, double b, double s, double inv_a, double inv_b, double inv_s) {
  const double small = std::min(a, b);
  if (s <= std::abs(a - b)) return M_PI * small * small;
  const LensChord<double> l = lens_chord(a, b, s, inv_a, inv_b, inv_s);
  if (l.fits) return fused_polynomial() ? lens_area<true>(l) : lens_area<false>(l);
  const double heron = std::max((a + b - s) * (s + a - b) * (s - a + b) * (s + a + b), 0.0);
  const double s2 = s * s, a2 = a * a, b2 = b * b;
  const double ca = std::clamp((s2 + a2 - b2) * 0.5 * inv_s * inv_a, -1.0, 1.0);
  const double cb = std::clamp((s2 + b2 - a2) * 0.5 * inv_s * inv_b, -1.0, 1.0);
  return a2 * std::acos(ca) + b2 * std::acos(cb) - 0.5 * std::sqrt(heron);
}

// The helper below takes vectors by value and is always inlined, as simd.hpp's are: no call
// passes one, so GCC's note on their ABI concerns none that exists.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
/// Finishes the lens areas of four pairs (radii a, b at centre distance s, with the
/// reciprocals) that lens_area computed: in the lanes `general`, those where lens_chord says
/// the polynomial does not fit (one disk inside the other, a chord between the centres, or
/// y > 1/8; the caller leaves out the lanes whose area it does not use), overlap_area one
/// lane at a time, so each lane has the bits overlap_area gives its pair. Such lanes are
/// rare: with none, one test.
[[gnu::always_inline]] inline void overlap_area_in_lanes(simd::Vd& area, simd::Vm general,
                                                         simd::Vd a, simd::Vd b, simd::Vd s,
                                                         simd::Vd inv_a, simd::Vd inv_b,
                                                         simd::Vd inv_s) {
  if (!simd::any(general)) [[likely]]
    return;
  for (int l = 0; l < simd::kLanes; ++l)
    if (general[l] != 0) area[l] = overlap_area(a[l], b[l], s[l], inv_a[l], inv_b[l], inv_s[l]);
}
#pragma GCC diagnostic pop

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

namespace detail {
/// A quadrature rule for ∫_0^1 t^{3/2} f(t) dt: the weight function of the overlap-area
/// energy (below), whose lens area grows as δ^{3/2} from touching. `node` holds the free
/// nodes; `weight` is w_i / t_i^{3/2}, the weight of the area itself at t_i. A Gauss rule of
/// N nodes integrates t^{3/2} p(t) exactly for every polynomial p of degree below 2N; the
/// Gauss–Radau rule adds the fixed node t = 1 (the contact's own centre distance, whose
/// area the contacts' pass has already computed for the stress) with weight `end` and is
/// exact below degree 2N + 1. Nodes and weights from the orthogonal polynomials of t^{3/2}
/// (Gauss) and t^{3/2} (1 − t) (Radau), computed in exact rationals and 50-digit roots
/// (docs/dem.md, "Stored energy"); tests/test_contact_law.cpp checks the moments.
template <std::size_t N>
struct EnergyRule {
  std::array<double, N> node, weight;
  double end = 0.0;
};
inline constexpr EnergyRule<3> kEnergyRadau = {
    {0.2107571590713304987283, 0.5354471532886804703824, 0.8420309817576360897128},
    {0.2857341817081842043827, 0.339871405521709904397, 0.2507348187411768450795},
    1.0 / 22.0};
inline constexpr EnergyRule<8> kEnergyGauss = {
    {0.05791174814815122258464, 0.1646563927194335954841, 0.3093117235119766739169,
     0.4753702773462842263293, 0.6438645194882265758272, 0.7955468717176367106375,
     0.9130926522684726391618, 0.9831029576569612132015},
    {0.0833087900202993507402, 0.1281430863543823841564, 0.15838330825694608194,
     0.1705357146364492865495, 0.1632075373300234779165, 0.1372360230987310295065,
     0.09559416558539936777062, 0.04311879725279585474459}};
/// The overlap δ / min(a, b) up to which the Radau rule is used (eight Gauss nodes beyond,
/// up to the blow-up limit s = max(a, b)). A rule's own error is that of the area's Taylor
/// series in δ beyond its degree: for radius ratios up to 4, at most 2.4e-16 relative for
/// the Radau rule at this limit and 1e-18 at the overlaps of a loaded packing (δ / r ≈ 0.02,
/// at most ≈ 0.07), and below 5e-16 for eight nodes at the blow-up limit.
inline constexpr double kEnergyRadauOverlap = 0.1;

// The helpers below take vectors by value and are always inlined, as simd.hpp's are (no call
// passes one).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"

/// The lens area at centre distance s from the reciprocals, with overlap_area's bits: the
/// polynomial where it fits, else overlap_area's other paths (lane by lane for a simd::Vd, in
/// the lanes `use`).
template <bool Fused, class T, class M>
[[gnu::always_inline]] inline T area_at(T a, T b, T s, T inv_a, T inv_b, T inv_s, M use) {
  if constexpr (std::is_same_v<T, double>) {
    (void)use;
    return overlap_area(a, b, s, inv_a, inv_b, inv_s);
  } else {
    const LensChord<T> lens = lens_chord(a, b, s, inv_a, inv_b, inv_s);
    T area = lens_area<Fused>(lens);
    overlap_area_in_lanes(area, use & ~lens.fits, a, b, s, inv_a, inv_b, inv_s);
    return area;
  }
}

/// U = k/(2(a+b)) ∫_s^{a+b} A(s') ds' with s' = (a+b) − δ t, t ∈ [0, 1]: δ ∫_0^1 A dt, by
/// `rule`, its free nodes in order, then (Radau) `area_end`, the area at s. Each node's area
/// has the bits of overlap_area(a, b, s'). Generic in T: a double, or a simd::Vd of four
/// contacts (`use`: the lanes whose areas count), each lane the double's operations.
template <bool Fused, std::size_t N, class T, class M>
[[gnu::always_inline]] inline T energy_by_rule(double k_n, T a, T b, T inv_a, T inv_b, T contact,
                                               T delta, T area_end, M use,
                                               const EnergyRule<N>& rule) {
  T sum{};
  for (std::size_t n = 0; n < N; ++n) {
    const T at = contact - delta * rule.node[n];
    sum += rule.weight[n] * area_at<Fused>(a, b, at, inv_a, inv_b, 1.0 / at, use);
  }
  if (rule.end != 0.0) sum += rule.end * area_end;
  return k_n / (2.0 * contact) * sum * delta;
}

/// U(s) of the overlap-area law (overlap_area_energy) from the reciprocals 1/a, 1/b and
/// `area`, the lens area at s (area_at, with 1/s as the pair frame gives it:
/// contact::pair_geometry); 0 for s ≥ a + b. The Radau rule up to kEnergyRadauOverlap, eight
/// Gauss nodes beyond. Fused as fused_polynomial().
template <bool Fused>
[[gnu::always_inline]] inline double area_energy(double k_n, double a, double b, double inv_a,
                                                 double inv_b, double s, double area) {
  const double contact = a + b;
  if (s >= contact) return 0.0;
  const double delta = contact - s;
  if (delta <= kEnergyRadauOverlap * simd::min(a, b))
    return energy_by_rule<Fused>(k_n, a, b, inv_a, inv_b, contact, delta, area, true, kEnergyRadau);
  return energy_by_rule<Fused>(k_n, a, b, inv_a, inv_b, contact, delta, 0.0, true, kEnergyGauss);
}

/// The same for four contacts, each lane with the bits of the double's: every lane by the
/// Radau rule, then the rare lanes beyond its overlap again one by one; open lanes give 0.
template <bool Fused>
[[gnu::always_inline]] inline simd::Vd area_energy(double k_n, simd::Vd a, simd::Vd b,
                                                   simd::Vd inv_a, simd::Vd inv_b, simd::Vd s,
                                                   simd::Vd area) {
  const simd::Vd contact = a + b, delta = contact - s;
  const simd::Vm open = s >= contact;
  const simd::Vm beyond = ~open & (delta > kEnergyRadauOverlap * simd::min(a, b));
  // An open lane's nodes lie beyond touching (zero areas), and its energy is selected away; a
  // lane beyond the Radau rule's overlap is done again below, so neither takes the general
  // lens formula here.
  simd::Vd e = simd::select(open, simd::Vd{},
                            energy_by_rule<Fused>(k_n, a, b, inv_a, inv_b, contact, delta, area,
                                                  ~open & ~beyond, kEnergyRadau));
  if (simd::any(beyond)) [[unlikely]] {
    for (int l = 0; l < simd::kLanes; ++l)
      if (beyond[l] != 0)
        e[l] = area_energy<Fused>(k_n, a[l], b[l], inv_a[l], inv_b[l], s[l], area[l]);
  }
  return e;
}
#pragma GCC diagnostic pop

}  // namespace detail

/// Elastic energy stored in an overlap-area contact, ∫_s^{a+b} f_n(s') ds'
/// [energy/thickness], by quadrature for the weight t^{3/2} in s' = (a + b) − δ t (the area
/// is δ^{3/2} times a smooth function): Gauss–Radau with three free nodes and s itself up to
/// δ = detail::kEnergyRadauOverlap min(a, b), eight Gauss nodes beyond. Relative error below
/// 1e-12 for overlaps up to the blow-up limit (tests/test_contact_law.cpp), round-off of δ
/// and of the areas apart: the rules' own error is below 5e-16.
double overlap_area_energy(double k_n, double a, double b, double s);

/// overlap_area_energy of `count` contacts (radii a[c], b[c] at centre distance s[c]) into
/// energy[c], bit for bit, four contacts at a time (the contacts' pass of
/// System::contact_measures computes the same inline, with the areas at s it has). Runs on
/// the step's pair kernel (pair_kernel()), so that forcing the baseline kernel forces it here
/// too.
void overlap_area_energies(double k_n, const double* a, const double* b, const double* s,
                           double* energy, std::size_t count);

/// Elastic energy of a linear contact, k_n δ² / 2. Generic in T (a double, or a simd::Vd of
/// four contacts: the contacts' pass, contact_measures.cpp).
template <class T>
[[gnu::always_inline]] inline T linear_energy(double k_n, T a, T b, T s) {
  const T d = simd::max(a + b - s, T{});
  return 0.5 * k_n * d * d;
}

/// Upper bound of the normal contact stiffness −df_n/ds over all overlaps allowed
/// before a centre enters the other disk (s ≥ max(a, b)):
/// overlap area: k_n c / (2 (a + b)) ≤ k_n min(a, b) / (a + b); linear: k_n.
inline double max_normal_stiffness(bool overlap_area_law, double k_n, double a, double b) {
  return overlap_area_law ? k_n * std::min(a, b) / (a + b) : k_n;
}

}  // namespace shakedown::dem
