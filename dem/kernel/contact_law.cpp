#include "dem/detail/contact_law.hpp"

#include <algorithm>
#include <cstddef>
#include <type_traits>

#include "dem/kernel/system.hpp"

namespace shakedown::dem {

namespace {
// area_energy takes vectors by value and is always inlined, as simd.hpp's helpers are (no
// call passes one).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
/// U(s) of the overlap-area law (overlap_area_energy) of one contact, or of four in a
/// simd::Vd (each lane the double's bits): the reciprocals, 1/s as the pair frame computes it
/// (contact::pair_geometry) and the area at s, which the Radau rule takes as its node t = 1.
/// Fused as fused_polynomial().
template <bool Fused, class T>
[[gnu::always_inline]] inline T area_energy(double k_n, T a, T b, T s) {
  const T inv_a = 1.0 / a, inv_b = 1.0 / b, contact = a + b;
  const T inv_s = contact * (1.0 / (s * contact));
  T area;
  if constexpr (std::is_same_v<T, double>) {
    area = overlap_area(a, b, s, inv_a, inv_b, inv_s);
  } else {
    area = detail::area_at<Fused>(a, b, s, inv_a, inv_b, inv_s, ~(s >= contact));
  }
  return detail::area_energy<Fused>(k_n, a, b, inv_a, inv_b, s, area);
}
#pragma GCC diagnostic pop

#if defined(__x86_64__)
[[gnu::target("avx2,fma")]] double area_energy_fma(double k_n, double a, double b, double s) {
  return area_energy<true>(k_n, a, b, s);
}
#endif

/// area_energy of `count` contacts, four at a time: energy[c] has the bits of
/// area_energy(k_n, a[c], b[c], s[c]).
template <bool Fused>
[[gnu::always_inline]] inline void area_energies(double k_n, const double* a, const double* b,
                                                 const double* s, double* energy,
                                                 std::size_t count) {
  using simd::Vd;
  constexpr int kLanes = simd::kLanes;
  for (std::size_t c0 = 0; c0 < count; c0 += kLanes) {
    const int valid = static_cast<int>(std::min<std::size_t>(kLanes, count - c0));
    std::size_t lane[kLanes];
    simd::group_lanes(c0, valid, lane);
    const Vd e = area_energy<Fused>(k_n, simd::gather(a, lane), simd::gather(b, lane),
                                    simd::gather(s, lane));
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
