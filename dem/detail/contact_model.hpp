#pragma once
/// @file
/// The contact model of the step, written once (docs/dem.md, "Contact model"): the frame and
/// relative motion of a disk pair, its elastic normal force under either law, the clipped
/// normal and the tangential force, and the disk–wall contact. The step, contact_force,
/// elastic_energy, internal_stress and wall_contacts all use these. Header-only and inline
/// so that the step's loops inline them.

#include <algorithm>
#include <cmath>

#include "dem/detail/contact_law.hpp"
#include "dem/detail/simd.hpp"
#include "dem/kernel/system.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem::contact {

/// Frame and relative motion of an overlapping pair (i, j), from i's and j's state:
/// n points from j to i, t = z × n. The lever factor s/(r_i + r_j) places the contact point
/// on the branch vector in the ratio of the radii, so the pair's forces act at one point
/// (angular momentum is conserved exactly) and gears with r_i ω_i = −r_j ω_j roll without
/// slip; for touching disks the levers are the radii.
template <class T>
struct PairFrameOf {
  T s, inv_s;  ///< centre distance and its reciprocal
  T nx, ny, tx, ty;
  T lever;      ///< s / (r_i + r_j)
  T inv_reach;  ///< 1 / (r_i + r_j)
  T vn, vt;     ///< contact velocity of i relative to j along n and t
};
using PairFrame = PairFrameOf<double>;

/// The frame's geometry (every member but vn, vt) from the branch vector (rx, ry) =
/// x_i − x_j, s2 = |r|² and reach = r_i + r_j: what the step's forces and the contacts'
/// stress (contact_measures.cpp) share, so that the stress takes the step's normals and
/// elastic-force formulas at the current state. Generic in T like pair_frame.
template <class T>
[[gnu::always_inline]] inline PairFrameOf<T> pair_geometry(T rx, T ry, T s2, T reach) {
  PairFrameOf<T> f;
  f.s = simd::sqrt(s2);
  // One division for 1/s and s/(r_i + r_j): it sits on the critical path of the pair.
  const T inv = 1.0 / (f.s * reach);
  f.inv_s = reach * inv;
  f.nx = rx * f.inv_s;
  f.ny = ry * f.inv_s;
  f.tx = -f.ny;
  f.ty = f.nx;
  f.inv_reach = f.s * inv;
  f.lever = s2 * inv;
  f.vn = f.vt = T{};
  return f;
}

/// The frame from the branch vector (rx, ry) = x_i − x_j, s2 = |r|², reach = r_i + r_j and
/// the two disks' radii, spins and velocities. Generic in T (double, or simd::Vd for four
/// pairs at once in the step's pair kernel).
template <class T>
[[gnu::always_inline]] inline PairFrameOf<T> pair_frame(T rx, T ry, T s2, T reach, T ri, T rj, T wi,
                                                        T wj, T vxi, T vxj, T vyi, T vyj) {
  PairFrameOf<T> f = pair_geometry(rx, ry, s2, reach);
  const T spin = (ri * wi + rj * wj) * f.lever;
  const T vcx = vxi - vxj - spin * f.tx, vcy = vyi - vyj - spin * f.ty;
  f.vn = vcx * f.nx + vcy * f.ny;
  f.vt = vcx * f.tx + vcy * f.ty;
  return f;
}

/// The same for disks i, j of `p`, Particles or a view of its arrays (anything with x, y,
/// vx, vy, w, radius indexable by disk).
template <class Disks>
inline PairFrame pair_frame(const Disks& p, std::int64_t i, std::int64_t j, double rx, double ry,
                            double s2, double reach) {
  return pair_frame(rx, ry, s2, reach, p.radius[i], p.radius[j], p.w[i], p.w[j], p.vx[i], p.vx[j],
                    p.vy[i], p.vy[j]);
}

/// Elastic normal force of a pair at centre distance s < r_i + r_j [force/thickness]; the
/// reciprocals are those the step already has (no division). Overlap area:
/// k_n A / (2 (r_i + r_j)); linear: k_n δ.
/// The two laws apart, generic in T like pair_frame: k_n δ, and k_n A / (2 (r_i + r_j)) of
/// the lens area A.
template <class T>
[[gnu::always_inline]] inline T linear_normal(double k_n, T ri, T rj, T s) {
  return k_n * (ri + rj - s);
}
template <class T>
[[gnu::always_inline]] inline T area_normal(double k_n, T inv_reach, T area) {
  return 0.5 * k_n * inv_reach * area;
}

template <NormalLaw L>
inline double elastic_normal(double k_n, double ri, double rj, double s, double inv_ri,
                             double inv_rj, double inv_s, double inv_reach) {
  if constexpr (L == NormalLaw::overlap_area) {
    return area_normal(k_n, inv_reach, overlap_area(ri, rj, s, inv_ri, inv_rj, inv_s));
  } else {
    (void)inv_ri, (void)inv_rj, (void)inv_s, (void)inv_reach;
    return linear_normal(k_n, ri, rj, s);
  }
}

/// The same with the law chosen at run time (System::contact_force), from the disks'
/// reciprocals and the pair frame's, as the step computes it.
inline double elastic_normal(NormalLaw law, double k_n, double ri, double rj, double s,
                             double inv_ri, double inv_rj, double inv_s, double inv_reach) {
  return law == NormalLaw::overlap_area
             ? elastic_normal<NormalLaw::overlap_area>(k_n, ri, rj, s, inv_ri, inv_rj, inv_s,
                                                       inv_reach)
             : elastic_normal<NormalLaw::linear>(k_n, ri, rj, s, inv_ri, inv_rj, inv_s, inv_reach);
}

/// Total normal force: elastic minus damping on the approach, clipped at `floor` (0, or −∞
/// when the scene allows attraction). Generic in T, like pair_frame.
template <class T>
[[gnu::always_inline]] inline T normal_force(T f_elastic, T damping, T vn, double floor) {
  return simd::max(f_elastic - damping * vn, simd::broadcast<T>(floor));
}

/// Tangential force of a spring ξ with damping (the spring term only with friction).
template <class T>
[[gnu::always_inline]] inline T tangential_force(double k_t, T xi, T damping, T vt) {
  return -k_t * xi - damping * vt;
}

/// Elastic energy stored in a pair's normal contact [energy/thickness].
inline double normal_energy(NormalLaw law, double k_n, double ri, double rj, double s) {
  return law == NormalLaw::overlap_area ? overlap_area_energy(k_n, ri, rj, s)
                                        : linear_energy(k_n, ri, rj, s);
}

/// The four frictionless walls seen from one disk: left x = 0, right x = x_right, bottom
/// y = 0, top y = y_top, in that order.
enum Wall : int { kLeft = 0, kRight = 1, kBottom = 2, kTop = 3 };

/// Calls f(wall, axis, push, gap) for each wall the disk of radius r at (x, y) overlaps:
/// axis 0 = x, 1 = y; push = ±1, the direction in which the wall pushes the disk; gap = the
/// centre–wall distance (< r), which is also the lever of the wall force about the centre.
template <class F>
inline void for_each_wall_overlap(double x, double y, double r, double x_right, double y_top,
                                  F&& f) {
  if (x < r) f(kLeft, 0, 1.0, x);
  if (x_right - x < r) f(kRight, 0, -1.0, x_right - x);
  if (y < r) f(kBottom, 1, 1.0, y);
  if (y_top - y < r) f(kTop, 1, -1.0, y_top - y);
}

/// Elastic disk–wall force k_n (r − gap) [force/thickness]. Generic in T (a double, or a
/// simd::Vd of four disks: the step's four-disk correction).
template <class T>
[[gnu::always_inline]] inline T wall_elastic(double k_n, T r, T gap) {
  return k_n * (r - gap);
}

/// Disk–wall force along the wall's push: elastic plus ν m_i times the approach velocity
/// (the disk's velocity towards the wall minus the wall's), clipped like a disk contact's.
/// Generic in T like wall_elastic (simd::max is std::max lane by lane).
template <class T>
[[gnu::always_inline]] inline T wall_force(double k_n, T nu_m, T r, T gap, T approach,
                                           double floor) {
  return simd::max(wall_elastic(k_n, r, gap) + nu_m * approach, simd::broadcast<T>(floor));
}

}  // namespace shakedown::dem::contact
