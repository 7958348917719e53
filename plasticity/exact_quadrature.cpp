// The path integrals of the exact integrator (exact_run.hpp) where the mean stress matters:
// pressure-dependent moduli, dilatancy, the stress-ratio form with p varying (see exact.cpp).

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>

#include "common/error.hpp"
#include "plasticity/detail/exact_run.hpp"

namespace shakedown::plasticity::exact_detail {

void gauss_legendre_rule(int m, double* node, double* weight) {
  // Golub–Welsch: the nodes are the eigenvalues of the Jacobi matrix of the Legendre
  // polynomials (off-diagonal k / √(4k² − 1)), the weights 2 v_0² from the eigenvectors' first
  // components.
  Eigen::MatrixXd jacobi = Eigen::MatrixXd::Zero(m, m);
  for (int k = 1; k < m; ++k)
    jacobi(k, k - 1) = jacobi(k - 1, k) = k / std::sqrt(4.0 * k * k - 1.0);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(jacobi);
  for (int i = 0; i < m; ++i) {
    node[i] = solver.eigenvalues()(i);
    weight[i] = 2.0 * solver.eigenvectors()(0, i) * solver.eigenvectors()(0, i);
  }
}

namespace {

/// Gauss–Legendre nodes per sub-piece: the error of an 8-node rule on a half period of a
/// cosine path is ~(π/2)^17 · 8!⁴ / (17 · 16!³) ≈ 1e-15 of the integrand (docs/plasticity.md
/// §5), the sub-pieces between engagements are shorter still.
constexpr int kNodes = 8;

struct GaussLegendre {
  std::array<double, kNodes> node{}, weight{};
  GaussLegendre() { gauss_legendre_rule(kNodes, node.data(), weight.data()); }
};

const GaussLegendre& gauss_legendre() {
  static const GaussLegendre rule;
  return rule;
}

}  // namespace

double ExactRun::elastic_volumetric(double p) const {
  const Elasticity& e = model_.elasticity;
  if (e.exponent == 0.0) return (p - p_start_) / bulk_;
  const double pr = e.reference_pressure;
  if (e.exponent == 1.0) return pr / e.bulk_modulus * std::log(p / p_start_);
  const double m = 1.0 - e.exponent;
  return pr / (e.bulk_modulus * m) * (std::pow(p / pr, m) - std::pow(p_start_ / pr, m));
}

double ExactRun::elastic_volumetric_work(double p_a, double p_b) const {
  const Elasticity& e = model_.elasticity;
  if (e.exponent == 0.0) return (p_b - p_a) * (p_b + p_a) / (2.0 * bulk_);
  const double pr = e.reference_pressure, m = 2.0 - e.exponent;
  return pr * pr / (e.bulk_modulus * m) * (std::pow(p_b / pr, m) - std::pow(p_a / pr, m));
}

double ExactRun::lambda_of(double x_target, const Segment& seg) const {
  // Stress form x = q_a + λ dq; ratio form x = (q_a + λ dq)/(p_a + λ dp).
  const double lambda = ratio_form_ ? (x_target * seg.p_a - seg.q_a) / (seg.dq - x_target * seg.dp)
                                    : (x_target - seg.q_a) / seg.dq;
  return std::clamp(lambda, 0.0, 1.0);
}

void ExactRun::integrate_elastic(const Segment& seg, PieceIntegrals* out) const {
  // ∫ dq/G(p) and ∫ q dq/G(p) along the whole piece: smooth, no cut needed.
  const GaussLegendre& rule = gauss_legendre();
  for (int i = 0; i < kNodes; ++i) {
    const double lambda = 0.5 + 0.5 * rule.node[i], w = 0.5 * rule.weight[i];
    const double p = seg.p_a + lambda * seg.dp, q = seg.q_a + lambda * seg.dq;
    const double g = material_.shear(p);
    out->gamma_e += w * seg.dq / g;
    out->work_dev_e += w * q * seg.dq / g;
  }
}

bool ExactRun::integrate_piece(const Point& pt, const Segment& seg, double l0, double l1, int s,
                               PieceIntegrals* out) const {
  if (!plastic_quadrature_ || !(l1 > l0)) return true;
  const int n = model_.size();
  bool sliding = false;
  for (int j = 0; j < n && !sliding; ++j)
    sliding = kind_[j] == ElementKind::finite && pt.engaged[j];
  if (!sliding) {
    // Elastic sub-piece: nothing flows; in the ratio form only ψ's pressure term, closed form.
    if (ratio_form_) {
      double frozen = 0.0;
      for (int j = 0; j < n; ++j)
        if (kind_[j] == ElementKind::finite)
          frozen += 0.5 * material_.compliance[j] * pt.state.backstress[j] * pt.state.backstress[j];
      out->dissipation -= seg.dp * (l1 - l0) * frozen;
    }
    return true;
  }
  const GaussLegendre& rule = gauss_legendre();
  const double mid = 0.5 * (l0 + l1), half = 0.5 * (l1 - l0);
  const bool dilatant = model_.dilatancy.rate != 0.0;
  // The rates below are derivatives with respect to λ.
  const double pdot = seg.dp, qdot = seg.dq;
  for (int i = 0; i < kNodes; ++i) {
    const double lambda = mid + half * rule.node[i], w = half * rule.weight[i];
    const double p = seg.p_a + lambda * seg.dp, q = seg.q_a + lambda * seg.dq;
    const double x = material_.driving(p, q);
    const double xdot = ratio_form_ ? (qdot - x * pdot) / p : qdot;
    // C = dγ^p/dx of the engaged elements; the element terms of the ratio-form dissipation.
    double C = 0.0, elements = 0.0, frozen_or_tied = 0.0;
    for (int j = 0; j < n; ++j) {
      if (kind_[j] != ElementKind::finite) continue;
      const double c = material_.compliance[j];
      if (!pt.engaged[j]) {
        const double a = pt.state.backstress[j];
        if (ratio_form_) frozen_or_tied += 0.5 * c * a * a;
        continue;
      }
      const double u = s * x - material_.radius[j];
      // φ(u): u itself for plain recall; beyond the threshold (as it grows with memory).
      const double phi = threshold_ && kappa_[j] > 0.0
                             ? Material::recalled(u, threshold_along(element_threshold(pt, j),
                                                                     s * pt.state.backstress[j], u))
                             : u;
      const double wj = 1.0 - kappa_[j] * phi;
      if (!(wj > 0.0)) return false;  // saturated within the piece
      C += c / wj;
      if (ratio_form_) {
        elements += (material_.radius[j] + kappa_[j] * u * phi) * c / wj;
        frozen_or_tied += 0.5 * c * u * u;
      }
    }
    const double flow = s * xdot * C;  // |γ̇^p|
    const double compaction = dilatant ? material_.dilatancy(p, q) * flow : 0.0;
    out->eps_v_p += w * compaction;
    out->work_v_p += w * p * compaction;
    if (ratio_form_) {
      out->work_q_p += w * q * C * xdot;
      out->dissipation += w * (p * elements * s * xdot - pdot * frozen_or_tied);
    }
  }
  return true;
}

bool ExactRun::move_quadrature(Point& pt, double t_b, Cause* cause) {
  State& st = pt.state;
  const double p_a = st.p, q_a = st.q;
  const double p_b = path_.p.value(t_b), q_b = path_.q.value(t_b);
  const double x_b = material_.driving(p_b, q_b);
  const int n = model_.size();
  const int s = x_b > pt.x ? 1 : (x_b < pt.x ? -1 : (pt.move != 0 ? pt.move : 1));
  if (x_b != pt.x) reverse_if_needed(pt, s);
  // Where the engaged set changes within the piece (and η = 0, the kink of D): in x, then
  // in t. A failure surface cannot be crossed under stress control (as in commit).
  std::vector<std::pair<double, int>>& splits = splits_;
  splits.clear();
  for (int j = 0; j < n && plastic_quadrature_; ++j) {
    if (kind_[j] == ElementKind::rigid || pt.engaged[j]) continue;
    const double x_s = st.backstress[j] + s * material_.radius[j];
    if (!(s * (x_b - x_s) > 0.0)) continue;
    if (kind_[j] == ElementKind::failure) {
      if (s * (x_b - x_s) > 8.0 * kEps * material_.radius[j]) {
        cause->kind = Cause::failure_surface;
        cause->element = j;
        return false;
      }
      continue;
    }
    splits.emplace_back(x_s, j);
  }
  if (plastic_quadrature_ && pt.x * x_b < 0.0) splits.emplace_back(0.0, -1);
  // The kinks of φ: where an element's u = s x − R_j crosses ∓a_j, and with memory where its
  // threshold starts to grow and reaches its cap. The integrand is analytic between them.
  for (int j = 0; j < n && plastic_quadrature_ && threshold_; ++j) {
    if (kind_[j] != ElementKind::finite || !(kappa_[j] > 0.0)) continue;
    const ElementThreshold th = element_threshold(pt, j);
    const double u_ref = s * st.backstress[j];
    const double grow_from = std::max(u_ref, th.a);
    const double kinks[] = {
        -th.a, th.a, memory_ > 0.0 && th.a < th.cap ? grow_from + (th.cap - th.a) / memory_ : th.a};
    for (const double u : kinks) {
      const double x = s * (u + material_.radius[j]);
      if (s * (x - pt.x) > 0.0 && s * (x_b - x) > 0.0) splits.emplace_back(x, -1);
    }
  }
  std::sort(splits.begin(), splits.end(),
            [s](const auto& a, const auto& b) { return s * a.first < s * b.first; });
  // ψ_a for the ratio form's stored energy (a state function, p Σ c_j α_j² / 2).
  auto stored_energy = [&](double p) {
    double sum = 0.0;
    for (int j = 0; j < n; ++j)
      if (kind_[j] == ElementKind::finite)
        sum += 0.5 * material_.compliance[j] * st.backstress[j] * st.backstress[j];
    return p * sum;
  };
  const double psi_a = ratio_form_ && plastic_quadrature_ ? stored_energy(p_a) : 0.0;
  PieceIntegrals in;
  const Segment seg{p_a, q_a, p_b - p_a, q_b - q_a};
  if (pressure_elastic_) integrate_elastic(seg, &in);
  double from = 0.0;
  probe_ = pt;  // the engaged set as it grows through the piece
  for (const auto& [x_s, j] : splits) {
    const double to = std::max(from, lambda_of(x_s, seg));
    if (!integrate_piece(probe_, seg, from, to, s, &in)) {
      cause->kind = Cause::saturation;
      return false;
    }
    if (j >= 0) probe_.engaged[j] = 1;
    from = to;
  }
  if (!integrate_piece(probe_, seg, from, 1.0, s, &in)) {
    cause->kind = Cause::saturation;
    for (int j = 0; j < n; ++j)
      if (kappa_[j] > 0.0 && probe_.engaged[j]) cause->element = j;
    return false;
  }
  ElementSums sums;
  const bool moved = x_b != pt.x;
  if (moved && !slide_elements(pt, x_b, s, cause, &sums)) return false;
  // γ^p, α exact; the rest from the quadrature (and closed forms where they exist).
  st.gamma_p += sums.dgamma_p;
  pt.gamma_e += pressure_elastic_ ? in.gamma_e : (q_b - q_a) / shear_;
  const double elastic_dev =
      pressure_elastic_ ? in.work_dev_e : (q_b - q_a) * (q_b + q_a) / (2.0 * shear_);
  // The ratio form's works carry the factor p: by quadrature where p varies along the piece;
  // at constant p (pressure-dependent moduli alone) the closed forms times p (scale_), as in
  // commit(). The stress form: scale_ = 1.
  const bool ratio_quadrature = ratio_form_ && plastic_quadrature_;
  const double plastic_dev = ratio_quadrature ? in.work_q_p : scale_ * sums.plastic;
  st.eps_v_p += in.eps_v_p;
  st.plastic_work += plastic_dev + in.work_v_p;
  if (ratio_quadrature) {
    st.dissipation += in.dissipation + in.work_v_p;
    st.stored_energy += stored_energy(p_b) - psi_a;
  } else {
    st.dissipation += scale_ * sums.dissipated + in.work_v_p;
    st.stored_energy += scale_ * sums.stored;
  }
  st.work_dev += elastic_dev + plastic_dev;
  st.work_total += elastic_dev + plastic_dev + elastic_volumetric_work(p_a, p_b) + in.work_v_p;
  st.p = p_b;
  st.q = q_b;
  st.gamma = pt.gamma_e + st.gamma_p;
  st.eps_v = elastic_volumetric(p_b) + st.eps_v_p;
  if (moved) {
    st.active = sums.active;
    st.direction = sums.active > 0 ? s : 0;
  }
  pt.x = x_b;
  return true;
}

}  // namespace shakedown::plasticity::exact_detail
