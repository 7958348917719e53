// Densification on the exact integrator (exact_run.hpp; docs/plasticity.md §3), and recall
// fading where the plastic strains need the quadrature mode (§2, §5). Both make the flow feed
// back into the surfaces: densification grows every hardening radius, R_j = R_j⁰ (1 + h ε_c),
// fading scales every recall by f(κ), and ε_c and κ are what the move itself accumulates. Along
// a piece (p, q) = (p_a, q_a) + λ (Δp, Δq), while elements slide in direction s (u_j = s x − R_j
// for an engaged element, w_j = c_j / (1 − ζ_j c_j f(κ) φ_j(u_j))):
//   s du_j = s dx − R_j⁰ h dε_c,   dε_c = D⁺ dκ,   dκ = Σ_j w_j du_j
//   ⇒ dκ/dλ = C s x'(λ) / (1 + h D⁺ B),   C = Σ_j w_j,   B = Σ_j w_j R_j⁰,
// a two-state ODE (ε_c, κ) whose right side is analytic between events. It is solved by the
// Gauss–Legendre collocation of the fading integrator (superconvergent at the end of each
// step, error O(h^{2m})), with every p-dependent integral — ε_v^p, ∫ p dε_v^p, ∫ q dγ^p, the
// dissipation — a quadrature at the same nodes. The step is at most 0.3 of the λ-distance to
// the nearest singularity of the right side (an element's pole, which growth moves past
// saturation; p = 0; the zero of 1 + h D B continued past D = 0), lets κ change by at most
// κ₀/2, and takes as few stages as keep the error of the step below rounding.
//
// The events move with ε_c: element j engages where s x − R_j(ε_c) reaches s α_j, and a kink
// of φ_j is where u_j = s x − R_j(ε_c) reaches it. Since ε_c never decreases, the λ where that
// would happen at today's ε_c (closed form, lambda_of) is a lower bound and, without growth,
// the event itself. While the surfaces grow, the step that ends on the first event has its
// length as one more unknown of the stage iteration (Newton on the event's value), and a step
// that passes an event anyway is cut back by regula falsi over its length. An engaged surface
// stops sliding where its growth outruns the stress point, 1 + h D⁺ (B − R_j⁰ C) < 0 (its
// du_j/dλ changes sign), found the same way; it engages again where the stress point catches
// up. The kinks of D (η = 0) and of D⁺ (|η| = M_d) are fixed cuts. A hardening surface that
// grows to the failure radius ends the run as a numerical failure.

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "plasticity/detail/exact_run.hpp"

namespace shakedown::plasticity::exact_detail {

namespace {

/// Steps within one move before giving up (they shrink without end where a recall saturates).
constexpr int kMaxSteps = 100000;

/// The event values' tolerance in the driving variable, relative to its scale.
constexpr double kEventTolerance = 16.0 * kEps;

constexpr double kPi = 3.14159265358979323846;

/// Below this 1 − ζ c f φ, steps that shrink without end are a saturating recall.
constexpr double kSaturation = 1e-6;

}  // namespace

bool ExactRun::coupled_rates(const Segment& seg, int s, double lambda, const double* z,
                             CoupledRates* r, bool scales) const {
  const double p = seg.p_a + lambda * seg.dp, q = seg.q_a + lambda * seg.dq;
  const double x = material_.driving(p, q);
  const double speed = std::max(0.0, s * (ratio_form_ ? (seg.dq - x * seg.dp) / p : seg.dq));
  const double f = fading_ ? material_.recall_factor(z[kKappa]) : 1.0;
  const double scale = 1.0 + hardening_ * z[kEpsC];
  r->saturated = -1;
  double C = 0.0, B = 0.0, shares = 0.0, grown_shares = 0.0, tied = 0.0;
  for (const int i : engaged_) {
    const CoupledElement& e = coupled_[i];
    const double radius = e.radius * scale;
    const double u = s * x - radius;
    double w = e.c, share = radius * w;
    if (e.kappa > 0.0) {
      const double kf = e.kappa * f;
      const double phi =
          threshold_ ? Material::recalled(u, threshold_along(e.threshold, e.u_ref, u)) : u;
      const double den = 1.0 - kf * phi;
      if (!(den > 0.0)) {
        r->saturated = e.j;
        return false;
      }
      w = e.c / den;
      // What the element dissipates per unit of its plastic strain: R_j + ζ_j c_j f u φ.
      share = (radius + kf * u * phi) * w;
    }
    C += w;
    B += w * e.radius;
    shares += share;
    grown_shares += share * e.radius;
    if (ratio_form_) tied += 0.5 * e.c * u * u;
  }
  const double D = material_.dilatancy(p, q);
  const double d_plus = densify_ ? std::max(D, 0.0) : 0.0;
  const double hd = hardening_ * d_plus;
  double pole = kInf;
  r->closest = 1.0;
  if (scales) {
    // The λ to the nearest singularity of the flow. An element's w_j = c_j/den_j has a pole
    // at den_j = 0, but while the surfaces grow the flow depends on it through
    // w_j/(1 + h D⁺ B), whose pole is further, at den_j = −M_j: near saturation the growth
    // takes up the stress and den_j falls exponentially, at the rate α = k u'/den (whose
    // complex singularities are π/α away) without reaching 0. Hence min(den + M, π den) over
    // the speed of den, k u'.
    for (const int i : engaged_) {
      const CoupledElement& e = coupled_[i];
      if (!(e.kappa > 0.0)) continue;
      const double u = s * x - e.radius * scale;
      const double kf = e.kappa * f;
      const double phi =
          threshold_ ? Material::recalled(u, threshold_along(e.threshold, e.u_ref, u)) : u;
      const double den = 1.0 - kf * phi;
      const double w = e.c / den;
      const double rate_u = speed * (1.0 + hd * (B - e.radius * C)) / (1.0 + hd * B);
      const double margin = hd * e.c * e.radius / (1.0 + hd * (B - w * e.radius));
      if (den < r->closest) {
        r->closest = den;
        r->saturated = e.j;  // the nearest to saturation, named if the steps shrink without end
      }
      if (rate_u > 0.0 && kf > 0.0)
        pole = std::min(pole, std::min(den + margin, kPi * den) / (kf * rate_u));
    }
  }
  // The surfaces' growth takes h R_j⁰ dε_c off every element's s du_j, and dε_c = D⁺ dκ
  // closes the relation: linear in dκ, its denominator ≥ 1.
  const double flow = speed * C / (1.0 + hd * B);
  const double growth = hd * flow;  // h dε_c/dλ
  CoupledValues& v = r->rate;
  v[kEpsC] = d_plus * flow;
  v[kKappa] = flow;
  v[kEpsVP] = D * flow;
  v[kWorkVP] = p * D * flow;
  v[kWorkQP] = s * q * flow;
  v[kDissipated] = material_.work_scale(p) * (shares * speed - grown_shares * growth);
  if (ratio_form_) v[kDissipated] -= seg.dp * (tied + frozen_energy_);
  r->x = x;
  r->speed = speed;
  r->C = C;
  r->B = B;
  r->d_plus = d_plus;
  r->pole = pole;
  return true;
}

bool ExactRun::coupled_step(const Segment& seg, int s, double lambda, const double* z,
                            const CoupledRates& start, double* step, int nodes,
                            const CoupledEvent* target, double longest, CoupledValues* dz,
                            int* saturated) {
  const Collocation& rule = collocation(nodes);
  const int m = rule.m;
  double h = *step;
  std::array<std::array<double, 2>, kMaxNodes> stage{};
  // The rates at the stages, written in place by coupled_rates (a copy would read back
  // what was just stored, in wider loads than the stores).
  std::array<CoupledRates, kMaxNodes>& at = stage_rates_;
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < 2; ++k) stage[i][k] = z[k] + rule.c[i] * h * start.rate[k];
  // Stage values by fixed-point iteration from the tangent: it contracts by about h ∂F/∂z,
  // which the step's bounds keep small. Without recall the states' rates do not depend on
  // the states and the second sweep confirms the first (the dissipation still needs ε_c at
  // the stages). With a target the step's length is one more unknown, found by Newton on
  // the event's value at the end in the same sweeps.
  // A component has converged when the change of its stages, times θ/(1 − θ) for the
  // contraction θ seen between the last two sweeps, is at rounding: the last sweep's rates
  // are then those of the converged stages to rounding.
  std::array<double, 2> last_change{kInf, kInf};
  bool converged = false;
  for (int iteration = 0; iteration < 60 && !converged; ++iteration) {
    for (int i = 0; i < m; ++i) {
      if (!coupled_rates(seg, s, lambda + rule.c[i] * h, stage[i].data(), &at[i], false)) {
        *saturated = at[i].saturated;
        return false;
      }
    }
    ++evaluations_;
    converged = true;
    for (int k = 0; k < 2; ++k) {
      double change = 0.0, size = std::abs(z[k]);
      for (int i = 0; i < m; ++i) {
        double sum = 0.0;
        for (int l = 0; l < m; ++l) sum += rule.a[i][l] * at[l].rate[k];
        const double next = z[k] + h * sum;
        change = std::max(change, std::abs(next - stage[i][k]));
        size = std::max(size, std::abs(next));
        stage[i][k] = next;
      }
      // θ from the last two sweeps, also across a resize of the step (whose first-order shift
      // of the stages leaves a change of second order), as RADAU5 reuses it across steps.
      const double theta = iteration == 0 ? 1.0 : change / last_change[k];
      const bool settled = change <= 4.0 * kEps * size ||
                           (theta < 0.5 && change * theta <= 2.0 * kEps * size * (1.0 - theta));
      if (!settled) converged = false;
      last_change[k] = change;
    }
    if (target == nullptr) continue;
    double sum = 0.0;
    for (int i = 0; i < m; ++i) sum += rule.b[i] * at[i].rate[kEpsC];
    const double eps_c = z[kEpsC] + h * sum, end = lambda + h;
    const double p = seg.p_a + end * seg.dp, q = seg.q_a + end * seg.dq;
    const double x = material_.driving(p, q);
    const CoupledElement& e = coupled_[target->element];
    const double value = s * x - e.radius * (1.0 + hardening_ * eps_c) - target->level;
    if (value >= target->low && value <= target->high) continue;
    converged = false;
    const double speed = s * (ratio_form_ ? (seg.dq - x * seg.dp) / p : seg.dq);
    const double slope = speed - e.radius * hardening_ * at[m - 1].rate[kEpsC];
    double next = slope > 0.0 ? h - value / slope : longest;
    next = std::clamp(next, 0.5 * h, std::min(2.0 * h, longest));
    if (next == longest && value < target->low) target = nullptr;  // not within reach
    // The stages move with the step's end, to first order along their rates.
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < 2; ++k) stage[i][k] += rule.c[i] * (next - h) * at[i].rate[k];
    h = next;
  }
  if (!converged) return false;
  // The last sweep's rates (at stages within rounding of the converged ones) give the
  // step's quadratures, the states' increments among them.
  *step = h;
  for (int k = 0; k < kCoupledSlots; ++k) {
    double sum = 0.0;
    for (int i = 0; i < m; ++i) sum += rule.b[i] * at[i].rate[k];
    (*dz)[k] = h * sum;
  }
  return true;
}

double ExactRun::coupled_event_value(const CoupledEvent& event, int s, const CoupledRates& r,
                                     double eps_c) const {
  const CoupledElement& e = coupled_[event.element];
  if (event.kind == CoupledEvent::detach) return -keeps_up(e, r);
  return s * r.x - e.radius * (1.0 + hardening_ * eps_c) - event.level;
}

void ExactRun::coupled_events(const Segment& seg, int s, const CoupledRates& r, double eps_c) {
  events_.clear();
  const double x_end = material_.driving(seg.p_a + seg.dp, seg.q_a + seg.dq);
  const double scale = 1.0 + hardening_ * eps_c;
  int outermost = -1;
  for (int i = 0; i < static_cast<int>(coupled_.size()); ++i) {
    const CoupledElement& e = coupled_[i];
    const double radius = e.radius * scale;
    if (!e.engaged) {
      // Radii only grow: an element the piece's end does not reach at today's radius is not
      // reached at all.
      const double level = s * e.alpha;
      const double tolerance = kEventTolerance * (std::abs(r.x) + radius + std::abs(level));
      if (s * x_end - radius - level < -tolerance) continue;
      events_.push_back({CoupledEvent::engage, i, level, -tolerance, tolerance});
      continue;
    }
    outermost = i;
    if (!threshold_ || !(e.kappa > 0.0)) continue;
    // φ's next kink ahead: the edges of the dead zone, and where a growing threshold reaches
    // its cap.
    const ElementThreshold& t = e.threshold;
    const double u = s * r.x - radius;
    const double tolerance = kEventTolerance * (std::abs(r.x) + radius + std::abs(u) + t.cap);
    double next = kInf;
    const double kinks[] = {
        -t.a, t.a,
        t.memory > 0.0 && t.a < t.cap ? std::max(e.u_ref, t.a) + (t.cap - t.a) / t.memory : kInf};
    for (const double kink : kinks)
      if (kink > u + 2.0 * tolerance) next = std::min(next, kink);
    if (next < kInf && s * x_end - radius >= next - tolerance)
      events_.push_back({CoupledEvent::kink, i, next, -tolerance, tolerance});
  }
  // The outermost sliding surface is the first to be outrun by its growth.
  if (densify_ && outermost >= 0) {
    const double size = 1.0 + hardening_ * r.d_plus * coupled_[outermost].radius * r.C;
    events_.push_back({CoupledEvent::detach, outermost, 0.0, 0.0, 1e-12 * size});
  }
}

bool ExactRun::move_coupled(Point& pt, double t_b, Cause* cause) {
  State& st = pt.state;
  const int n = model_.size();
  const double p_a = st.p, q_a = st.q;
  const double p_b = path_.p.value(t_b), q_b = path_.q.value(t_b);
  const double x_b = material_.driving(p_b, q_b);
  const bool moved = x_b != pt.x;
  const int s = x_b > pt.x ? 1 : (x_b < pt.x ? -1 : (pt.move != 0 ? pt.move : 1));
  if (moved) reverse_if_needed(pt, s);
  // The failure surface cannot be crossed under stress control (as in move_quadrature).
  if (moved && failure_ >= 0) {
    const double radius = material_.radius[failure_];
    if (s * (x_b - (st.backstress[failure_] + s * radius)) > 8.0 * kEps * radius) {
      cause->kind = Cause::failure_surface;
      cause->element = failure_;
      return false;
    }
  }
  const Segment seg{p_a, q_a, p_b - p_a, q_b - q_a};
  PieceIntegrals in;
  if (pressure_elastic_) integrate_elastic(seg, &in);
  auto backstress_energy = [&] {
    double sum = 0.0;
    for (int j = 0; j < n; ++j)
      if (kind_[j] == ElementKind::finite)
        sum += 0.5 * material_.compliance[j] * st.backstress[j] * st.backstress[j];
    return sum;
  };
  const double psi_a = material_.work_scale(p_a) * backstress_energy();
  CoupledValues total{};
  // κ is carried whether or not the recall fades: it is the scale of the strains' rounding.
  double z[2] = {st.eps_c, pt.walked};
  if (!moved) {
    // Nothing slides; in the ratio form ψ = p Σ c α²/2 still changes with p.
    if (ratio_form_) total[kDissipated] = -seg.dp * backstress_energy();
  } else {
    coupled_.clear();
    frozen_energy_ = 0.0;
    for (int j = 0; j < n; ++j) {
      if (kind_[j] != ElementKind::finite) continue;
      CoupledElement& e = coupled_.emplace_back();
      e.j = j;
      e.c = material_.compliance[j];
      e.kappa = kappa_[j];
      e.radius = material_.radius[j];
      e.engaged = pt.engaged[j] != 0;
      e.alpha = st.backstress[j];
      e.u_ref = s * e.alpha;
      if (threshold_ && e.kappa > 0.0) e.threshold = element_threshold(pt, j);
      if (!e.engaged) frozen_energy_ += 0.5 * e.c * e.alpha * e.alpha;
    }
    // The kinks of D at η = 0 and of D⁺ at |η| = M_d (on the segment, η = M_d is linear in λ).
    cuts_.clear();
    if (model_.dilatancy.rate != 0.0 && pt.x * x_b < 0.0) cuts_.push_back(lambda_of(0.0, seg));
    if (densify_)
      for (const double sign : {1.0, -1.0}) {
        const double ratio = sign * model_.dilatancy.stress_ratio;
        const double den = seg.dq - ratio * seg.dp;
        const double lambda = den != 0.0 ? (ratio * seg.p_a - seg.q_a) / den : -1.0;
        if (lambda > 0.0 && lambda < 1.0) cuts_.push_back(lambda);
      }
    std::sort(cuts_.begin(), cuts_.end());
    cuts_.push_back(1.0);

    auto saturate = [&](int element) {
      cause->kind = Cause::saturation;
      cause->element = element;
      return false;
    };
    auto list_sliding = [&] {
      engaged_.clear();
      for (int i = 0; i < static_cast<int>(coupled_.size()); ++i)
        if (coupled_[i].engaged) engaged_.push_back(i);
    };
    list_sliding();
    // Steps that shrink without end: a recall saturating (1 − ζ c f φ near 0), else a failure
    // of the method.
    auto give_up = [&](const CoupledRates& r) {
      if (r.closest <= kSaturation) return saturate(r.saturated);
      cause->kind = Cause::stalled;
      cause->element = -1;
      return false;
    };
    auto engage = [&](CoupledElement& e, double u) {
      e.engaged = true;
      e.u_ref = u;
      frozen_energy_ -= 0.5 * e.c * e.alpha * e.alpha;
      ++pt.events;
    };
    auto detach = [&](CoupledElement& e, double u) {
      if (e.kappa > 0.0) e.threshold.a = threshold_along(e.threshold, e.u_ref, u);
      e.engaged = false;
      e.alpha = s * u;
      e.u_ref = u;
      frozen_energy_ += 0.5 * e.c * e.alpha * e.alpha;
      ++pt.events;
    };
    auto u_of = [&](const CoupledElement& e, const CoupledRates& r, double eps_c) {
      return s * r.x - e.radius * (1.0 + hardening_ * eps_c);
    };

    // The rates at the steps' starts and ends, swapped after each step (not copied: a copy
    // reads back in wide loads what coupled_rates has just stored).
    std::array<CoupledRates, 2> ends;
    CoupledRates& first = ends[0];
    if (!coupled_rates(seg, s, 0.0, z, &first, true)) return saturate(first.saturated);
    // Elements on their surface as the move starts slide if the surface keeps up with the
    // stress point; sliding ones whose growth outruns it stop (outermost first).
    for (int pass = 0; pass < 2; ++pass) {
      bool changed = false;
      for (int i = static_cast<int>(coupled_.size()) - 1; i >= 0; --i) {
        CoupledElement& e = coupled_[i];
        const double u = u_of(e, first, z[kEpsC]);
        if (e.engaged && keeps_up(e, first) <= 0.0) {
          detach(e, u);
          changed = true;
        } else if (!e.engaged && keeps_up(e, first) > 0.0 &&
                   u - s * e.alpha >=
                       -kEventTolerance * (std::abs(first.x) + e.radius + std::abs(e.alpha))) {
          engage(e, u);
          changed = true;
        }
      }
      if (!changed) break;
      list_sliding();
      if (!coupled_rates(seg, s, 0.0, z, &first, true)) return saturate(first.saturated);
    }

    double lambda = 0.0, h_fail = kInf;
    std::size_t next_cut = 0;
    CoupledValues dz{}, dz_hi{};
    CoupledRates r1_hi;
    int begin = 0;
    for (int guard = 0; lambda < 1.0; ++guard) {
      CoupledRates& r0 = ends[begin];
      CoupledRates& r1 = ends[1 - begin];
      if (guard > kMaxSteps) return give_up(r0);
      const double cut = cuts_[next_cut];
      double h = std::min(cut - lambda, 2.0 * h_fail);
      // The λ-distance to the nearest singularity of the right side.
      double reach = r0.pole;
      if (seg.dp != 0.0 && (ratio_form_ || model_.dilatancy.rate != 0.0)) {
        const double l0 = -seg.p_a / seg.dp;  // p = 0
        reach = std::min(reach, l0 < lambda ? lambda - l0 : l0 - lambda);
      }
      if (r0.d_plus > 0.0 && r0.B > 0.0) {
        // 1 + h D B = 0 where D, continued linearly past its kink, reaches −1/(h B).
        const double p = seg.p_a + lambda * seg.dp, q = seg.q_a + lambda * seg.dq;
        const double eta_rate = (seg.dq - (q / p) * seg.dp) / p;
        const double d_rate =
            model_.dilatancy.rate * std::abs(eta_rate) / model_.dilatancy.stress_ratio;  // |dD/dλ|
        if (d_rate > 0.0)
          reach =
              std::min(reach, (1.0 + hardening_ * r0.d_plus * r0.B) / (hardening_ * r0.B * d_rate));
      }
      h = std::min(h, 0.3 * reach);
      const double kappa_rate = r0.rate[kKappa];
      if (fading_ && kappa_rate > 0.0)
        h = std::min(h, 0.5 * model_.recall_fading.strain / kappa_rate);
      // The events ahead. At a constant ε_c their λ is closed form; while the surfaces grow
      // that λ is a lower bound, and the step that lands on the first one is found with its
      // stages (its length by Newton on the event's value).
      coupled_events(seg, s, r0, z[kEpsC]);
      bool growth_ahead = false;
      if (densify_) {
        const double mid = 0.5 * (lambda + cut);
        growth_ahead = material_.dilatancy(seg.p_a + mid * seg.dp, seg.q_a + mid * seg.dq) > 0.0;
      }
      const double longest = h;
      const CoupledEvent* target = nullptr;
      for (CoupledEvent& ev : events_) {
        ev.start = coupled_event_value(ev, s, r0, z[kEpsC]);
        if (ev.kind == CoupledEvent::detach || !(ev.start < ev.low)) continue;
        const CoupledElement& e = coupled_[ev.element];
        const double level = s * (ev.level + e.radius * (1.0 + hardening_ * z[kEpsC]));
        double step = lambda_of(level, seg) - lambda;
        if (growth_ahead) {
          const double slope = r0.speed * keeps_up(e, r0) / (1.0 + hardening_ * r0.d_plus * r0.B);
          // A receding surface (its growth outruns the stress point) sets no bound: if it
          // turns back, the step that passes its engagement is cut back.
          if (!(slope > 0.0)) continue;
          step = std::max(step, -ev.start / slope);
        }
        if (step < h) {
          h = step;
          target = growth_ahead ? &ev : nullptr;
        }
      }
      if (!(h >= 8.0 * kEps)) {
        h = std::min(8.0 * kEps, cut - lambda);
        target = nullptr;
      }
      // As few stages as the step allows: the error of m Gauss nodes on a step h with the
      // nearest singularity at `reach` is ~(h / 4 reach)^{2m}, of the fading factor's
      // exponential ~(Δκ/κ₀)^{2m} / (2m)!; each choice keeps both below 1e-17.
      const double fading_share = fading_ ? kappa_rate * h / model_.recall_fading.strain : 0.0;
      int nodes = 8;
      if (1e4 * h <= reach && fading_share <= 1e-4)
        nodes = 2;
      else if (170.0 * h <= reach && fading_share <= 3e-3)
        nodes = 3;
      else if (33.0 * h <= reach && fading_share <= 0.1)
        nodes = 4;
      else if (6.5 * h <= reach && fading_share <= 0.3)
        nodes = 6;
      int saturated = -1;
      bool ok = coupled_step(seg, s, lambda, z, r0, &h, nodes, target, longest, &dz, &saturated);
      double z1[2] = {z[0] + dz[kEpsC], z[1] + dz[kKappa]};
      double lambda_1 = h == cut - lambda ? cut : lambda + h;
      if (ok && !coupled_rates(seg, s, lambda_1, z1, &r1, true)) {
        ok = false;
        saturated = r1.saturated;
      }
      if (!ok) {
        if (!(h > 16.0 * kEps)) return saturated >= 0 ? saturate(saturated) : give_up(r0);
        h_fail = 0.25 * h;
        continue;
      }
      bool passed = false;
      for (CoupledEvent& ev : events_) {
        ev.end = coupled_event_value(ev, s, r1, z1[kEpsC]);
        passed = passed || ev.end > ev.high;
      }
      if (passed) {
        // The step passed an event: regula falsi (Illinois) over its length for the step
        // that ends on the first one, every trial a step from λ again.
        auto first_passed = [&] {
          int first = -1;
          double earliest = kInf;
          for (int i = 0; i < static_cast<int>(events_.size()); ++i) {
            const CoupledEvent& ev = events_[i];
            if (!(ev.end > ev.high)) continue;
            const double at = (0.5 * (ev.low + ev.high) - ev.start) / (ev.end - ev.start);
            if (at < earliest) {
              earliest = at;
              first = i;
            }
          }
          return first;
        };
        double lo = 0.0, hi = h;
        dz_hi = dz;
        r1_hi = r1;
        int tracked = first_passed(), side = 0;
        bool landed = false;
        for (int iteration = 0; iteration < 100 && !landed; ++iteration) {
          CoupledEvent& ev = events_[tracked];
          const double target = 0.5 * (ev.low + ev.high);
          double trial = lo + (hi - lo) * (target - ev.start) / (ev.end - ev.start);
          if (!(trial > lo && trial < hi)) trial = 0.5 * (lo + hi);
          if (!(trial > lo && trial < hi)) break;  // the bracket is at rounding: take hi
          if (!coupled_step(seg, s, lambda, z, r0, &trial, nodes, nullptr, trial, &dz, &saturated))
            return saturated >= 0 ? saturate(saturated) : give_up(r0);
          z1[0] = z[0] + dz[kEpsC];
          z1[1] = z[1] + dz[kKappa];
          if (!coupled_rates(seg, s, lambda + trial, z1, &r1, true)) return saturate(r1.saturated);
          bool any_passed = false;
          for (CoupledEvent& other : events_) {
            const double value = coupled_event_value(other, s, r1, z1[kEpsC]);
            any_passed = any_passed || value > other.high;
          }
          const double value = coupled_event_value(ev, s, r1, z1[kEpsC]);
          if (!any_passed && value >= ev.low) {
            h = trial;
            landed = true;
          } else if (any_passed) {
            hi = trial;
            dz_hi = dz;
            r1_hi = r1;
            for (CoupledEvent& other : events_)
              other.end = coupled_event_value(other, s, r1, z1[kEpsC]);
            const int first = first_passed();
            if (first == tracked && side > 0)
              events_[tracked].start = target + 0.5 * (events_[tracked].start - target);
            side = first == tracked ? 1 : 0;
            tracked = first;
          } else {
            lo = trial;
            for (CoupledEvent& other : events_)
              other.start = coupled_event_value(other, s, r1, z1[kEpsC]);
            if (side < 0) ev.end = target + 0.5 * (ev.end - target);
            side = -1;
          }
        }
        if (!landed) {
          h = hi;
          dz = dz_hi;
          r1 = r1_hi;
          z1[0] = z[0] + dz[kEpsC];
          z1[1] = z[1] + dz[kKappa];
        }
        lambda_1 = h == cut - lambda ? cut : lambda + h;
        for (CoupledEvent& ev : events_) ev.end = coupled_event_value(ev, s, r1, z1[kEpsC]);
      }
      for (int k = 0; k < kCoupledSlots; ++k) total[k] += dz[k];
      z[0] = z1[0];
      z[1] = z1[1];
      lambda = lambda_1;
      if (lambda == cut) ++next_cut;
      if (h_fail < kInf) h_fail *= 2.0;
      // Take the events reached.
      bool changed = false;
      for (const CoupledEvent& ev : events_) {
        if (!(ev.end >= ev.low)) continue;
        CoupledElement& e = coupled_[ev.element];
        const double u = u_of(e, r1, z[kEpsC]);
        if (ev.kind == CoupledEvent::engage) {
          engage(e, u);
        } else if (ev.kind == CoupledEvent::kink) {
          e.threshold.a = threshold_along(e.threshold, e.u_ref, u);
          e.u_ref = u;
        } else {
          detach(e, u);
        }
        changed = true;
      }
      if (changed) {
        list_sliding();
        if (!coupled_rates(seg, s, lambda, z, &r1, true)) return saturate(r1.saturated);
      }
      begin = 1 - begin;
      if (densify_ && failure_ > 0 &&
          material_.radius[failure_ - 1] * (1.0 + hardening_ * z[kEpsC]) >=
              material_.radius[failure_]) {
        cause->kind = Cause::outgrown;
        cause->element = failure_ - 1;
        return false;
      }
    }
    // The centres: tied to the stress point, or where their surface stopped.
    const double scale = 1.0 + hardening_ * z[kEpsC];
    for (const CoupledElement& e : coupled_) {
      const int j = e.j;
      const double u = e.engaged ? s * x_b - e.radius * scale : s * e.alpha;
      st.backstress[j] = s * u;
      if (memory_ > 0.0 && e.kappa > 0.0)
        st.threshold[j] = e.engaged ? threshold_along(e.threshold, e.u_ref, u) : e.threshold.a;
      pt.engaged[j] = e.engaged ? 1 : 0;
    }
  }
  if (densify_) st.eps_c = z[kEpsC];
  pt.walked = z[kKappa];
  if (fading_) st.kappa = z[kKappa];
  st.gamma_p += s * total[kKappa];
  pt.gamma_e += pressure_elastic_ ? in.gamma_e : (q_b - q_a) / shear_;
  const double elastic_dev =
      pressure_elastic_ ? in.work_dev_e : (q_b - q_a) * (q_b + q_a) / (2.0 * shear_);
  const double plastic_dev = total[kWorkQP];
  st.eps_v_p += total[kEpsVP];
  st.plastic_work += plastic_dev + total[kWorkVP];
  st.dissipation += total[kDissipated] + total[kWorkVP];
  st.stored_energy += material_.work_scale(p_b) * backstress_energy() - psi_a;
  st.work_dev += elastic_dev + plastic_dev;
  st.work_total += elastic_dev + plastic_dev + elastic_volumetric_work(p_a, p_b) + total[kWorkVP];
  st.p = p_b;
  st.q = q_b;
  st.gamma = pt.gamma_e + st.gamma_p;
  st.eps_v = elastic_volumetric(p_b) + st.eps_v_p;
  if (moved) {
    const int active = static_cast<int>(std::count(pt.engaged.begin(), pt.engaged.end(), 1));
    st.active = active;
    st.direction = active > 0 ? s : 0;
  }
  pt.x = x_b;
  return true;
}

}  // namespace shakedown::plasticity::exact_detail
