// The event-driven exact integrator (integrate.hpp). In 1D every element of the series
// form is a play operator of width R_j: its centre α_j only depends on the extremes of
// x, and within a monotone stretch of x the element's plastic strain, work, stored energy
// and dissipation are closed-form functions of the end points. The path is therefore cut
// at its breakpoints (where x may turn) and at the recorder's stop times, and each piece is
// one closed-form update: no time steps, no tolerances.
//
// Where the mean stress matters (pressure-dependent moduli, dilatancy, the stress-ratio
// form with p varying; docs/plasticity.md §5), the play operators still give every α_j and
// γ_j in closed form, and what depends on p(t) — the elastic shear strain ∫ dq/G(p), the
// plastic compaction ∫ D(η) |dγ^p|, and in the ratio form the works and the dissipation with
// their factor p — is a path integral along the stress path (rate independence: only the
// path in the (p, q) plane matters, not the speed). The paths it accepts are straight
// segments in (p, q) between breakpoints (the DEM path: p = P0 + q; tables; a constant p),
// so a piece is parametrised by λ ∈ [0, 1], (p, q) = (p_a, q_a) + λ (Δp, Δq): no time, no
// trigonometry, and the engagement of element j (x = x_s) is at a λ found in closed form.
// The piece is cut there (and where η changes sign, the kink of D) and each sub-piece
// integrated by Gauss–Legendre quadrature with kNodes nodes: the integrands are analytic on
// it, so the error falls like (length)^(2 kNodes); it is at rounding level (measured against
// CVODE at rtol 1e-12, tests/test_plasticity_exact.cpp).

#include <fmt/format.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "plasticity/integrate.hpp"

namespace shakedown::plasticity {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();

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

/// Gauss–Legendre nodes per sub-piece: the error of an 8-node rule on a half period of a
/// cosine path is ~(π/2)^17 · 8!⁴ / (17 · 16!³) ≈ 1e-15 of the integrand (docs/plasticity.md
/// §5), the sub-pieces between engagements are shorter still.
constexpr int kNodes = 8;

/// The rule on [−1, 1] by Golub–Welsch: the nodes are the eigenvalues of the Jacobi matrix
/// of the Legendre polynomials (off-diagonal k / √(4k² − 1)), the weights 2 v_0² from the
/// eigenvectors' first components.
struct GaussLegendre {
  std::array<double, kNodes> node{}, weight{};
  GaussLegendre() {
    Eigen::MatrixXd jacobi = Eigen::MatrixXd::Zero(kNodes, kNodes);
    for (int k = 1; k < kNodes; ++k)
      jacobi(k, k - 1) = jacobi(k - 1, k) = k / std::sqrt(4.0 * k * k - 1.0);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(jacobi);
    for (int i = 0; i < kNodes; ++i) {
      node[i] = solver.eigenvalues()(i);
      weight[i] = 2.0 * solver.eigenvectors()(0, i) * solver.eigenvectors()(0, i);
    }
  }
};

const GaussLegendre& gauss_legendre() {
  static const GaussLegendre rule;
  return rule;
}

/// What the quadrature of one piece adds (see the file comment).
struct PieceIntegrals {
  double gamma_e = 0.0;     ///< ∫ dq/G(p)
  double work_dev_e = 0.0;  ///< ∫ q dq/G(p)
  double eps_v_p = 0.0;     ///< ∫ D |dγ^p|
  double work_v_p = 0.0;    ///< ∫ p dε_v^p
  double work_q_p = 0.0;    ///< ∫ q dγ^p (ratio form)
  double dissipation = 0.0;  ///< ratio form: ∫ p Σ_j (R_j + κ_j u_j²)|dγ_j| − dp Σ_j c_j α_j²/2
};

/// One piece of the path as a straight segment in (p, q): (p_a, q_a) + λ (dp, dq).
struct Segment {
  double p_a = 0.0, q_a = 0.0, dp = 0.0, dq = 0.0;
};

enum class ElementKind : unsigned char {
  rigid,    ///< c = 0: never slides, never moves
  finite,   ///< 0 < c < ∞
  failure,  ///< c = ∞: the failure surface, centre fixed at 0
};

/// What ended an increment early.
struct Cause {
  enum Kind { none, failure_surface, saturation, strain_limit, volume_limit } kind = none;
  int element = -1;
};

/// The integrator's full state: the public State plus the flags that make the update exact.
struct Point {
  State state;
  double x = 0.0;                      ///< driving variable
  std::vector<unsigned char> engaged;  ///< element slides (α_j = x − s R_j) in direction `move`
  int move = 0;                        ///< direction x last moved in (0 before any motion)
  long events = 0;                     ///< engagements + reversals
  double gamma_e = 0.0;                ///< elastic shear strain (quadrature mode)
};

/// The closed-form part of one monotone move of x: what the sliding elements add.
struct ElementSums {
  double dgamma_p = 0.0, plastic = 0.0, dissipated = 0.0, stored = 0.0;
  int active = 0;
};

class ExactRun {
 public:
  ExactRun(const ModelParameters& model, const LoadPath& path, const IntegrationOptions& options)
      : model_(model), path_(path), options_(options), material_(model) {
    const int n = model.size();
    kind_.resize(n);
    kappa_.resize(n);
    for (int j = 0; j < n; ++j) {
      const double c = material_.compliance[j];
      kind_[j] = c == 0.0    ? ElementKind::rigid
                 : c == kInf ? ElementKind::failure
                             : ElementKind::finite;
      kappa_[j] = kind_[j] == ElementKind::finite ? material_.recall[j] * c : 0.0;
      if (kind_[j] == ElementKind::failure) failure_ = j;
    }
    ratio_form_ = model.form == SurfaceForm::stress_ratio;
    p_start_ = path.p.value(0.0);
    const bool p_varies =
        !(path.p.kind == Channel::Kind::cosine
              ? path.p.range == 0.0
              : std::all_of(path.p.values.begin(), path.p.values.end(),
                            [&](double v) { return v == path.p.values.front(); }));
    pressure_elastic_ = model.elasticity.exponent != 0.0;
    plastic_quadrature_ = model.dilatancy.rate != 0.0 || (ratio_form_ && p_varies);
    quadrature_ = pressure_elastic_ || plastic_quadrature_;
    shear_ = material_.shear(p_start_);
    bulk_ = material_.bulk(p_start_);
    // Stress form: x = q, so dγ^e/dx = 1/G. Ratio form (p constant): q = p x.
    scale_ = ratio_form_ ? p_start_ : 1.0;
    elastic_compliance_ = scale_ / shear_;
  }

  Response run();

 private:
  bool step(Point& pt, double t, Cause* cause);
  bool move_stress(Point& pt, double x_b, double q_b, Cause* cause);
  bool move_strain(Point& pt, double gamma_b, Cause* cause);
  bool commit(Point& pt, double x_b, int s, Cause* cause);
  bool slide_elements(Point& pt, double x_b, int s, Cause* cause, ElementSums* sums);
  /// Quadrature mode: the move from pt.state.t to t_b (both components stress-controlled).
  bool move_quadrature(Point& pt, double t_b, Cause* cause);
  /// Adds the integrals over λ ∈ [l0, l1] of `seg`, on which the engaged set is fixed.
  /// False if an engaged element saturates there.
  bool integrate_piece(const Point& pt, const Segment& seg, double l0, double l1, int s,
                       PieceIntegrals* out) const;
  /// The elastic shear integrals over the whole of `seg` (pressure-dependent G).
  void integrate_elastic(const Segment& seg, PieceIntegrals* out) const;
  /// The λ of `seg` where x = x_target (x is monotone along a straight segment).
  [[nodiscard]] double lambda_of(double x_target, const Segment& seg) const;
  /// ε_v^e(p) from p(0), and ∫ p dε_v^e from p_a to p_b, for K(p) = K0 (p/p_ref)^n.
  [[nodiscard]] double elastic_volumetric(double p) const;
  [[nodiscard]] double elastic_volumetric_work(double p_a, double p_b) const;
  void slip_on_failure(Point& pt, double dgamma, int s);
  void update_pressure(Point& pt, double p_b);
  /// s·(γ(x) − γ) for x = pt.x + s·y reached monotonically from pt, and its slope.
  double deviatoric_gain(const Point& pt, double y, int s, double* slope) const;
  void reverse_if_needed(Point& pt, int s) const;
  [[nodiscard]] std::string describe(const Cause& cause, const Point& at, double t_hit) const;

  const ModelParameters& model_;
  const LoadPath& path_;
  const IntegrationOptions& options_;
  Material material_;
  std::vector<ElementKind> kind_;
  std::vector<double> kappa_;  ///< ζ_j c_j
  int failure_ = -1;
  bool ratio_form_ = false, quadrature_ = false, pressure_elastic_ = false;
  /// The plastic parts need the quadrature too (dilatancy; ratio form with p varying), so
  /// pieces are cut at engagements; pressure-dependent moduli alone need one pass a piece.
  bool plastic_quadrature_ = false;
  std::vector<std::pair<double, int>> splits_;  ///< scratch of move_quadrature
  Point probe_;                                 ///< scratch of move_quadrature
  double p_start_ = 0.0, shear_ = 0.0, bulk_ = 0.0, scale_ = 1.0, elastic_compliance_ = 0.0;
  long increments_ = 0, evaluations_ = 0;
};

void ExactRun::reverse_if_needed(Point& pt, int s) const {
  if (s == pt.move) return;
  if (pt.move != 0) ++pt.events;  // a reversal: every element stops
  std::fill(pt.engaged.begin(), pt.engaged.end(), 0);
  pt.move = s;
}

bool ExactRun::slide_elements(Point& pt, double x_b, int s, Cause* cause, ElementSums* sums) {
  State& st = pt.state;
  const int n = model_.size();
  double dgamma_p = 0.0, plastic = 0.0, dissipated = 0.0, stored = 0.0;
  int active = 0;
  for (int j = 0; j < n; ++j) {
    if (kind_[j] == ElementKind::rigid) continue;
    const double radius = material_.radius[j];
    const double a = st.backstress[j];
    const double x_s = a + s * radius;  // where the element starts (or started) to slide
    if (!pt.engaged[j] && !(s * (x_b - x_s) > 0.0)) continue;
    if (kind_[j] == ElementKind::failure) {
      // The failure surface cannot be crossed under stress control. Reaching it exactly
      // (to rounding) is allowed: the element then sits on it without sliding.
      if (s * (x_b - x_s) > 8.0 * kEps * radius) {
        cause->kind = Cause::failure_surface;
        cause->element = j;
        return false;
      }
      if (pt.engaged[j]) ++active;
      continue;
    }
    const double c = material_.compliance[j];
    const double kappa = kappa_[j];
    const double b = x_b - s * radius;
    const double u_a = s * a, u_b = s * b, du = u_b - u_a;  // du ≥ 0
    const double w_b = 1.0 - kappa * u_b;
    if (!(w_b > 0.0)) {
      cause->kind = Cause::saturation;
      cause->element = j;
      return false;
    }
    // Δγ_j = (s/ζ) ln[(1 − κ u_a)/(1 − κ u_b)] = s c (Δu/w_b) · ln(1+z)/z, z = κΔu/w_b,
    // which is c Δα at ζ = 0 and stays accurate for tiny ζ.
    const double ratio = du / w_b;
    const double dg = s * c * ratio * log1p_ratio(kappa * ratio);
    const double recall = recall_dissipation(c, kappa, u_a, u_b);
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
      hi = std::min(hi, material_.radius[j] + 1.0 / kappa_[j] - s * pt.x);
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
    if (!move_quadrature(pt, t, cause)) return false;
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
      const double wj = 1.0 - kappa_[j] * u;
      if (!(wj > 0.0)) return false;  // saturated within the piece
      C += c / wj;
      if (ratio_form_) {
        elements += (material_.radius[j] + kappa_[j] * u * u) * c / wj;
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

std::string ExactRun::describe(const Cause& cause, const Point& at, double t_hit) const {
  const std::string when = fmt::format(
      "t = {:.10g} (cycle {})", t_hit,
      std::min<long>(path_.cycles, static_cast<long>(std::floor(t_hit / path_.period)) + 1));
  const char* x_name = ratio_form_ ? "q/p" : "q";
  switch (cause.kind) {
    case Cause::failure_surface:
      return fmt::format(
          "incremental collapse at {}: {} reaches the failure surface (surface {}, radius {:.6g}) "
          "and the prescribed stress keeps growing",
          when, x_name, cause.element + 1, material_.radius[cause.element]);
    case Cause::saturation: {
      const int j = cause.element;
      return fmt::format(
          "incremental collapse at {}: the recall of surface {} saturates (|alpha| -> "
          "1/(zeta c) = {:.6g}, |{}| -> {:.6g}) and its plastic strain grows without bound",
          when, j + 1, 1.0 / kappa_[j], x_name, material_.radius[j] + 1.0 / kappa_[j]);
    }
    case Cause::strain_limit:
      return fmt::format(
          "incremental collapse at {}: |gamma| = {:.6g} reaches the collapse "
          "strain {:.6g}",
          when, std::abs(at.state.gamma), options_.collapse_strain);
    case Cause::volume_limit:
      return fmt::format(
          "incremental collapse at {}: |eps_v| = {:.6g} reaches the collapse "
          "strain {:.6g}",
          when, std::abs(at.state.eps_v), options_.collapse_strain);
    case Cause::none:
      break;
  }
  return fmt::format("incremental collapse at {}", when);
}

Response ExactRun::run() {
  const auto start = std::chrono::steady_clock::now();
  Recorder recorder(model_, path_, options_.samples_per_cycle);
  const std::vector<double>& stops = recorder.stop_times();
  const std::vector<double> breaks = path_.breakpoints();

  Point pt;
  pt.state.p = p_start_;
  pt.state.backstress.assign(model_.size(), 0.0);
  pt.engaged.assign(model_.size(), 0);
  Point saved = pt, trial = pt;

  auto finish = [&](RunStatus status, std::string message, const State& final_state) {
    Response r = recorder.finish(status, std::move(message), "exact", final_state);
    r.steps = increments_;
    r.rhs_evaluations = evaluations_;
    r.events = pt.events;
    r.wall_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
  };
  // Advances to t; on collapse locates, by bisection in time, the last state the model can
  // carry (every failure criterion is monotone within a monotone piece of the path).
  Cause cause;
  double t_hit = 0.0;
  auto advance = [&](double t) {
    saved = pt;
    if (step(pt, t, &cause)) return true;
    double lo = saved.state.t, hi = t;
    t_hit = t;
    pt = saved;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      if (!(mid > lo && mid < hi)) break;
      trial = saved;
      Cause c;
      if (step(trial, mid, &c)) {
        lo = mid;
        pt = trial;
      } else {
        hi = t_hit = mid;
        cause = c;
      }
    }
    return false;
  };
  auto collapse = [&]() {
    std::string message = describe(cause, pt, t_hit);
    recorder.observe_extremum(pt.state);
    Response r = finish(RunStatus::collapse, std::move(message), pt.state);
    r.strain_limit = cause.kind == Cause::strain_limit || cause.kind == Cause::volume_limit;
    return r;
  };

  // The virgin state is at x = 0; a path that starts elsewhere is loaded to its start at t = 0.
  if (!advance(0.0)) return collapse();
  recorder.observe(pt.state);
  // Breakpoints within rounding of a stop time are that stop time (half periods).
  const double merge = 4.0 * kEps * path_.end_time();
  std::size_t next_break = 0;
  for (std::size_t k = 1; k < stops.size(); ++k) {
    const double t_stop = stops[k];
    while (next_break < breaks.size() && breaks[next_break] < t_stop - merge) {
      if (!advance(breaks[next_break])) return collapse();
      recorder.observe_extremum(pt.state);
      ++next_break;
    }
    while (next_break < breaks.size() && breaks[next_break] <= t_stop + merge) ++next_break;
    if (!advance(t_stop)) return collapse();
    recorder.observe(pt.state);
    if (options_.interrupt && options_.interrupt->load())
      return finish(
          RunStatus::interrupted,
          fmt::format("interrupted at t = {:.10g} after {} cycles", t_stop, recorder.cycles_done()),
          pt.state);
  }
  return finish(RunStatus::complete,
                fmt::format("complete: {} cycles, exact integrator", recorder.cycles_done()),
                pt.state);
}

bool constant_channel(const Channel& c) {
  if (c.kind == Channel::Kind::cosine) return c.range == 0.0;
  return std::all_of(c.values.begin(), c.values.end(),
                     [&](double v) { return v == c.values.front(); });
}

}  // namespace

bool exact_supports(const ModelParameters& model, const LoadPath& path, std::string* why) {
  auto no = [&](std::string reason) {
    if (why) *why = std::move(reason);
    return false;
  };
  if (!model.rate_independent())
    return no(fmt::format("viscoplastic regularisation (viscosity = {} > 0)", model.viscosity));
  if (model.recall_fading.on())
    return no(
        fmt::format("recall fading (recall_fading.strain = {} > 0)", model.recall_fading.strain));
  if (model.densification.on())
    return no(fmt::format("densification hardening (densification.hardening = {} > 0)",
                          model.densification.hardening));
  if (path.p.control == Control::strain)
    return no("a strain-controlled volumetric channel (eps_v prescribed instead of p)");
  // The quadrature mode (docs/plasticity.md §5): p(t) enters through K(p), G(p), D(q/p) or
  // x = q/p. It integrates stress-controlled paths from the virgin state on which p > 0 and
  // x is monotone between breakpoints.
  const bool ratio_varying = model.form == SurfaceForm::stress_ratio && !constant_channel(path.p);
  std::string term;
  if (model.elasticity.exponent != 0.0)
    term = fmt::format("pressure-dependent elastic moduli (elasticity.exponent = {})",
                       model.elasticity.exponent);
  else if (model.dilatancy.rate != 0.0)
    term = fmt::format("dilatancy (dilatancy.rate = {})", model.dilatancy.rate);
  else if (ratio_varying)
    term = "the stress_ratio form with a varying mean stress p";
  if (!term.empty()) {
    if (path.q.control == Control::strain)
      return no(term + " on a strain-controlled shear channel (gamma prescribed)");
    if (path.q.value(0.0) != 0.0)
      return no(term + fmt::format(" on a path that starts at q = {:.6g} (not the virgin q = 0)",
                                   path.q.value(0.0)));
    const double p_min = path.p.kind == Channel::Kind::cosine
                             ? std::min(path.p.base, path.p.base + path.p.range)
                             : *std::min_element(path.p.values.begin(), path.p.values.end());
    if (!(p_min > 0.0))
      return no(term + fmt::format(" on a path whose mean stress reaches p = {:.6g} <= 0", p_min));
    // The quadrature follows straight segments in (p, q) between breakpoints: p constant,
    // p and q both tables (linear between the knots of both), or both cosines of one period
    // (affine in the same phase).
    const bool same_cosine = path.p.kind == Channel::Kind::cosine &&
                             path.q.kind == Channel::Kind::cosine && path.p.period == path.q.period;
    const bool both_tables =
        path.p.kind == Channel::Kind::table && path.q.kind == Channel::Kind::table;
    if (!constant_channel(path.p) && !same_cosine && !both_tables)
      return no(term +
                " where p and q are not both tables or both the same cosine (the stress path is "
                "not a straight segment between breakpoints)");
  }
  if (why) why->clear();
  return true;
}

Response simulate_exact(const ModelParameters& model, const LoadPath& path,
                        const IntegrationOptions& options) {
  validate(model);
  std::string why;
  if (!exact_supports(model, path, &why))
    throw Error(
        fmt::format("the exact integrator does not support {}: it is outside its closed "
                    "forms; use the cvode-bdf integrator",
                    why));
  return ExactRun(model, path, options).run();
}

}  // namespace shakedown::plasticity
