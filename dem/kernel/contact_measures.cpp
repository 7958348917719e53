/// @file
/// The contacts' internal stress and elastic energy (System::internal_stress,
/// System::elastic_energy, System::contact_measures), in one pass over the pairs.
///
/// Every contact's terms are computed with the scalar contact model's operations in its
/// order, four contacts per vector where the operations are the same for each (the pair
/// kernel's rule, dem/detail/pair_kernel.hpp), and added into each sum in pair order, then
/// the walls in disk order: the sums have the bits of one contact after the other through
/// contact_model.hpp. Compiled for AVX2 with FMA besides the baseline, and run on the step's
/// kernel (pair_kernel()): on AVX2 the lens polynomial's fused multiply–adds are
/// instructions, in the baseline each is a call of the C library's fma. The bits are those of
/// the contact model where the library is built with -ffp-contract=off (every build but
/// -march=native, which lets GCC fuse this pass's multiply–adds and the scalar model's
/// differently: SHAKEDOWN_FP_CONTRACT, dem/CMakeLists.txt), as for the step.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "dem/detail/contact_law.hpp"
#include "dem/detail/contact_model.hpp"
#include "dem/detail/simd.hpp"
#include "dem/kernel/system.hpp"

namespace shakedown::dem {

namespace {

/// The arrays and constants of one pass, and what it computes.
struct PassInput {
  const double *x, *y, *radius, *xi;
  const std::int32_t *first, *second;
  std::size_t pairs;
  double k_n, k_t;
  bool stress, energy;
};

/// The pairs' sums: Σ f_x l_x, Σ f_y l_y, Σ ½ (f_x l_y + f_y l_x) and the stored energy.
struct PairSums {
  double xx = 0.0, yy = 0.0, xy = 0.0, energy = 0.0;
};

/// Pairs per chunk: the contacts of a chunk are gathered on the stack, then computed four
/// at a time, then summed in pair order.
constexpr std::size_t kChunk = 64;

/// A pair whose squared distance exceeds its squared reach by this factor has
/// hypot(l_x, l_y) > r_i + r_j whatever the rounding (a few ulps against 1e-10), so it is
/// passed over without the call, as the test on hypot would pass it. This holds while
/// (r_i + r_j)² is a normal number (radii above ~1e-154): a subnormal square rounds by more
/// than a few ulps of itself.
constexpr double kSurelyApart = 1.0 + 1e-10;

template <NormalLaw L, bool Fused>
[[gnu::always_inline]] inline PairSums pair_sums(const PassInput& in) {
  using simd::Vd;
  constexpr int kLanes = simd::kLanes;
  PairSums sums;
  for (std::size_t k0 = 0; k0 < in.pairs; k0 += kChunk) {
    const std::size_t k1 = std::min(in.pairs, k0 + kChunk);
    // 1. The contacts of the chunk, in pair order.
    std::size_t n = 0;
    double lx[kChunk], ly[kChunk], s[kChunk], ri[kChunk], rj[kChunk], xi[kChunk];
    for (std::size_t k = k0; k < k1; ++k) {
      const std::int32_t i = in.first[k], j = in.second[k];
      const double dx = in.x[i] - in.x[j], dy = in.y[i] - in.y[j];
      const double a = in.radius[i], b = in.radius[j], reach = a + b;
      if (dx * dx + dy * dy > reach * reach * kSurelyApart) continue;
      const double distance = std::hypot(dx, dy);
      if (distance >= reach) continue;
      lx[n] = dx;
      ly[n] = dy;
      s[n] = distance;
      ri[n] = a;
      rj[n] = b;
      xi[n] = in.xi[k];
      ++n;
    }
    // 2. Their terms (a short last group repeats its last contact in the other lanes).
    double term_xx[kChunk], term_yy[kChunk], term_xy[kChunk], normal_energy[kChunk];
    if (in.stress) {
      for (std::size_t c0 = 0; c0 < n; c0 += kLanes) {
        const int valid = static_cast<int>(std::min<std::size_t>(kLanes, n - c0));
        std::size_t lane[kLanes];
        simd::group_lanes(c0, valid, lane);
        const Vd vlx = simd::gather(lx, lane), vly = simd::gather(ly, lane);
        const Vd vs = simd::gather(s, lane), vri = simd::gather(ri, lane);
        const Vd vrj = simd::gather(rj, lane), vxi = simd::gather(xi, lane);
        Vd fn;
        if constexpr (L == NormalLaw::overlap_area) {
          // contact::elastic_normal(law, …): the reciprocals, then overlap_area.
          const Vd inv_ri = 1.0 / vri, inv_rj = 1.0 / vrj, inv_s = 1.0 / vs;
          const Vd inv_reach = 1.0 / (vri + vrj);
          const LensChord<Vd> lens = lens_chord(vri, vrj, vs, inv_ri, inv_rj, inv_s);
          Vd area = lens_area<Fused>(lens);
          // Every lane is a contact. (A disk inside the other is not fitted: lens_chord's
          // s² > |a² − b²| implies s > |a − b|.)
          overlap_area_in_lanes(area, ~lens.fits, vri, vrj, vs, inv_ri, inv_rj, inv_s);
          fn = contact::area_normal(in.k_n, inv_reach, area);
        } else {
          fn = contact::linear_normal(in.k_n, vri, vrj, vs);
        }
        const Vd ft = -in.k_t * vxi;
        const Vd nx = vlx / vs, ny = vly / vs, tx = -ny, ty = nx;
        const Vd fx = fn * nx + ft * tx, fy = fn * ny + ft * ty;
        const Vd xx = fx * vlx, yy = fy * vly, xy = 0.5 * (fx * vly + fy * vlx);
        for (int l = 0; l < valid; ++l) {
          term_xx[c0 + l] = xx[l];
          term_yy[c0 + l] = yy[l];
          term_xy[c0 + l] = xy[l];
        }
      }
    }
    if (in.energy) {
      if constexpr (L == NormalLaw::overlap_area) {
        overlap_area_energies(in.k_n, ri, rj, s, normal_energy, n);
      } else {
        for (std::size_t c = 0; c < n; ++c)
          normal_energy[c] = linear_energy(in.k_n, ri[c], rj[c], s[c]);
      }
    }
    // 3. The sums, in pair order.
    for (std::size_t c = 0; c < n; ++c) {
      if (in.stress) {
        sums.xx += term_xx[c];
        sums.yy += term_yy[c];
        sums.xy += term_xy[c];
      }
      if (in.energy) {
        sums.energy += normal_energy[c];
        sums.energy += 0.5 * in.k_t * xi[c] * xi[c];
      }
    }
  }
  return sums;
}

template <NormalLaw L, bool Fused>
PairSums pair_sums_baseline(const PassInput& in) {
  return pair_sums<L, Fused>(in);
}

#if defined(__x86_64__)
template <NormalLaw L, bool Fused>
[[gnu::target("avx2,fma")]] PairSums pair_sums_avx2(const PassInput& in) {
  return pair_sums<L, Fused>(in);
}
#endif

/// On the step's kernel, so that forcing the baseline kernel forces the baseline here too
/// (the AVX2 clone for the AVX-512 kernel as well: the same bits); unfused on AVX2 as well
/// (-ffp-contract=off keeps its multiplies and adds apart there, as in the step's AVX2 kernel).
template <NormalLaw L>
PairSums pair_sums_of(const PassInput& in) {
  const bool fused = fused_polynomial();
#if defined(__x86_64__)
  if (pair_kernel() != PairKernel::baseline)
    return fused ? pair_sums_avx2<L, true>(in) : pair_sums_avx2<L, false>(in);
#endif
  return fused ? pair_sums_baseline<L, true>(in) : pair_sums_baseline<L, false>(in);
}

}  // namespace

ContactMeasures System::measure_contacts(bool stress, bool energy) const {
  // The elastic contact forces from the current geometry and springs (no damping), so the
  // stress is defined for a system that has not stepped yet as well.
  PassInput in;
  in.x = p_.x.data();
  in.y = p_.y.data();
  in.radius = p_.radius.data();
  in.xi = pairs_.xi.data();
  in.first = pairs_.first.data();
  in.second = pairs_.second.data();
  in.pairs = pairs_.size();
  in.k_n = scene_.contact.k_n;
  in.k_t = scene_.contact.k_t;
  in.stress = stress;
  in.energy = energy;
  PairSums sums = scene_.contact.normal_law == NormalLaw::overlap_area
                      ? pair_sums_of<NormalLaw::overlap_area>(in)
                      : pair_sums_of<NormalLaw::linear>(in);
  const double k_n = in.k_n, xr = width(), yt = height();
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const double r = p_.radius[i];
    // Elastic wall forces: times the lever from the wall to the centre (stress), and the
    // spring's energy.
    contact::for_each_wall_overlap(
        p_.x[i], p_.y[i], r, xr, yt, [&](int, int axis, double, double gap) {
          if (stress) (axis == 0 ? sums.xx : sums.yy) += contact::wall_elastic(k_n, r, gap) * gap;
          if (energy) sums.energy += 0.5 * contact::wall_elastic(k_n, r, gap) * (r - gap);
        });
  }
  ContactMeasures m;
  const double area = xr * yt;
  if (stress) m.stress = {sums.xx / area, sums.yy / area, sums.xy / area};
  m.elastic_energy = sums.energy;
  return m;
}

}  // namespace shakedown::dem
