#pragma once
/// @file
/// Internal to system_step.cpp: the integrators' per-disk arithmetic of a step (docs/dem.md,
/// "The time step"): Gear's and velocity Verlet's predictors and Gear's corrector, and
/// stage 3, the walls, field and correction of a disk whose force sum is complete, one disk
/// at a time (correct_disk) or, under velocity Verlet, four (correct_four, correct_disks).
/// Every function here that takes a simd::Vd is always inlined (system_step.cpp, "Both
/// kernels are the one body").

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "dem/detail/contact_model.hpp"
#include "dem/detail/pair_kernel.hpp"
#include "dem/detail/simd.hpp"
#include "dem/detail/system_step.hpp"
#include "dem/kernel/system.hpp"

namespace shakedown::dem::detail {

// Gear's fifth-order corrector for second-order equations with velocity-dependent forces
// (Gear 1971; Allen & Tildesley, App. E): 3/20 instead of 3/16 for the position term.
constexpr double kGear0 = 3.0 / 20.0;
constexpr double kGear1 = 251.0 / 360.0;
constexpr double kGear3 = 11.0 / 18.0;
constexpr double kGear4 = 1.0 / 6.0;
constexpr double kGear5 = 1.0 / 60.0;

/// Taylor predictor of one degree of freedom with derivatives (x, v, a, b, c, e), in
/// Horner form on local copies: the values are loaded once and stored once, so the
/// compiler need not assume that the arrays alias and the chains of different degrees
/// of freedom overlap.
struct GearPredictor {
  double dt, h2, h3, h4, h5;  // dt, dt/2 … dt/5
  explicit GearPredictor(double step)
      : dt(step), h2(step / 2.0), h3(step / 3.0), h4(step / 4.0), h5(step / 5.0) {}
  inline void apply(double& x, double& v, double& a, double& b, double& c, double e) const {
    const double x0 = x, v0 = v, a0 = a, b0 = b, c0 = c;
    x = x0 + dt * (v0 + h2 * (a0 + h3 * (b0 + h4 * (c0 + h5 * e))));
    v = v0 + dt * (a0 + h2 * (b0 + h3 * (c0 + h4 * e)));
    a = a0 + dt * (b0 + h2 * (c0 + h3 * e));
    b = b0 + dt * (c0 + h2 * e);
    c = c0 + dt * e;
  }
  /// The same without the position (rotation: the angle is not tracked).
  inline void apply_rate(double& v, double& a, double& b, double& c, double e) const {
    const double v0 = v, a0 = a, b0 = b, c0 = c;
    v = v0 + dt * (a0 + h2 * (b0 + h3 * (c0 + h4 * e)));
    a = a0 + dt * (b0 + h2 * (c0 + h3 * e));
    b = b0 + dt * (c0 + h2 * e);
    c = c0 + dt * e;
  }
};

/// Velocity Verlet's predictor: x + (v + dt/2 a) dt and v + dt a. The one expression of the
/// disks' separate pass, of their prediction in the corrector pass and of the walls, so
/// that the passes give the same bits.
struct VerletPredictor {
  double dt;
  /// Generic in T (a double, or simd::Vd for four disks: correct_four).
  template <class T>
  [[nodiscard, gnu::always_inline]] T position(T x, T v, T a) const {
    return x + (v + 0.5 * dt * a) * dt;
  }
  template <class T>
  [[nodiscard, gnu::always_inline]] T velocity(T v, T a) const {
    return v + dt * a;
  }
};

/// Gear corrector given the computed acceleration; the error is computed − predicted.
struct GearCorrector {
  double cx, cv, cb, cc, ce;
  explicit GearCorrector(double dt)
      : cx(kGear0 * dt * dt / 2.0),
        cv(kGear1 * dt / 2.0),
        cb(kGear3 * 3.0 / dt),
        cc(kGear4 * 12.0 / (dt * dt)),
        ce(kGear5 * 60.0 / (dt * dt * dt)) {}
  inline void apply(double& x, double& v, double& a, double& b, double& c, double& e,
                    double a_new) const {
    const double da = a_new - a;
    x += cx * da;
    v += cv * da;
    a = a_new;
    b += cb * da;
    c += cc * da;
    e += ce * da;
  }
  inline void apply_rate(double& v, double& a, double& b, double& c, double& e,
                         double a_new) const {
    const double da = a_new - a;
    v += cv * da;
    a = a_new;
    b += cb * da;
    c += cc * da;
    e += ce * da;
  }
};

// ---- 3. Per disk: walls, field, correction ---------------------------------------------

/// Walls, field and correction of disk i whose force sum is complete. The reactions on the
/// moving walls are appended to `reactions` (disk order). Velocity Verlet: raises
/// `max_disp2` to the next prediction's squared displacement (a local of the caller, so that
/// the running maximum stays in a register).
template <IntegratorKind I, bool Field, bool Ledger>
[[gnu::always_inline]] inline void correct_disk(const detail::StepContext& c,
                                                const detail::DiskView& p, std::int64_t i,
                                                detail::ForceSum sum,
                                                std::vector<std::array<double, 2>>& reactions,
                                                detail::StepTally& tally, double& max_disp2) {
  double fx = sum.fx, fy = sum.fy;
  const double r = p.radius[i], mi = p.mass[i];
  const double xi = p.x[i], yi = p.y[i];
  const double nu_m = c.nu * mi;
  double on_right = 0.0, on_top = 0.0;
  contact::for_each_wall_overlap(
      xi, yi, r, c.x_right, c.y_top, [&](int wall, int axis, double push, double gap) {
        const double v = axis == 0 ? p.vx[i] : p.vy[i];
        const double v_wall =
            wall == contact::kRight ? c.v_right : (wall == contact::kTop ? c.v_top : 0.0);
        const double approach = -push * (v - v_wall);
        const double force = contact::wall_force(c.k_n, nu_m, r, gap, approach, c.f_floor);
        (axis == 0 ? fx : fy) += push * force;
        if (wall == contact::kRight) on_right = force;
        if (wall == contact::kTop) on_top = force;
        if constexpr (Ledger)
          tally.wall_visc += (force - contact::wall_elastic(c.k_n, r, gap)) * approach * c.dt;
      });
  if (on_right != 0.0 || on_top != 0.0) reactions.push_back({on_right, on_top});
  if constexpr (Field) {
    fx += mi * c.field * (c.x_cm - xi);
    fy += mi * c.field * (c.y_cm - yi);
  }
  const double ax = fx * p.inv_mass[i], ay = fy * p.inv_mass[i];
  const double aw = -r * sum.torque * p.inv_inertia[i];
  if (!std::isfinite(ax + ay + aw)) {
    tally.failed_particle = std::min<std::int64_t>(tally.failed_particle, i);
    tally.particle_kind = std::max<int>(tally.particle_kind, detail::kNotFinite);
  } else if (!(xi >= 0.0 && xi <= c.x_right && yi >= 0.0 && yi <= c.y_top)) {
    tally.failed_particle = std::min<std::int64_t>(tally.failed_particle, i);
    tally.particle_kind = std::max<int>(tally.particle_kind, detail::kOutsideWalls);
  }
  if constexpr (I == IntegratorKind::gear5) {
    const GearCorrector gear(c.dt);
    gear.apply(p.x[i], p.vx[i], p.ax[i], p.bx[i], p.cx[i], p.ex[i], ax);
    gear.apply(p.y[i], p.vy[i], p.ay[i], p.by[i], p.cy[i], p.ey[i], ay);
    gear.apply_rate(p.w[i], p.aw[i], p.bw[i], p.cw[i], p.ew[i], aw);
  } else {
    // Correct the velocities (the state after the step), then predict the next step right
    // away: no later row of this step reads disk i (the file's head), so the pass that
    // corrects it can also move it on, and the next step needs no pass of its own.
    const double vx = p.vx[i] + 0.5 * c.dt * (ax - p.ax[i]);
    const double vy = p.vy[i] + 0.5 * c.dt * (ay - p.ay[i]);
    const double w = p.w[i] + 0.5 * c.dt * (aw - p.aw[i]);
    p.done_vx[i] = vx;
    p.done_vy[i] = vy;
    p.done_w[i] = w;
    p.ax[i] = ax;
    p.ay[i] = ay;
    p.aw[i] = aw;
    if (!c.predict_next) return;
    const VerletPredictor verlet{c.dt};
    const double x_next = verlet.position(xi, vx, ax), y_next = verlet.position(yi, vy, ay);
    p.next_x[i] = x_next;
    p.next_y[i] = y_next;
    p.vx[i] = verlet.velocity(vx, ax);
    p.vy[i] = verlet.velocity(vy, ay);
    p.w[i] = verlet.velocity(w, aw);
    const double ux = x_next - p.x_at_build[i], uy = y_next - p.y_at_build[i];
    max_disp2 = std::max(max_disp2, ux * ux + uy * uy);
  }
}

/// correct_disk for velocity Verlet and the four disks i … i + 3, four lanes at a time: the
/// same operations lane by lane, so the same bits, and the wall reactions and losses in the
/// same order. Returns false, having written nothing, when one of them fails a check (a force
/// not finite, a centre outside the box); the caller then corrects the four one by one,
/// which reports it.
template <bool Field, bool Ledger>
[[gnu::always_inline]] inline bool correct_four(const detail::StepContext& c,
                                                const detail::DiskView& p, std::int64_t i,
                                                const detail::ForceSum* sums,
                                                std::vector<std::array<double, 2>>& reactions,
                                                detail::StepTally& tally, double& max_disp2) {
  using simd::Vd;
  using simd::Vm;
  const Vd x = simd::load(p.x + i), y = simd::load(p.y + i), r = simd::load(p.radius + i);
  const detail::ForceSum* s = sums + i;
  Vd fx = {s[0].fx, s[1].fx, s[2].fx, s[3].fx}, fy = {s[0].fy, s[1].fy, s[2].fy, s[3].fy};
  const Vd torque = {s[0].torque, s[1].torque, s[2].torque, s[3].torque};
  // The walls of contact::for_each_wall_overlap, in its order: left, right, bottom, top.
  const Vd gap[4] = {x, c.x_right - x, y, c.y_top - y};
  Vm touches[4];
  for (int wall = 0; wall < 4; ++wall) touches[wall] = gap[wall] < r;
  Vd on_right{}, on_top{}, wall_visc[4];
  const bool walls = simd::any(touches[0] | touches[1] | touches[2] | touches[3]);
  if (walls) {
    const Vd vx_step = simd::load(p.vx + i), vy_step = simd::load(p.vy + i);
    const Vd nu_m = c.nu * simd::load(p.mass + i);
    for (int wall = 0; wall < 4; ++wall) {
      const bool x_axis = wall == contact::kLeft || wall == contact::kRight;
      const double push = wall == contact::kLeft || wall == contact::kBottom ? 1.0 : -1.0;
      const double v_wall =
          wall == contact::kRight ? c.v_right : (wall == contact::kTop ? c.v_top : 0.0);
      const Vd approach = -push * ((x_axis ? vx_step : vy_step) - v_wall);
      const Vd elastic = contact::wall_elastic(c.k_n, r, gap[wall]);
      const Vd force = contact::wall_force(c.k_n, nu_m, r, gap[wall], approach, c.f_floor);
      Vd& sum = x_axis ? fx : fy;
      sum = simd::select(touches[wall], sum + push * force, sum);
      if (wall == contact::kRight) on_right = simd::select(touches[wall], force, Vd{});
      if (wall == contact::kTop) on_top = simd::select(touches[wall], force, Vd{});
      if constexpr (Ledger) wall_visc[wall] = (force - elastic) * approach * c.dt;
    }
  }
  if constexpr (Field) {
    const Vd mi = simd::load(p.mass + i);
    fx += mi * c.field * (c.x_cm - x);
    fy += mi * c.field * (c.y_cm - y);
  }
  const Vd inv_mass = simd::load(p.inv_mass + i);
  const Vd ax = fx * inv_mass, ay = fy * inv_mass;
  const Vd aw = -r * torque * simd::load(p.inv_inertia + i);
  // Finite: |v| ≤ the largest double, false for ±∞ and NaN, as std::isfinite.
  const Vm finite = simd::abs(ax + ay + aw) <= std::numeric_limits<double>::max();
  const Vm inside = (x >= 0.0) & (x <= c.x_right) & (y >= 0.0) & (y <= c.y_top);
  if (simd::any(~finite | ~inside)) return false;
  if (walls) {
    for (int l = 0; l < simd::kLanes; ++l) {
      if constexpr (Ledger)
        for (int wall = 0; wall < 4; ++wall)
          if (touches[wall][l] != 0) tally.wall_visc += wall_visc[wall][l];
      if (on_right[l] != 0.0 || on_top[l] != 0.0) reactions.push_back({on_right[l], on_top[l]});
    }
  }
  const Vd vx = simd::load(p.vx + i) + 0.5 * c.dt * (ax - simd::load(p.ax + i));
  const Vd vy = simd::load(p.vy + i) + 0.5 * c.dt * (ay - simd::load(p.ay + i));
  const Vd w = simd::load(p.w + i) + 0.5 * c.dt * (aw - simd::load(p.aw + i));
  simd::store(p.done_vx + i, vx);
  simd::store(p.done_vy + i, vy);
  simd::store(p.done_w + i, w);
  simd::store(p.ax + i, ax);
  simd::store(p.ay + i, ay);
  simd::store(p.aw + i, aw);
  if (!c.predict_next) return true;
  const VerletPredictor verlet{c.dt};
  const Vd x_next = verlet.position(x, vx, ax), y_next = verlet.position(y, vy, ay);
  simd::store(p.next_x + i, x_next);
  simd::store(p.next_y + i, y_next);
  simd::store(p.vx + i, verlet.velocity(vx, ax));
  simd::store(p.vy + i, verlet.velocity(vy, ay));
  simd::store(p.w + i, verlet.velocity(w, aw));
  const Vd ux = x_next - simd::load(p.x_at_build + i), uy = y_next - simd::load(p.y_at_build + i);
  const Vd d2 = ux * ux + uy * uy;
  for (int l = 0; l < simd::kLanes; ++l) max_disp2 = std::max(max_disp2, d2[l]);
  return true;
}

/// Corrects the disks from `from` on whose sums are complete (those before `complete`), in
/// disk order: under velocity Verlet, whole aligned groups of four at a time (correct_four),
/// so a disk takes the same path, and gets the same bits even where the build contracts to
/// FMA, whichever batch or block it is in (blocks begin at multiples of four,
/// partition_blocks); the rest one by one. With `complete` short of the block's end, a group
/// not yet complete waits for the next batch. Returns the first disk not corrected.
template <IntegratorKind I, bool Field, bool Ledger, bool Wide>
[[gnu::always_inline]] inline std::int64_t correct_disks(
    const detail::StepContext& c, const detail::DiskView& p, std::int64_t from,
    std::int64_t complete, bool block_end, detail::ForceSum* sums,
    std::vector<std::array<double, 2>>& reactions, detail::StepTally& tally, double& max_disp2) {
  auto one = [&](std::int64_t i) __attribute__((always_inline)) {
    const detail::ForceSum own = sums[i];
    sums[i] = detail::ForceSum{};  // zero for the next step
    correct_disk<I, Field, Ledger>(c, p, i, own, reactions, tally, max_disp2);
  };
  if constexpr (Wide && I == IntegratorKind::velocity_verlet) {
    for (; from + simd::kLanes <= complete; from += simd::kLanes) {
      if (correct_four<Field, Ledger>(c, p, from, sums, reactions, tally, max_disp2)) {
        for (int l = 0; l < simd::kLanes; ++l) sums[from + l] = detail::ForceSum{};
      } else {
        for (int l = 0; l < simd::kLanes; ++l) one(from + l);
      }
    }
    if (!block_end) return from;
  }
  for (; from < complete; ++from) one(from);
  return from;
}

}  // namespace shakedown::dem::detail
