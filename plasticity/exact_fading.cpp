// Recall fading on the exact integrator (exact_run.hpp; docs/plasticity.md §2). The play
// operators still place every centre in closed form — under stress control α_j follows x
// whatever the recall does — but the strain an element makes depends on ζ_j(κ), and κ is the
// plastic strain the move itself accumulates: along a monotone move, with y = s (x − x_a),
//   dκ/dy = Σ_j c_j / (1 − ζ_j⁰ c_j f(κ) φ_j(u_j(y))),   f(κ) = r + (1 − r) e^{−κ/κ₀},
// a scalar ODE whose right side is analytic between breakpoints (engagements, the threshold's
// edges and the end of its growth). It is solved there by Gauss–Legendre collocation, which
// is superconvergent at the end of each step (error O(h^{2m})), and the elements' strains and
// recall dissipation are its quadratures at the same nodes. The step is a fraction of the
// distance to the nearest pole of the integrand (an element's 1/(1 − ζ c f φ)) and of the
// strain over which f changes, so the error of each step is below rounding (measured against
// CVODE in tests/test_plasticity_fading_exact.cpp).

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "plasticity/detail/exact_run.hpp"

namespace shakedown::plasticity::exact_detail {

Collocation::Collocation(int nodes) : m(nodes) {
  std::array<double, kMaxNodes> node{}, weight{};
  gauss_legendre_rule(m, node.data(), weight.data());
  for (int i = 0; i < m; ++i) {
    c[i] = 0.5 * (1.0 + node[i]);
    b[i] = 0.5 * weight[i];
  }
  auto lagrange = [&](int k, double t) {
    double v = 1.0;
    for (int l = 0; l < m; ++l)
      if (l != k) v *= (t - c[l]) / (c[k] - c[l]);
    return v;
  };
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < m; ++k) {
      double sum = 0.0;
      for (int q = 0; q < m; ++q) sum += b[q] * lagrange(k, c[i] * c[q]);
      a[i][k] = c[i] * sum;
    }
}

const Collocation& collocation(int m) {
  static const Collocation two(2), three(3), four(4), six(6), eight(8);
  switch (m) {
    case 2:
      return two;
    case 3:
      return three;
    case 4:
      return four;
    case 6:
      return six;
    default:
      return eight;
  }
}

namespace {

/// φ of a fading element at u (its threshold along the slide, with memory).
double recalled_part(const FadingElement& e, double u) {
  if (e.threshold.cap == 0.0 && e.threshold.a == 0.0) return u;
  return Material::recalled(u, threshold_along(e.threshold, e.u_on, u));
}

/// dφ/du of a fading element at u, away from φ's kinks: 0 in the dead zone, 1 − β where a
/// threshold with memory is growing, else 1.
double recalled_slope(const FadingElement& e, double u) {
  const ElementThreshold& t = e.threshold;
  if (t.cap == 0.0 && t.a == 0.0) return 1.0;
  const double a = threshold_along(t, e.u_on, u);
  if (std::abs(u) <= a) return 0.0;
  const bool growing = u > 0.0 && t.memory > 0.0 && a < t.cap && u > std::max(e.u_on, t.a);
  return growing ? 1.0 - t.memory : 1.0;
}

}  // namespace

bool ExactRun::integrate_fading(double y0, double y1, double* kappa, int* saturated) {
  const double kappa_0 = model_.recall_fading.strain;
  std::array<double, kMaxNodes> stage{}, rate{}, next{}, factor{};
  double y = y0, k = *kappa, h_last = kInf;
  // The engaged elements, and φ along the interval: linear in y there (the breakpoints are
  // φ's kinks), so its value at y0 and its slope give it at every node.
  active_.clear();
  for (FadingElement& e : sliding_) {
    if (e.y_on > y0) continue;
    const double u0 = e.u_on + (y0 - e.y_on), u1 = e.u_on + (y1 - e.y_on);
    e.phi_0 = recalled_part(e, u0);
    e.phi_slope = recalled_slope(e, 0.5 * (u0 + u1));
    active_.push_back(&e);
  }
  if (active_.empty()) return true;
  const int count = static_cast<int>(active_.size());
  auto phi = [y0](const FadingElement& e, double at) { return e.phi_0 + e.phi_slope * (at - y0); };
  auto u_at = [](const FadingElement& e, double at) { return e.u_on + (at - e.y_on); };
  for (int guard = 0; y < y1; ++guard) {
    if (guard > 100000) {
      // The steps shrank without end: an element's recall is saturating.
      *saturated = sliding_.front().j;
      return false;
    }
    // The scales at y: the flow F, and the distance to the nearest pole of 1/w.
    const double f = material_.recall_factor(k);
    double flow = 0.0, pole = kInf;
    for (const FadingElement* e_ptr : active_) {
      const FadingElement& e = *e_ptr;
      const double kf = e.kappa * f;
      const double w = 1.0 - kf * phi(e, y);
      if (!(w > 0.0)) {
        *saturated = e.j;
        return false;
      }
      flow += e.c / w;
      if (kf > 0.0) pole = std::min(pole, w / kf);
    }
    double h = std::min({y1 - y, 0.3 * pole, 2.0 * h_last});
    if (flow > 0.0) h = std::min(h, 0.5 * kappa_0 / flow);
    // Four nodes where the pole is far and f nearly constant over the step: their error,
    // ~(h / 2d)^8 and (Δκ/κ₀)^8 / 10⁵, is then below rounding.
    const bool short_step = 33.0 * h <= pole && flow * h <= 0.1 * kappa_0;
    const Collocation& rule = collocation(short_step ? 4 : 8);
    const int m = rule.m;
    // Stage values by fixed-point iteration, started on the tangent; it contracts by
    // about h ∂F/∂κ, small since Δκ over a step is at most κ₀/2.
    for (int i = 0; i < m; ++i) stage[i] = k + rule.c[i] * h * flow;
    flows_.resize(static_cast<std::size_t>(m) * count);
    bool converged = false, feasible = true;
    for (int iteration = 0; iteration < 60 && feasible; ++iteration) {
      for (int i = 0; i < m && feasible; ++i) {
        const double fi = factor[i] = material_.recall_factor(stage[i]);
        const double yi = y + rule.c[i] * h;
        double sum = 0.0;
        double* g = &flows_[static_cast<std::size_t>(i) * count];
        for (int l = 0; l < count; ++l) {
          const FadingElement& e = *active_[l];
          const double w = 1.0 - e.kappa * fi * phi(e, yi);
          if (!(w > 0.0)) {
            feasible = false;
            break;
          }
          g[l] = e.c / w;
          sum += g[l];
        }
        rate[i] = sum;
      }
      if (!feasible) break;
      double change = 0.0, size = std::abs(k);
      for (int i = 0; i < m; ++i) {
        double sum = 0.0;
        for (int l = 0; l < m; ++l) sum += rule.a[i][l] * rate[l];
        next[i] = k + h * sum;
        change = std::max(change, std::abs(next[i] - stage[i]));
        size = std::max(size, std::abs(next[i]));
      }
      stage = next;
      ++evaluations_;
      if (change <= 4.0 * kEps * size) {
        converged = true;
        break;
      }
    }
    if (!converged) {
      h_last = 0.25 * h;
      continue;
    }
    // The last sweep's flows (at stages within rounding of the converged ones) give the
    // step's quadratures: κ, and each element's strain and recall dissipation
    // c ∫ ζ c f u φ / (1 − ζ c f φ) du.
    double dk = 0.0;
    for (int i = 0; i < m; ++i) {
      const double yi = y + rule.c[i] * h, bi = h * rule.b[i];
      const double* g = &flows_[static_cast<std::size_t>(i) * count];
      for (int l = 0; l < count; ++l) {
        FadingElement& e = *active_[l];
        e.strain += bi * g[l];
        e.recall += bi * u_at(e, yi) * e.kappa * factor[i] * phi(e, yi) * g[l];
        dk += bi * g[l];
      }
    }
    k += dk;
    y = h == y1 - y ? y1 : y + h;
    h_last = h;
  }
  *kappa = k;
  return true;
}

bool ExactRun::slide_fading(Point& pt, double x_b, int s, Cause* cause, ElementSums* sums) {
  State& st = pt.state;
  const int n = model_.size();
  const double span = s * (x_b - pt.x);
  sliding_.clear();
  fading_breaks_.clear();
  int active = 0;
  auto add_break = [&](double y) {
    if (y > 0.0 && y < span) fading_breaks_.push_back(y);
  };
  for (int j = 0; j < n; ++j) {
    const MovePart part = part_in_move(pt, j, x_b, s);
    if (part == MovePart::crosses) {
      cause->kind = Cause::failure_surface;
      cause->element = j;
      return false;
    }
    if (part == MovePart::sits) ++active;
    if (part != MovePart::slides) continue;
    const double x_s = st.backstress[j] + s * material_.radius[j];
    FadingElement e;
    e.j = j;
    e.c = material_.compliance[j];
    e.kappa = kappa_[j];
    e.u_on = s * st.backstress[j];
    e.y_on = pt.engaged[j] ? 0.0 : std::max(0.0, s * (x_s - pt.x));
    add_break(e.y_on);
    if (threshold_ && e.kappa > 0.0) {
      e.threshold = element_threshold(pt, j);
      // φ's kinks: the edges of the dead zone, and where a growing threshold reaches its cap.
      const ElementThreshold& t = e.threshold;
      std::array<double, 3> kinks{-t.a, t.a, kInf};
      if (t.memory > 0.0 && t.a < t.cap)
        kinks[2] = std::max(e.u_on, t.a) + (t.cap - t.a) / t.memory;
      for (double u : kinks)
        if (u > e.u_on) add_break(e.y_on + (u - e.u_on));
    }
    sliding_.push_back(e);
  }
  fading_breaks_.push_back(span);
  std::sort(fading_breaks_.begin(), fading_breaks_.end());
  double kappa = st.kappa, y = 0.0;
  for (double y_next : fading_breaks_) {
    if (!(y_next > y)) continue;
    int saturated = -1;
    if (!integrate_fading(y, y_next, &kappa, &saturated)) {
      cause->kind = Cause::saturation;
      cause->element = saturated;
      return false;
    }
    y = y_next;
  }
  // The end of the move is the one point the steps' nodes never reach.
  const double f_end = material_.recall_factor(kappa);
  for (const FadingElement& e : sliding_)
    if (!(1.0 - e.kappa * f_end * recalled_part(e, e.u_on + (span - e.y_on)) > 0.0)) {
      cause->kind = Cause::saturation;
      cause->element = e.j;
      return false;
    }
  double dgamma_p = 0.0, plastic = 0.0, dissipated = 0.0, stored = 0.0;
  for (const FadingElement& e : sliding_) {
    const int j = e.j;
    const double radius = material_.radius[j];
    const double a = st.backstress[j], b = x_b - s * radius;
    const double dg = s * e.strain;
    const double stored_j = e.c * (b - a) * (b + a) * 0.5;  // c Δ(α²)/2
    dgamma_p += dg;
    dissipated += radius * e.strain + e.recall;
    stored += stored_j;
    plastic += radius * e.strain + stored_j + e.recall;  // ∫ (α + sR) dγ_j
    st.backstress[j] = b;
    if (memory_ > 0.0 && e.kappa > 0.0)
      st.threshold[j] = threshold_along(e.threshold, e.u_on, s * b);
    if (!pt.engaged[j]) {
      pt.engaged[j] = 1;
      ++pt.events;
    }
    ++active;
  }
  st.kappa = kappa;
  *sums = {dgamma_p, plastic, dissipated, stored, active};
  return true;
}

}  // namespace shakedown::plasticity::exact_detail
