#include "dem/detail/contact_law.hpp"

#include <algorithm>
#include <array>
#include <cstddef>

#include "dem/kernel/system.hpp"

namespace shakedown::dem {

namespace {
// 16-point Gauss–Legendre nodes and weights on [-1, 1] (positive half; symmetric).
constexpr std::array<double, 8> kNodes = {0.0950125098376374401853193, 0.2816035507792589132304605,
                                          0.4580167776572273863424194, 0.6178762444026437484466718,
                                          0.7554044083550030338951012, 0.8656312023878317438804679,
                                          0.9445750230732325760779884, 0.9894009349916499325961542};
constexpr std::array<double, 8> kWeights = {
    0.1894506104550684962853967, 0.1826034150449235888667637, 0.1691565193950025381893121,
    0.1495959888165767320815017, 0.1246289712555338720524763, 0.0951585116824927848099251,
    0.0622535239386478928628438, 0.0271524594117540948517806};
}  // namespace

namespace {
/// U(s) of the overlap-area law by 16-point Gauss–Legendre quadrature of the force; Fused
/// as fused_polynomial().
template <bool Fused>
[[gnu::always_inline]] inline double area_energy(double k_n, double a, double b, double s) {
  const double contact = a + b;
  if (s >= contact) return 0.0;
  // U = k/(2(a+b)) ∫_s^{a+b} A(s') ds' with s' = (a+b) − u², ds' = −2u du. The 16 nodes,
  // in the order of the sum (k, then −, +), go through the lens polynomial four at a time (as
  // the step's pair kernel does); each node's area has the bits of overlap_area(a, b, s').
  const double u_max = std::sqrt(contact - s);
  const double half = 0.5 * u_max;
  const double inv_a = 1.0 / a, inv_b = 1.0 / b;
  constexpr std::size_t kCount = 2 * kNodes.size();
  std::array<double, kCount> u{}, area{};
  for (std::size_t k = 0; k < kNodes.size(); ++k) {
    u[2 * k] = half * (1.0 - kNodes[k]);
    u[2 * k + 1] = half * (1.0 + kNodes[k]);
  }
  using simd::Vd;
  for (std::size_t g = 0; g < kCount; g += simd::kLanes) {
    const Vd node = simd::load(&u[g]);
    const Vd at = contact - node * node;
    const Vd inv_at = 1.0 / at;
    const LensChord<Vd> lens = lens_chord(simd::splat(a), simd::splat(b), at, simd::splat(inv_a),
                                          simd::splat(inv_b), inv_at);
    Vd lane_area = lens_area<Fused>(lens);
    overlap_area_in_lanes(lane_area, ~lens.fits, simd::splat(a), simd::splat(b), at,
                          simd::splat(inv_a), simd::splat(inv_b), inv_at);
    simd::store(&area[g], lane_area);
  }
  double sum = 0.0;
  for (std::size_t n = 0; n < kCount; ++n) sum += kWeights[n / 2] * area[n] * 2.0 * u[n];
  return k_n / (2.0 * contact) * sum * half;
}

#if defined(__x86_64__)
[[gnu::target("avx2,fma")]] double area_energy_fma(double k_n, double a, double b, double s) {
  return area_energy<true>(k_n, a, b, s);
}
#endif

/// area_energy of `count` contacts, one contact per lane: each lane performs area_energy's
/// operations in its order (the nodes one after the other, the sum in the same order), so
/// energy[c] has the bits of area_energy(k_n, a[c], b[c], s[c]). Across contacts instead of
/// across nodes, the setup (root, reciprocals) and the weighted sum are vector operations
/// too, and there is no call per contact.
template <bool Fused>
[[gnu::always_inline]] inline void area_energies(double k_n, const double* a, const double* b,
                                                 const double* s, double* energy,
                                                 std::size_t count) {
  using simd::Vd;
  using simd::Vm;
  constexpr int kLanes = simd::kLanes;
  for (std::size_t c0 = 0; c0 < count; c0 += kLanes) {
    const int valid = static_cast<int>(std::min<std::size_t>(kLanes, count - c0));
    std::size_t lane[kLanes];
    simd::group_lanes(c0, valid, lane);
    const Vd av = simd::gather(a, lane), bv = simd::gather(b, lane), sv = simd::gather(s, lane);
    const Vd contact = av + bv;
    const Vm open = sv >= contact;
    // An open lane (energy 0) takes the root of a negative number: its NaNs are selected
    // away at the end.
    const Vd u_max = simd::sqrt(contact - sv);
    const Vd half = 0.5 * u_max;
    const Vd inv_a = 1.0 / av, inv_b = 1.0 / bv;
    // The nodes' areas first, then the rare lanes that need the general formula, then the
    // sum: no call inside the loops, which would keep their vectors in memory.
    constexpr std::size_t kCount = 2 * kNodes.size();
    // (An open lane's areas are not used: it needs no general formula.)
    Vd u[kCount], at[kCount], inv_at[kCount], area[kCount];
    Vm general[kCount];
    Vm any_general{};
    for (std::size_t n = 0; n < kCount; ++n) {
      const double node = kNodes[n / 2];
      u[n] = half * (n % 2 == 0 ? 1.0 - node : 1.0 + node);
      at[n] = contact - u[n] * u[n];
      inv_at[n] = 1.0 / at[n];
      const LensChord<Vd> lens = lens_chord(av, bv, at[n], inv_a, inv_b, inv_at[n]);
      area[n] = lens_area<Fused>(lens);
      general[n] = ~lens.fits & ~open;
      any_general |= general[n];
    }
    if (simd::any(any_general)) {
      for (std::size_t n = 0; n < kCount; ++n)
        overlap_area_in_lanes(area[n], general[n], av, bv, at[n], inv_a, inv_b, inv_at[n]);
    }
    Vd sum{};
    for (std::size_t n = 0; n < kCount; ++n) sum += kWeights[n / 2] * area[n] * 2.0 * u[n];
    const Vd e = simd::select(open, Vd{}, k_n / (2.0 * contact) * sum * half);
    for (int l = 0; l < valid; ++l) energy[c0 + static_cast<std::size_t>(l)] = e[l];
  }
}

#if defined(__x86_64__)
template <bool Fused>
[[gnu::target("avx2,fma")]] void area_energies_avx2(double k_n, const double* a, const double* b,
                                                    const double* s, double* energy,
                                                    std::size_t count) {
  area_energies<Fused>(k_n, a, b, s, energy, count);
}
#endif
}  // namespace

// With fused_polynomial() (the processor has FMA), compiled for AVX2 with FMA: in baseline
// code each lane's fma would be a call of the C library's. (-ffp-contract=off keeps the
// rest unfused, so both have the bits of overlap_area; see dem/CMakeLists.txt.)
double overlap_area_energy(double k_n, double a, double b, double s) {
#if defined(__x86_64__)
  if (detail::processor_has_avx2_fma() && fused_polynomial()) return area_energy_fma(k_n, a, b, s);
#endif
  return fused_polynomial() ? area_energy<true>(k_n, a, b, s) : area_energy<false>(k_n, a, b, s);
}

// On the step's kernel (its AVX2 clone for the AVX-512 kernel too: the same bits): unfused on
// AVX2 too (-ffp-contract=off keeps its multiplies and adds apart there, as in the step's
// AVX2 kernel).
void overlap_area_energies(double k_n, const double* a, const double* b, const double* s,
                           double* energy, std::size_t count) {
  const bool fused = fused_polynomial();
#if defined(__x86_64__)
  if (pair_kernel() != PairKernel::baseline) {
    if (fused) return area_energies_avx2<true>(k_n, a, b, s, energy, count);
    return area_energies_avx2<false>(k_n, a, b, s, energy, count);
  }
#endif
  if (fused) return area_energies<true>(k_n, a, b, s, energy, count);
  area_energies<false>(k_n, a, b, s, energy, count);
}

}  // namespace shakedown::dem
