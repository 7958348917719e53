// The play operators of the exact integrator (exact_run.hpp): an element slides, engages,
// reverses, and one monotone move of the driving variable is a closed-form update.

#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/format.h>

#include "common/error.hpp"
#include "plasticity/detail/exact_run.hpp"

namespace shakedown::plasticity::exact_detail {

/// g(e) = log1p(e) − e + e²/2 = e³/3 − e⁴/4 + …, accurate to rounding for e ∈ (−1, 1).
/// Direct evaluation cancels for small |e|, so a series is used there.
double log1p_remainder(double e) {
  if (std::abs(e) >= 0.5) return std::log1p(e) - e + 0.5 * e * e;
  // Σ_{k≥0} (−1)^k e^k / (k+3): 0.5^52 / 55 < ε / 3 relative to the leading term.
  double sum = 0.0;
  for (int k = 52; k >= 0; --k) sum = sum * e + ((k % 2 == 0) ? 1.0 : -1.0) / (k + 3);
  return e * e * e * sum;
}

/// ln(1 + z) / z, 1 at z = 0.
double log1p_ratio(double z) {
  return z == 0.0 ? 1.0 : std::log1p(z) / z;
}

/// Recall part of an element's dissipation while sliding from u_a to u_b (u = s α):
///   c ∫ κ u² / (1 − κ u) du,   κ = ζ c.
/// The antiderivative −(c/κ²)[ln w − 2w + w²/2] (w = 1 − κu) cancels to nothing for small
/// κu, hence the series there and the log1p remainder elsewhere.
double recall_dissipation(double c, double kappa, double u_a, double u_b) {
  if (kappa == 0.0) return 0.0;
  const double du = u_b - u_a;
  if (kappa * std::max(std::abs(u_a), std::abs(u_b)) < 1e-4) {
    // c κ Σ_m κ^m Δ(u^{m+3})/(m+3), Δ(u^k) = Δu · h_k, truncated at (κu)^4 < 1e-16.
    const double a = u_a, b = u_b;
    const double h3 = b * b + b * a + a * a;
    const double h4 = (b + a) * (b * b + a * a);
    const double h5 = b * b * b * b + b * b * b * a + b * b * a * a + b * a * a * a + a * a * a * a;
    const double h6 = (b + a) * (b * b + b * a + a * a) * (b * b - b * a + a * a);
    return c * kappa * du * (h3 / 3.0 + kappa * (h4 / 4.0 + kappa * (h5 / 5.0 + kappa * h6 / 6.0)));
  }
  // (c/κ²)[g(e_a) − g(e_b)], e = −κu. The difference cancels on a short interval; there it is
  // rewritten with z = κΔu/w_b (e_a = e_b + z(1 + e_b)) as g(z) + z e_b² + z² e_b (1 + e_b/2),
  // whose terms do not cancel when e_b ≥ 0 or when z is small against |e_b|.
  const double e_b = -kappa * u_b;
  const double z = kappa * du / (1.0 + e_b);
  const double d = (e_b >= 0.0 || (du <= 0.1 * std::abs(u_b) && z <= 0.5))
                       ? log1p_remainder(z) + z * e_b * e_b + z * z * e_b * (1.0 + 0.5 * e_b)
                       : log1p_remainder(-kappa * u_a) - log1p_remainder(e_b);
  return std::max(0.0, c * (d / kappa) / kappa);
}

namespace {

/// ln(1 + z) − z, without the cancellation of the direct form for small |z|.
double log1p_minus(double z) {
  return std::abs(z) >= 0.5 ? std::log1p(z) - z : log1p_remainder(z) - 0.5 * z * z;
}

/// c ∫ dv / (1 − κ v) from v_a to v_b (v_b ≥ v_a, 1 − κ v_b > 0): Armstrong–Frederick's
/// closed form, (c/κ) ln[(1 − κ v_a)/(1 − κ v_b)], in the form that stays accurate as κ → 0.
double recall_strain(double c, double kappa, double v_a, double v_b) {
  const double ratio = (v_b - v_a) / (1.0 - kappa * v_b);
  return c * ratio * log1p_ratio(kappa * ratio);
}

/// c ∫ κ v / (1 − κ v) dv from v_a to v_b = (c/κ) ln(1 + z) − c Δv, z = κ Δv / (1 − κ v_b):
/// for small z rewritten as (c/κ)(ln(1 + z) − z) + c z v_b, which does not cancel there.
double recall_linear(double c, double kappa, double v_a, double v_b) {
  if (kappa == 0.0 || !(v_b > v_a)) return 0.0;
  const double z = kappa * (v_b - v_a) / (1.0 - kappa * v_b);
  if (z < 0.5) return c * (log1p_minus(z) / kappa + z * v_b);
  return c * (std::log1p(z) / kappa - (v_b - v_a));
}

}  // namespace

double threshold_along(const ElementThreshold& threshold, double u_ref, double u) {
  const double start = std::max(u_ref, threshold.a);
  if (!(threshold.memory > 0.0) || !(u > start) || !(threshold.a < threshold.cap))
    return threshold.a;
  return std::min(threshold.cap, threshold.a + threshold.memory * (u - start));
}

ThresholdSlide slide_with_threshold(double c, double kappa, const ElementThreshold& threshold,
                                    double u_a, double u_b) {
  ThresholdSlide r;
  double a = threshold.a;
  r.threshold = threshold_along(threshold, u_a, u_b);
  const double w_b = 1.0 - kappa * Material::recalled(u_b, r.threshold);
  r.slope = c / w_b;
  if (!(w_b > 0.0)) {
    r.saturated = true;
    return r;
  }
  // The inner tail, u < −a: φ = u + a ≤ 0, the recall lessens the flow. There u φ = v² − a v
  // with v = u + a, hence the linear term's sign.
  if (u_a < -a) {
    const double v_a = u_a + a, v_b = std::min(u_b, -a) + a;
    r.strain += recall_strain(c, kappa, v_a, v_b);
    r.recall += recall_dissipation(c, kappa, v_a, v_b) - a * recall_linear(c, kappa, v_a, v_b);
  }
  // The dead zone: Prager's c du, no recall.
  const double dead_from = std::max(u_a, -a), dead_to = std::min(u_b, a);
  if (dead_to > dead_from) r.strain += c * (dead_to - dead_from);
  if (!(u_b > a)) return r;
  // The outer tail, u > a. With memory the threshold first grows, a = a₀ + β (u − u₀), so φ
  // = φ₀ + (1 − β)(u − u₀) and u = A + B φ with B = 1/(1 − β), A = u₀ − B φ₀: the strain is
  // B times the closed form in φ, the recall dissipation B (A ∫κφ/(1−κφ) + B ∫κφ²/(1−κφ)).
  double u_0 = std::max(u_a, a);
  if (threshold.memory > 0.0 && a < threshold.cap) {
    const double grown = u_0 + (threshold.cap - a) / threshold.memory;
    const double u_1 = std::min(u_b, grown);
    const double phi_0 = u_0 - a;
    if (threshold.memory < 1.0) {
      const double B = 1.0 / (1.0 - threshold.memory);
      const double phi_1 = phi_0 + (1.0 - threshold.memory) * (u_1 - u_0);
      r.strain += B * recall_strain(c, kappa, phi_0, phi_1);
      r.recall += B * (B * recall_dissipation(c, kappa, phi_0, phi_1) +
                       (u_0 - B * phi_0) * recall_linear(c, kappa, phi_0, phi_1));
    } else {
      // β = 1: the threshold follows the centre, φ stays at φ₀.
      const double w = 1.0 - kappa * phi_0;
      r.strain += c * (u_1 - u_0) / w;
      r.recall += c * kappa * phi_0 * 0.5 * (u_1 - u_0) * (u_1 + u_0) / w;
    }
    a = u_1 == grown ? threshold.cap : std::min(threshold.cap, a + threshold.memory * (u_1 - u_0));
    u_0 = u_1;
  }
  // The rest of the outer tail at a fixed threshold: φ = v = u − a, u φ = v² + a v.
  if (u_b > u_0) {
    const double v_a = u_0 - a, v_b = u_b - a;
    r.strain += recall_strain(c, kappa, v_a, v_b);
    r.recall += recall_dissipation(c, kappa, v_a, v_b) + a * recall_linear(c, kappa, v_a, v_b);
  }
  return r;
}

void ExactRun::reverse_if_needed(Point& pt, int s) const {
  if (s == pt.move) return;
  if (pt.move != 0) ++pt.events;  // a reversal: every element stops
  std::fill(pt.engaged.begin(), pt.engaged.end(), 0);
  pt.move = s;
}

MovePart ExactRun::part_in_move(const Point& pt, int j, double x_b, int s) const {
  if (kind_[j] == ElementKind::rigid) return MovePart::none;
  const double radius = material_.radius[j];
  const double x_s = pt.state.backstress[j] + s * radius;  // where it starts (started) to slide
  if (!pt.engaged[j] && !(s * (x_b - x_s) > 0.0)) return MovePart::none;
  if (kind_[j] != ElementKind::failure) return MovePart::slides;
  // The failure surface cannot be crossed under stress control. Reaching it exactly (to
  // rounding) is allowed: the element then sits on it without sliding.
  if (s * (x_b - x_s) > 8.0 * kEps * radius) return MovePart::crosses;
  return pt.engaged[j] ? MovePart::sits : MovePart::none;
}

bool ExactRun::slide_elements(Point& pt, double x_b, int s, Cause* cause, ElementSums* sums) {
  if (fading_) return slide_fading(pt, x_b, s, cause, sums);
  State& st = pt.state;
  const int n = model_.size();
  double dgamma_p = 0.0, plastic = 0.0, dissipated = 0.0, stored = 0.0;
  int active = 0;
  for (int j = 0; j < n; ++j) {
    const MovePart part = part_in_move(pt, j, x_b, s);
    if (part == MovePart::crosses) {
      cause->kind = Cause::failure_surface;
      cause->element = j;
      return false;
    }
    if (part == MovePart::sits) ++active;
    if (part != MovePart::slides) continue;
    const double radius = material_.radius[j];
    const double a = st.backstress[j];
    const double x_s = a + s * radius;  // where the element starts (or started) to slide
    const double c = material_.compliance[j];
    const double kappa = kappa_[j];
    const double b = x_b - s * radius;
    const double u_a = s * a, u_b = s * b, du = u_b - u_a;  // du ≥ 0
    double dg = 0.0, recall = 0.0;
    if (threshold_ && kappa > 0.0) {
      const ThresholdSlide slide =
          slide_with_threshold(c, kappa, element_threshold(pt, j), u_a, u_b);
      if (slide.saturated) {
        cause->kind = Cause::saturation;
        cause->element = j;
        return false;
      }
      dg = s * slide.strain;
      recall = slide.recall;
      if (memory_ > 0.0) st.threshold[j] = slide.threshold;
    } else {
      const double w_b = 1.0 - kappa * u_b;
      if (!(w_b > 0.0)) {
        cause->kind = Cause::saturation;
        cause->element = j;
        return false;
      }
      // Δγ_j = (s/ζ) ln[(1 − κ u_a)/(1 − κ u_b)] = s c (Δu/w_b) · ln(1+z)/z, z = κΔu/w_b,
      // which is c Δα at ζ = 0 and stays accurate for tiny ζ.
      const double ratio = du / w_b;
      dg = s * c * ratio * log1p_ratio(kappa * ratio);
      recall = recall_dissipation(c, kappa, u_a, u_b);
    }
    const double stored_j = c * (b - a) * (b + a) * 0.5;  // c Δ(α²)/2
    dgamma_p += dg;
    dissipated += radius * std::abs(dg) + recall;
    stored += stored_j;
    // ∫ x dγ_j: at ζ = 0 directly c Δ(x²)/2; with recall ∫(α + sR) dγ_j = R|Δγ_j| + c Δ(α²)/2
    // + the recall integral.
    plastic +=
        kappa == 0.0 ? c * (b - a) * (x_b + x_s) * 0.5 : radius * std::abs(dg) + stored_j + recall;
    st.backstress[j] = b;
    if (!pt.engaged[j]) {
      pt.engaged[j] = 1;
      ++pt.events;
    }
    ++active;
  }
  *sums = {dgamma_p, plastic, dissipated, stored, active};
  return true;
}

bool ExactRun::commit(Point& pt, double x_b, int s, Cause* cause) {
  State& st = pt.state;
  ElementSums sums;
  if (!slide_elements(pt, x_b, s, cause, &sums)) return false;
  const double dgamma_p = sums.dgamma_p, plastic = sums.plastic, dissipated = sums.dissipated,
               stored = sums.stored;
  const int active = sums.active;
  const double q_a = st.q;
  const double q_b = ratio_form_ ? scale_ * x_b : x_b;
  const double elastic_work = (q_b - q_a) * (q_b + q_a) / (2.0 * shear_);
  st.gamma_p += dgamma_p;
  st.plastic_work += scale_ * plastic;
  st.dissipation += scale_ * dissipated;
  st.stored_energy += scale_ * stored;
  st.work_dev += elastic_work + scale_ * plastic;
  st.work_total += elastic_work + scale_ * plastic;
  st.q = q_b;
  st.gamma = q_b / shear_ + st.gamma_p;
  st.active = active;
  st.direction = active > 0 ? s : 0;
  pt.x = x_b;
  return true;
}

void ExactRun::slip_on_failure(Point& pt, double dgamma, int s) {
  // The stress point stays on the failure surface (x = s R_f, centre 0): all further strain
  // is plastic strain of the failure element, dissipated entirely (R_f |Δγ|), none stored.
  State& st = pt.state;
  const double work = st.q * dgamma;  // q is constant here
  st.gamma_p += dgamma;
  st.plastic_work += work;
  st.dissipation += work;
  st.work_dev += work;
  st.work_total += work;
  st.gamma += dgamma;
  if (!pt.engaged[failure_]) {
    pt.engaged[failure_] = 1;
    ++pt.events;
  }
  st.active = static_cast<int>(std::count(pt.engaged.begin(), pt.engaged.end(), 1));
  st.direction = s;
}

double ExactRun::deviatoric_gain(const Point& pt, double y, int s, double* slope) const {
  const double x = pt.x + s * y;
  double gain = elastic_compliance_ * y, d = elastic_compliance_;
  for (int j = 0; j < model_.size(); ++j) {
    if (kind_[j] != ElementKind::finite) continue;
    const double radius = material_.radius[j];
    const double a = pt.state.backstress[j];
    if (!pt.engaged[j] && !(s * (x - (a + s * radius)) >= 0.0)) continue;
    const double c = material_.compliance[j];
    const double kappa = kappa_[j];
    const double u_a = s * a, u_b = s * x - radius;
    const double du = std::max(0.0, u_b - u_a);
    if (threshold_ && kappa > 0.0) {
      const ThresholdSlide slide =
          slide_with_threshold(c, kappa, element_threshold(pt, j), u_a, u_a + du);
      if (slide.saturated) {
        *slope = kInf;
        return kInf;
      }
      gain += slide.strain;
      d += slide.slope;
      continue;
    }
    const double w_b = 1.0 - kappa * u_b;
    if (!(w_b > 0.0)) {
      *slope = kInf;
      return kInf;
    }
    const double ratio = du / w_b;
    gain += c * ratio * log1p_ratio(kappa * ratio);
    d += c / w_b;
  }
  *slope = d;
  return gain;
}

bool ExactRun::move_stress(Point& pt, double x_b, double q_b, Cause* cause) {
  if (x_b == pt.x) return true;
  const int s = x_b > pt.x ? 1 : -1;
  reverse_if_needed(pt, s);
  if (!commit(pt, x_b, s, cause)) return false;
  if (ratio_form_) {
    // Keep q as prescribed (x = q/p rounds); the difference is a rounding of the elastic part.
    pt.state.gamma += (q_b - pt.state.q) / shear_;
    pt.state.q = q_b;
  }
  return true;
}

bool ExactRun::move_strain(Point& pt, double gamma_b, Cause* cause) {
  const double remaining = gamma_b - pt.state.gamma;
  if (remaining == 0.0) return true;
  const int s = remaining > 0.0 ? 1 : -1;
  const double target = std::abs(remaining);
  reverse_if_needed(pt, s);
  if (failure_ >= 0 && pt.engaged[failure_]) {
    slip_on_failure(pt, remaining, s);
    pt.state.gamma = gamma_b;
    return true;
  }
  // x moves in direction s by y ≥ 0 until γ reaches gamma_b. s·γ is convex and increasing
  // in y (each element's slope c/w grows, engagements add slope), so Newton started on the
  // left overshoots once and then converges monotonically from the right; a bracket guards
  // the failure surface and recall saturation, where it falls back to bisection.
  // The elastic part alone bounds the root: s·γ grows at least at the elastic rate.
  double hi = target / elastic_compliance_ * (1.0 + 4.0 * kEps);
  if (failure_ >= 0) {
    const double y_fail = std::max(0.0, material_.radius[failure_] - s * pt.x);
    double slope = 0.0;
    ++evaluations_;
    if (deviatoric_gain(pt, y_fail, s, &slope) <= target) {
      if (y_fail > 0.0 && !commit(pt, pt.x + s * y_fail, s, cause)) return false;
      slip_on_failure(pt, gamma_b - pt.state.gamma, s);
      pt.state.gamma = gamma_b;
      return true;
    }
    hi = std::min(hi, y_fail);
  }
  for (int j = 0; j < model_.size(); ++j)
    if (kind_[j] == ElementKind::finite && kappa_[j] > 0.0)
      hi = std::min(hi, material_.radius[j] + saturation_reach(j) - s * pt.x);
  double lo = 0.0, y = 0.0, slope = 0.0;
  ++evaluations_;
  double f = deviatoric_gain(pt, 0.0, s, &slope) - target;
  for (int iteration = 0; iteration < 200 && f != 0.0; ++iteration) {
    double next = y - f / slope;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const double step = std::abs(next - y);
    y = next;
    ++evaluations_;
    f = deviatoric_gain(pt, y, s, &slope) - target;
    if (f < 0.0) lo = y;
    if (f > 0.0) hi = y;
    if (step <= 2.0 * kEps * std::max(std::abs(pt.x), y)) break;
  }
  if (!commit(pt, pt.x + s * y, s, cause)) return false;
  pt.state.gamma = gamma_b;  // as prescribed: no drift of the controlled variable
  return true;
}

void ExactRun::update_pressure(Point& pt, double p_b) {
  State& st = pt.state;
  if (p_b == st.p) return;
  // ∫ p dε_v with ε_v = (p − p(0))/K, whatever p(t) did in between.
  const double work = (p_b - st.p) * (p_b + st.p) / (2.0 * bulk_);
  st.work_total += work;
  st.p = p_b;
  st.eps_v = (p_b - p_start_) / bulk_;
}

bool ExactRun::step(Point& pt, double t, Cause* cause) {
  ++increments_;
  const double p_b = path_.p.value(t);
  const double v = path_.q.value(t);
  if (quadrature_) {
    if (!(coupled_mode_ ? move_coupled(pt, t, cause) : move_quadrature(pt, t, cause))) return false;
  } else if (path_.q.control == Control::stress) {
    if (!move_stress(pt, ratio_form_ ? v / p_start_ : v, v, cause)) return false;
  } else if (!move_strain(pt, v, cause)) {
    return false;
  }
  if (!quadrature_) update_pressure(pt, p_b);
  pt.state.t = t;
  if (!(std::abs(pt.state.gamma) <= options_.collapse_strain)) {
    cause->kind = Cause::strain_limit;
    return false;
  }
  if (!(std::abs(pt.state.eps_v) <= options_.collapse_strain)) {
    cause->kind = Cause::volume_limit;
    return false;
  }
  return true;
}

}  // namespace shakedown::plasticity::exact_detail
