/// @file
/// The contacts' internal stress and elastic energy (System::internal_stress,
/// System::elastic_energy, System::contact_measures), in one pass over the pairs.
///
/// Every listed pair is computed four at a time, as the step's pair kernel does (its contact
/// test, frame and elastic-force formulas at the current state: under velocity Verlet, which
/// corrects no position, the stress is that of the elastic forces the step applied), and each
/// contact's terms are added into each sum in pair order, then the walls in disk order: the
/// sums have the bits of one contact after the other through contact_model.hpp.
/// Compiled for AVX2 with FMA besides the baseline, and run on the step's kernel
/// (pair_kernel()): on AVX2 the lens polynomial's fused multiply–adds are instructions, in
/// the baseline each is a call of the C library's fma. The bits are those of the contact
/// model where the library is built with -ffp-contract=off (every build but -march=native,
/// which lets GCC fuse this pass's multiply–adds and the scalar model's differently:
/// SHAKEDOWN_FP_CONTRACT, dem/CMakeLists.txt), as for the step.

#include <algorithm>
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
  const double *x, *y, *radius, *inv_radius, *xi;
  const std::int32_t *first, *second;
  std::size_t pairs;
  double k_n, k_t;
  bool stress, energy;
};

/// The pairs' sums: Σ f_x l_x, Σ f_y l_y, Σ ½ (f_x l_y + f_y l_x) and the stored energy.
struct PairSums {
  double xx = 0.0, yy = 0.0, xy = 0.0, energy = 0.0;
};

/// The sums of the listed pairs, four at a time with no branch per pair (the file's head says
/// whose formulas). Each sum adds the terms in pair order, a contact's energy (normal plus
/// spring) as one term; a pair that does not touch adds an exact zero, so the sums have the
/// bits of the contacts alone, whichever pairs the list holds besides them (any skin).
template <NormalLaw L, bool Fused>
[[gnu::always_inline]] inline PairSums pair_sums(const PassInput& in) {
  using simd::Vd;
  using simd::Vm;
  constexpr int kLanes = simd::kLanes;
  PairSums sums;
  for (std::size_t k0 = 0; k0 < in.pairs; k0 += kLanes) {
    const int valid = static_cast<int>(std::min<std::size_t>(kLanes, in.pairs - k0));
    std::size_t lane[kLanes];
    std::int32_t i[kLanes], j[kLanes];
    simd::group_lanes(k0, valid, lane);
    for (int l = 0; l < kLanes; ++l) {
      i[l] = in.first[lane[l]];
      j[l] = in.second[lane[l]];
    }
    const Vd ri = simd::gather(in.radius, i), rj = simd::gather(in.radius, j);
    const Vd rx = simd::gather(in.x, i) - simd::gather(in.x, j);
    const Vd ry = simd::gather(in.y, i) - simd::gather(in.y, j);
    const Vd s2 = rx * rx + ry * ry, reach = ri + rj;
    // A short group's repeated lanes are not contacts of this group.
    const Vm touch = ~(s2 >= reach * reach) & (Vm{0, 1, 2, 3} < valid);
    const contact::PairFrameOf<Vd> g = contact::pair_geometry(rx, ry, s2, reach);
    const Vd xi = simd::gather(in.xi, lane);
    // The lens area at s: the stress's normal force, and the energy's Radau node at s.
    Vd inv_ri{}, inv_rj{}, area{};
    if constexpr (L == NormalLaw::overlap_area) {
      inv_ri = simd::gather(in.inv_radius, i);
      inv_rj = simd::gather(in.inv_radius, j);
      area = detail::area_at<Fused>(ri, rj, g.s, inv_ri, inv_rj, g.inv_s, touch);
    }
    if (in.stress) {
      Vd fn;
      if constexpr (L == NormalLaw::overlap_area) {
        fn = contact::area_normal(in.k_n, g.inv_reach, area);
      } else {
        fn = contact::linear_normal(in.k_n, ri, rj, g.s);
      }
      const Vd ft = -in.k_t * xi;
      const Vd fx = fn * g.nx + ft * g.tx, fy = fn * g.ny + ft * g.ty;
      const Vd xx = simd::select(touch, fx * rx, Vd{}), yy = simd::select(touch, fy * ry, Vd{});
      const Vd xy = simd::select(touch, 0.5 * (fx * ry + fy * rx), Vd{});
      for (int l = 0; l < kLanes; ++l) {
        sums.xx += xx[l];
        sums.yy += yy[l];
        sums.xy += xy[l];
      }
    }
    if (in.energy) {
      Vd normal;
      if constexpr (L == NormalLaw::overlap_area) {
        // The pairs that do not touch are open lanes here.
        normal = detail::area_energy<Fused>(in.k_n, ri, rj, inv_ri, inv_rj, g.s, area);
      } else {
        normal = linear_energy(in.k_n, ri, rj, g.s);
      }
      const Vd energy = simd::select(touch, normal + 0.5 * in.k_t * xi * xi, Vd{});
      for (int l = 0; l < kLanes; ++l) sums.energy += energy[l];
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
  in.inv_radius = p_.inv_radius.data();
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
