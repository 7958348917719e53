#pragma once
/// @file
/// Internal to system_step.cpp: the pair forces of a run of pairs, four pairs at a time
/// (docs/dem.md, "The time step"). A group of four pairs is loaded lane by lane (the disks'
/// data by index), computed with no branch in simd::Vd, and stored; a pair that does not
/// overlap is computed too and its results masked off (most listed pairs overlap, ~80 % in
/// a dense packing). The rare lanes that need the general lens-area formula, or whose
/// centre lies inside the other disk, are finished one by one.
///
/// Each lane performs the IEEE operations the scalar contact model (contact_model.hpp)
/// performs, in its order: a pair's force is the same bits whichever lane, group or kernel
/// (SSE2, AVX2 with FMA, or AVX-512) computed it, so the thread count and the instruction set do
/// not change the trajectory. The default build compiles the kernels with -ffp-contract=off, and
/// the only fused multiply–adds are the lens polynomial's explicit ones (simd::fma, rounded
/// once with or without the instruction); a -march=native build lets GCC contract, the same
/// way in every call of this one body.

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "dem/detail/contact_model.hpp"
#include "dem/detail/simd.hpp"
#include "dem/detail/system_step.hpp"
#include "dem/kernel/system.hpp"

namespace shakedown::dem::detail {

/// Raw pointers to the arrays the force and correction stages touch, taken once per block.
/// Through the vectors themselves the compiler would reload every data pointer after each
/// byte store (an unsigned char may alias anything), several loads per pair.
///
/// x, y, vx, vy, w are the disks at t + dt as predicted: the pair forces are computed there.
/// Outside a fused step they are the state's own arrays, corrected in place (done_… and
/// next_… then point to them too). In a fused step (velocity Verlet predicting in the
/// corrector pass, System::fuse_prediction_) the corrector writes the velocities after the
/// step to done_vx, done_vy, done_w and predicts the next step: velocities in place,
/// positions to next_x, next_y (the step then swaps them with the state's positions).
struct DiskView {
  double *x, *y, *vx, *vy, *w, *ax, *ay, *aw;
  double *bx, *by, *bw, *cx, *cy, *cw, *ex, *ey, *ew;
  double *done_vx, *done_vy, *done_w, *next_x, *next_y;
  const double *x_at_build, *y_at_build;
  const double *radius, *inv_radius, *mass, *inv_mass, *inv_inertia;
  /// The state `p`, the step's predicted disks (px … pw: p's own arrays under Gear) and the
  /// positions of the list's last build (System::step_disks).
  DiskView(Particles& p, std::vector<double>& px, std::vector<double>& py, std::vector<double>& pvx,
           std::vector<double>& pvy, std::vector<double>& pw, const std::vector<double>& x_build,
           const std::vector<double>& y_build)
      : x(px.data()),
        y(py.data()),
        vx(pvx.data()),
        vy(pvy.data()),
        w(pw.data()),
        ax(p.ax.data()),
        ay(p.ay.data()),
        aw(p.aw.data()),
        bx(p.bx.data()),
        by(p.by.data()),
        bw(p.bw.data()),
        cx(p.cx.data()),
        cy(p.cy.data()),
        cw(p.cw.data()),
        ex(p.ex.data()),
        ey(p.ey.data()),
        ew(p.ew.data()),
        done_vx(p.vx.data()),
        done_vy(p.vy.data()),
        done_w(p.w.data()),
        next_x(p.x.data()),
        next_y(p.y.data()),
        x_at_build(x_build.data()),
        y_at_build(y_build.data()),
        radius(p.radius.data()),
        inv_radius(p.inv_radius.data()),
        mass(p.mass.data()),
        inv_mass(p.inv_mass.data()),
        inv_inertia(p.inv_inertia.data()) {}
};

struct PairView {
  const std::int32_t *first, *second;
  const double* damping;
  double *xi, *vt_last;
  std::uint8_t *touching, *sliding;
  explicit PairView(PairList& q)
      : first(q.first.data()),
        second(q.second.data()),
        damping(q.damping.data()),
        xi(q.xi.data()),
        vt_last(q.vt_last.data()),
        touching(q.touching.data()),
        sliding(q.sliding.data()) {}
};

/// Where the pair kernel writes lane l's results: fx[l], fy[l], … (PairForces' arrays,
/// from the first pair of the run).
struct PairOut {
  double *fx = nullptr, *fy = nullptr, *torque = nullptr, *fric = nullptr, *visc = nullptr;
  PairOut() = default;
  PairOut(PairForces& f, std::int64_t offset)
      : fx(f.fx.data() + offset),
        fy(f.fy.data() + offset),
        torque(f.torque.data() + offset),
        fric(f.fric.data() + offset),
        visc(f.visc.data() + offset) {}
};

/// Which pairs a run holds: k0, k0 + 1, … (a batch of whole rows), or list[0], list[1], …
/// (the cross pairs of a block).
struct PairRun {
  std::int64_t k0 = 0;
  const std::int64_t* list = nullptr;
  std::int64_t count = 0;
};

/// One group of up to four pairs, lanes 0 … valid − 1 (a short group repeats its last pair
/// in the remaining lanes, whose results are not stored). Advances each pair's spring and
/// contact flags, writes its force (zero if it does not overlap) and, with the ledger, its
/// losses, and counts into the lane counters and `tally`. NarrowFlags: the kernel has a
/// narrowing move (AVX-512) for the pairs' byte flags.
template <IntegratorKind I, NormalLaw L, bool Friction, bool Ledger, bool Contiguous, bool Full,
          bool NarrowFlags>
[[gnu::always_inline]] inline void pair_group(const StepContext& c, const DiskView& p,
                                              const PairView& q, const PairRun& run,
                                              std::int64_t l0, int valid, const PairOut& out,
                                              simd::Vm (&counts)[4], StepTally& tally) {
  using simd::Vd;
  using simd::Vm;
  std::int64_t lane[simd::kLanes], k[simd::kLanes];
  std::int32_t i[simd::kLanes], j[simd::kLanes];
  simd::group_lanes(l0, Full ? simd::kLanes : valid, lane);
  for (int l = 0; l < simd::kLanes; ++l) {
    k[l] = Contiguous ? run.k0 + lane[l] : run.list[lane[l]];
    i[l] = q.first[k[l]];
    j[l] = q.second[k[l]];
  }
  Vm live = Vm{} - 1;
  if constexpr (!Full) live = Vm{0, 1, 2, 3} < valid;
  const Vd ri = simd::gather(p.radius, i), rj = simd::gather(p.radius, j);
  const Vd rx = simd::gather(p.x, i) - simd::gather(p.x, j);
  const Vd ry = simd::gather(p.y, i) - simd::gather(p.y, j);
  const Vd s2 = rx * rx + ry * ry, reach = ri + rj;
  // Written as the negation, so that a NaN position counts as a contact (and its force is
  // reported as not finite) instead of vanishing.
  const Vm touch = ~(s2 >= reach * reach);
  const Vm was_in = simd::flags(q.touching, k);
  const Vd xi_old = Contiguous && Full ? simd::load(q.xi + k[0]) : simd::gather(q.xi, k);
  const Vd damping = Contiguous && Full ? simd::load(q.damping + k[0]) : simd::gather(q.damping, k);

  const contact::PairFrameOf<Vd> g = contact::pair_frame(
      rx, ry, s2, reach, ri, rj, simd::gather(p.w, i), simd::gather(p.w, j), simd::gather(p.vx, i),
      simd::gather(p.vx, j), simd::gather(p.vy, i), simd::gather(p.vy, j));
  // A centre inside the other disk (s < max(r_i, r_j) implies overlap).
  const Vm inside = touch & live & (g.s < simd::max(ri, rj));
  if (simd::any(inside)) [[unlikely]] {
    for (int l = 0; l < simd::kLanes; ++l)
      if (inside[l] != 0) tally.failed_pair = std::min(tally.failed_pair, k[l]);
  }

  Vd f_elastic;
  if constexpr (L == NormalLaw::overlap_area) {
    const Vd inv_ri = simd::gather(p.inv_radius, i), inv_rj = simd::gather(p.inv_radius, j);
    const LensChord<Vd> lens = lens_chord(ri, rj, g.s, inv_ri, inv_rj, g.inv_s);
    Vd area = c.fused_polynomial ? lens_area<true>(lens) : lens_area<false>(lens);
    // The general formula where the polynomial does not fit, for the touching pairs only
    // (the others' areas are masked off).
    overlap_area_in_lanes(area, touch & ~lens.fits, ri, rj, g.s, inv_ri, inv_rj, g.inv_s);
    f_elastic = contact::area_normal(c.k_n, g.inv_reach, area);
  } else {
    f_elastic = contact::linear_normal(c.k_n, ri, rj, g.s);
  }
  const Vd f_normal = contact::normal_force(f_elastic, damping, g.vn, c.f_floor);

  Vd f_tangent, xi_new, fric{}, vt_new{};
  // The sliding flag to store: set by the Coulomb clip of a contact with friction, else
  // clear. A pair that is not touching never has it (it is set only for touching pairs,
  // false for pairs new to the list and for springs restored from a packing; a checkpoint
  // resumes only the scene that wrote it), and without friction no pair has it, so this is
  // the scalar step's "set while touching, cleared on opening, else left".
  Vm slides{};
  if constexpr (Friction) {
    // ξ is integrated to second order: with Gear by the trapezoidal rule between the last
    // and the predicted tangential velocity, with Verlet by the half-step velocity
    // v_t − ½ dt a_t (old accelerations). The end-of-step velocity alone (rectangle rule)
    // would make both integrators first order (bench/accuracy).
    Vd vt_step;
    if constexpr (I == IntegratorKind::gear5) {
      const Vd vt_last =
          Contiguous && Full ? simd::load(q.vt_last + k[0]) : simd::gather(q.vt_last, k);
      vt_step = simd::select(was_in, 0.5 * (vt_last + g.vt), g.vt);
      vt_new = simd::select(touch, g.vt, vt_last);
    } else {
      const Vd at = (simd::gather(p.ax, i) - simd::gather(p.ax, j)) * g.tx +
                    (simd::gather(p.ay, i) - simd::gather(p.ay, j)) * g.ty -
                    (ri * simd::gather(p.aw, i) + rj * simd::gather(p.aw, j)) * g.lever;
      vt_step = g.vt - 0.5 * c.dt * at;
    }
    const Vd trial = xi_old + vt_step * c.dt;
    // Coulomb: the spring is clipped at μ f_n / k_t with the sign of the trial.
    const Vd limit = c.mu_over_k_t * f_elastic;
    const Vd xi = simd::clamp(trial, -limit, limit);
    slides = touch & (simd::abs(trial) > limit);
    // Opening: the spring is released (and its energy lost).
    xi_new = simd::select(touch, xi, simd::select(was_in, Vd{}, xi_old));
    if constexpr (Ledger) {
      // Work of the mean spring force over the step, ½k_t(ξ_old + ξ)(ξ* − ξ_old), minus
      // the change of stored energy: exact Coulomb dissipation for steady sliding, zero
      // for a sticking step (consistent with the trapezoidal work of the integrator).
      fric = simd::select(touch, 0.5 * c.k_t * (xi_old + xi) * (trial - xi),
                          simd::select(was_in, 0.5 * c.k_t * xi_old * xi_old, Vd{}));
    }
    f_tangent = contact::tangential_force(c.k_t, xi, damping, g.vt);
  } else {
    f_tangent = -damping * g.vt;
    // Without friction a spring keeps its ξ (a packing prepared with friction may bring
    // some) until its contact opens, which releases it, as with friction.
    xi_new = simd::select(~touch & was_in, Vd{}, xi_old);
  }
  Vd visc{};
  if constexpr (Ledger) {
    const Vd viscous_normal = f_normal - f_elastic;
    const Vd viscous_tangent = f_tangent - (Friction ? -c.k_t * xi_new : Vd{});
    visc = simd::select(touch, (viscous_normal * g.vn + viscous_tangent * g.vt) * c.dt, Vd{});
  }
  // Torque on disk i is −r_i × torque (see PairFrame).
  const Vd fx = simd::select(touch, f_normal * g.nx + f_tangent * g.tx, Vd{});
  const Vd fy = simd::select(touch, f_normal * g.ny + f_tangent * g.ty, Vd{});
  const Vd torque = simd::select(touch, f_tangent * g.lever, Vd{});

  counts[0] -= touch & live;            // contacts
  counts[1] -= touch & ~was_in & live;  // made
  counts[2] -= ~touch & was_in & live;  // broken
  if constexpr (Friction) counts[3] -= slides & live;

  if constexpr (Full) {
    simd::store(out.fx + l0, fx);
    simd::store(out.fy + l0, fy);
    simd::store(out.torque + l0, torque);
    if constexpr (Ledger) {
      simd::store(out.fric + l0, fric);
      simd::store(out.visc + l0, visc);
    }
  }
  if constexpr (Contiguous && Full) {
    if constexpr (NarrowFlags) {
      // The flags as 0/1 bytes, narrowed from the lane masks as one vector (one vpmovqb).
      // Written lane by lane, GCC 12's SLP vectoriser turns the loop into a vector select
      // that it then fails to expand for an AVX-512VL target (an internal compiler error).
      // Without AVX-512 the conversion is eight scalar moves, slower than the loop.
      using Bytes = std::uint8_t __attribute__((vector_size(4)));
      const Bytes touching = __builtin_convertvector(-touch, Bytes);
      const Bytes sliding = __builtin_convertvector(-slides, Bytes);
      std::memcpy(q.touching + k[0], &touching, sizeof touching);
      std::memcpy(q.sliding + k[0], &sliding, sizeof sliding);
    } else {
      std::uint8_t touching[simd::kLanes], sliding[simd::kLanes];
      for (int l = 0; l < simd::kLanes; ++l) {
        touching[l] = touch[l] != 0;
        sliding[l] = slides[l] != 0;
      }
      std::memcpy(q.touching + k[0], touching, sizeof touching);
      std::memcpy(q.sliding + k[0], sliding, sizeof sliding);
    }
    simd::store(q.xi + k[0], xi_new);
    if constexpr (Friction && I == IntegratorKind::gear5) simd::store(q.vt_last + k[0], vt_new);
  } else {
    for (int l = 0; l < valid; ++l) {
      if constexpr (!Full) {
        out.fx[l0 + l] = fx[l];
        out.fy[l0 + l] = fy[l];
        out.torque[l0 + l] = torque[l];
        if constexpr (Ledger) {
          out.fric[l0 + l] = fric[l];
          out.visc[l0 + l] = visc[l];
        }
      }
      q.touching[k[l]] = touch[l] != 0;
      q.sliding[k[l]] = slides[l] != 0;
      q.xi[k[l]] = xi_new[l];
      if constexpr (Friction && I == IntegratorKind::gear5) q.vt_last[k[l]] = vt_new[l];
    }
  }
}

/// Forces of the pairs of `run`, lane l of the run into out[l]; counts into `tally`.
template <IntegratorKind I, NormalLaw L, bool Friction, bool Ledger, bool Contiguous,
          bool NarrowFlags = false>
[[gnu::always_inline]] inline void pair_run(const StepContext& c, const DiskView& p,
                                            const PairView& q, const PairRun& run,
                                            const PairOut& out, StepTally& tally) {
  // Local copies: a byte store of the pairs' flags may alias any memory the compiler
  // cannot see the whole of, which would make it reload every pointer and constant after
  // each group's stores.
  const StepContext cl = c;
  const DiskView pl = p;
  const PairView ql = q;
  const PairRun rl = run;
  const PairOut ol = out;
  StepTally tl = tally;
  simd::Vm counts[4] = {};
  std::int64_t l0 = 0;
  for (; l0 + simd::kLanes <= rl.count; l0 += simd::kLanes)
    pair_group<I, L, Friction, Ledger, Contiguous, true, NarrowFlags>(cl, pl, ql, rl, l0,
                                                                      simd::kLanes, ol, counts, tl);
  if (l0 < rl.count)
    pair_group<I, L, Friction, Ledger, Contiguous, false, NarrowFlags>(
        cl, pl, ql, rl, l0, static_cast<int>(rl.count - l0), ol, counts, tl);
  tally = tl;
  std::int64_t* totals[4] = {&tally.contacts, &tally.made, &tally.broken, &tally.sliding};
  for (int t = 0; t < 4; ++t)
    *totals[t] += counts[t][0] + counts[t][1] + counts[t][2] + counts[t][3];
}

}  // namespace shakedown::dem::detail
