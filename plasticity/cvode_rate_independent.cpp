// The rate-independent CVODE formulation (cvode_formulation.hpp): one mode (k sliding
// surfaces, direction s) at a time, events as root functions, with recall fading and
// densification hardening (docs/plasticity.md §2, §3).

#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "plasticity/detail/cvode_formulation.hpp"

namespace shakedown::plasticity::cvode {

namespace {

// Recall saturation is declared at 1 − ζ c s α = kSaturation: the plastic strain still to
// come before the true singularity is ln(1/kSaturation)/ζ, far beyond any collapse strain.
constexpr double kSaturation = 1e-9;

// Root-function slots; kRootDetach follows them only with densification hardening.
enum RootSlot : int { kRootA = 0, kRootB, kRootSaturation, kRootGamma, kRootEpsV, kRiRoots };
constexpr int kRootDetach = kRiRoots;

}  // namespace

RateIndependent::RateIndependent(const ModelParameters& model, const LoadPath& path,
                                 const IntegrationOptions& options)
    : Formulation(model, path, options) {
  alpha_.assign(n_, 0.0);
  fading_ = model.recall_fading.on();
  densify_ = model.densification.on();
  // Absolute states of the optional terms after p and q (none without them: the state,
  // and so CVODE's steps, stay what they were before these terms existed).
  if (fading_) ik_ = size_++;
  if (densify_) ic_ = size_++;
  // The threshold's memory: one state per element, then two roots per element (the kinks
  // of φ at |α_j| = a_j, and a_j reaching its cap).
  if (model.recall_threshold.has_memory()) {
    memory_ = model.recall_threshold.memory;
    it_ = size_;
    size_ += n_;
    capped_.assign(n_, 0);
  }
  if (model.recall_threshold.on()) root_threshold_ = kRiRoots + (densify_ ? 1 : 0);
}

int RateIndependent::root_count() const {
  return kRiRoots + (densify_ ? 1 : 0) + (root_threshold_ >= 0 ? 2 * n_ : 0);
}

void RateIndependent::own_tolerances(double* at, double atol, double x_scale) const {
  if (it_ < 0) return;
  for (int j = 0; j < n_; ++j) {
    const double c = compliance_[j];
    at[it_ + j] = (c > 0.0 && std::isfinite(c)) ? atol / c : atol * x_scale;
  }
}

std::vector<int> RateIndependent::root_directions() const {
  std::vector<int> d(root_count(), 0);
  d[kRootA] = k_ == 0 ? 1 : -1;
  d[kRootB] = 1;
  d[kRootSaturation] = -1;
  d[kRootGamma] = 1;
  d[kRootEpsV] = 1;
  if (densify_) d[kRootDetach] = -1;
  return d;  // the threshold roots: both directions (0)
}

RateIndependent::EvalStatus RateIndependent::eval(double t, const double* y, int k, int s,
                                                  Rates& r) const {
  const double p = p_of(t, y), q = q_of(t, y);
  r.p = p;
  r.q = q;
  if (!pressure_ok(p) || !std::isfinite(q)) {
    rhs_problem_ = "p = " + number_text(p) +
                   " is not positive (needed by the stress-ratio form, "
                   "pressure-dependent moduli or dilatancy)";
    return EvalStatus::bad_pressure;
  }
  const double K = material_.bulk(p), G = material_.shear(p);
  const double D = dilatancy(p, q);
  const double x = material_.driving(p, q);
  const double sx = material_.work_scale(p);
  r.x = x;
  // ẋ = a ṗ + b q̇
  const double a = ratio_ ? -x / p : 0.0, b = ratio_ ? 1.0 / p : 1.0;
  const double ds = D * s;
  double pdot = p_strain_ ? 0.0 : path_.p.rate(t);
  double qdot = q_strain_ ? 0.0 : path_.q.rate(t);
  const double ev_given = p_strain_ ? path_.p.rate(t) : 0.0;
  const double g_given = q_strain_ ? path_.q.rate(t) : 0.0;

  if (k > failure_index_) {
    // Failure mode: ẋ = 0, the failure element slides freely at λ.
    double lambda = 0.0;
    if (!p_strain_ && !q_strain_) return EvalStatus::infeasible;
    if (!p_strain_ && q_strain_) {
      qdot = -a * pdot / b;
      lambda = g_given - qdot / G;
    } else if (p_strain_ && !q_strain_) {
      if (std::abs(a) < 1e-14 || std::abs(D) < 1e-14) return EvalStatus::infeasible;
      pdot = -b * qdot / a;
      lambda = (ev_given - pdot / K) / ds;
    } else {
      const double den = 1.0 / K + ds * a / (b * G);
      if (!(std::abs(den) > 1e-12 / K)) return EvalStatus::infeasible;
      pdot = (ev_given - ds * g_given) / den;
      qdot = -a * pdot / b;
      lambda = g_given - qdot / G;
    }
    r.pdot = pdot;
    r.qdot = qdot;
    r.xdot = 0.0;
    r.gamma_p_dot = lambda;
    r.eps_v_p_dot = ds * lambda;
    r.eps_v_dot = pdot / K + r.eps_v_p_dot;
    r.gamma_dot = qdot / G + lambda;
    r.multiplier = s * lambda;
    r.dissipation_rate = sx * s * radius_[failure_index_] * lambda + p * r.eps_v_p_dot;
    r.stored_rate = 0.0;
    // Only the failure element slides: κ grows, the hardening elements (and ε_c) do not.
    r.kappa_dot = std::abs(lambda);
    return EvalStatus::ok;
  }

  // Regular mode: γ̇^p = C ẋ, C = Σ_{j<k} c_j / (1 − ζ_j c_j s α_j), α_j = x − s R_j.
  // With densification (docs/plasticity.md §3) the sliding surfaces grow at
  // Ṙ_j = R⁰_j h ε̇_c, ε̇_c = D⁺ |γ̇^p|, so s α̇_j = s ẋ − Ṙ_j and |γ̇^p| = C s ẋ / (1 + h D⁺ B),
  // B = Σ_j w_j R⁰_j: C below becomes C / (1 + h D⁺ B).
  double C = 0.0, diss_lin = 0.0, diss_abs = 0.0, stored_coef = 0.0;
  double B = 0.0, densify_diss = 0.0, densify_stored = 0.0;
  for (int j = 0; j < k; ++j) {
    const double cj = compliance_[j];
    if (cj == 0.0) continue;
    const double rj = radius_at(j, y);
    const double zj = recall_at(j, y);
    const double aj = x - s * rj;
    // φ_j: the part of the centre's excursion the recall acts on (α_j itself without a
    // threshold).
    const double phi = threshold_.empty() ? aj : Material::recalled(aj, threshold_at(j, y));
    const double u = 1.0 - zj * cj * s * phi;
    if (!(u > 0.0)) {
      rhs_problem_ = "recall of element " + std::to_string(j + 1) + " is saturated";
      return EvalStatus::saturated;
    }
    const double w = cj / u;
    C += w;
    diss_lin += s * rj * w;
    diss_abs += zj * cj * aj * phi * w;
    stored_coef += cj * aj;
    if (densify_) {
      B += w * radius_[j];
      densify_diss += (rj + zj * cj * aj * phi) * w * radius_[j];
      densify_stored += cj * aj * radius_[j];
    }
  }
  const double h = model_.densification.hardening;
  const double d_plus = densify_ ? std::max(D, 0.0) : 0.0;
  if (densify_) {
    r.detach = k > 0 ? 1.0 + h * d_plus * (B - radius_[k - 1] * C) : 1.0;
    C /= 1.0 + h * d_plus * B;
  }
  // ε̇_v = m11 ṗ + m12 q̇, γ̇ = m21 ṗ + m22 q̇ (with ε̇_v^p = D s γ̇^p).
  const double m11 = 1.0 / K + ds * C * a, m12 = ds * C * b;
  const double m21 = C * a, m22 = 1.0 / G + C * b;
  if (p_strain_ && q_strain_) {
    const double det = m11 * m22 - m12 * m21;
    if (!(std::abs(det) > 1e-12 * (1.0 / K) * (1.0 / G))) return EvalStatus::infeasible;
    pdot = (ev_given * m22 - m12 * g_given) / det;
    qdot = (m11 * g_given - m21 * ev_given) / det;
  } else if (q_strain_) {
    qdot = (g_given - m21 * pdot) / m22;
  } else if (p_strain_) {
    if (!(std::abs(m11) > 1e-12 / K)) return EvalStatus::infeasible;
    pdot = (ev_given - m12 * qdot) / m11;
  }
  const double xdot = a * pdot + b * qdot;
  r.pdot = pdot;
  r.qdot = qdot;
  r.xdot = xdot;
  r.gamma_p_dot = C * xdot;
  r.eps_v_p_dot = ds * r.gamma_p_dot;
  r.eps_v_dot = pdot / K + r.eps_v_p_dot;
  r.gamma_dot = qdot / G + r.gamma_p_dot;
  r.multiplier = s * xdot;
  r.dissipation_rate = sx * (diss_lin * xdot + diss_abs * std::abs(xdot)) + p * r.eps_v_p_dot;
  r.stored_rate = sx * stored_coef * xdot;
  r.kappa_dot = std::abs(r.gamma_p_dot);
  if (densify_) {
    // |γ̇_j| = w_j (s ẋ − R⁰_j h ε̇_c): the growth of the surfaces takes its share off every
    // element's flow, off its dissipation and off the stored energy (α̇_j = ẋ − s Ṙ_j).
    r.eps_c_dot = d_plus * std::abs(r.gamma_p_dot);
    r.dissipation_rate -= sx * h * r.eps_c_dot * densify_diss;
    r.stored_rate -= sx * s * h * r.eps_c_dot * densify_stored;
  }
  return EvalStatus::ok;
}

int RateIndependent::rhs(double t, const double* y, double* ydot) {
  Rates r;
  const EvalStatus status = eval(t, y, k_, s_, r);
  if (status != EvalStatus::ok) {
    if (status == EvalStatus::infeasible)
      rhs_problem_ = "the mixed-control rate equations are singular";
    return 1;  // recoverable: CVODE retries with a smaller step
  }
  if (ik_ >= 0) ydot[ik_] = r.kappa_dot;
  if (ic_ >= 0) ydot[ic_] = r.eps_c_dot;
  if (it_ >= 0) {
    // A sliding element's threshold takes up the share β of its centre's outward motion
    // beyond it: s α̇_j = s ẋ − Ṙ_j while u = s α_j > a_j, until the cap.
    const double h = model_.densification.hardening;
    for (int j = 0; j < n_; ++j) {
      double rate = 0.0;
      if (j < k_ && j < failure_index_ && !capped_[j] && recall_[j] > 0.0 && compliance_[j] > 0.0 &&
          s_ * (r.x - s_ * radius_at(j, y)) > threshold_at(j, y)) {
        const double growth = densify_ ? radius_[j] * h * r.eps_c_dot : 0.0;
        rate = memory_ * std::max(0.0, s_ * r.xdot - growth);
      }
      ydot[it_ + j] = rate;
    }
  }
  return finish_rhs(t, y, r, ydot);
}

// The rates depend on the state only through p and q (when strain-controlled; otherwise
// the Jacobian is zero). Those ≤ 2 columns are taken by forward differences of the rate
// function: the tied backstresses, the mixed-control solve and K(p), G(p), D(p, q) make an
// analytic form long for no gain — this problem is not stiff.
int RateIndependent::jacobian(double t, N_Vector yv, N_Vector fy, SUNMatrix J, N_Vector t1,
                              N_Vector t2) {
  const double* y = N_VGetArrayPointer(yv);
  SUNMatZero(J);
  const double* f0 = N_VGetArrayPointer(fy);
  for (int col : {ip_, iq_}) {
    if (col < 0) continue;
    N_VScale(1.0, yv, t1);
    double* yp = N_VGetArrayPointer(t1);
    const double h = 1e-7 * std::max(std::abs(y[col]), stress_scale_);
    yp[col] += h;
    const double hh = yp[col] - y[col];
    if (rhs(t, yp, N_VGetArrayPointer(t2)) != 0) continue;
    ++jac_rhs_evals_;
    const double* f1 = N_VGetArrayPointer(t2);
    for (int i = 0; i < size_; ++i) SM_ELEMENT_D(J, i, col) = (f1[i] - f0[i]) / hh;
  }
  return 0;
}

void RateIndependent::roots(double t, const double* y, double* g) {
  const int n = n_;
  const double cs = options_.collapse_strain;
  const double gamma = gamma_of(t, y), eps_v = eps_v_of(t, y);
  g[kRootGamma] = std::abs(gamma) - cs;
  g[kRootEpsV] = std::abs(eps_v) - cs;
  const int k = k_, s = s_;
  const double p = p_of(t, y), q = q_of(t, y);
  const double x = material_.driving(p, q);
  // The kinks of the threshold recall of the sliding elements: |α_j| = a_j (u = ±a_j) and,
  // with memory, a_j reaching its cap. Frozen elements have none.
  if (root_threshold_ >= 0)
    for (int j = 0; j < n; ++j) {
      double* gj = g + root_threshold_ + 2 * j;
      gj[0] = gj[1] = 1.0;
      if (j >= k || j >= failure_index_ || recall_[j] == 0.0 || compliance_[j] == 0.0) continue;
      gj[0] = std::abs(x - s * radius_at(j, y)) - threshold_at(j, y);
      if (it_ >= 0 && !capped_[j]) gj[1] = threshold_[j] - y[it_ + j];
    }
  if (k == 0) {
    const double d = x - alpha_[0];
    g[kRootA] = d - radius_at(0, y);
    g[kRootB] = -d - radius_at(0, y);
    g[kRootSaturation] = 1.0;
    if (densify_) g[kRootDetach] = 1.0;
    return;
  }
  Rates r;
  const EvalStatus status = eval(t, y, k, s, r);
  g[kRootA] = status == EvalStatus::ok ? r.multiplier : 1.0;
  g[kRootB] = 1.0;
  if (k < n && k <= failure_index_ && !(touching_failure_ && k == failure_index_))
    g[kRootB] = s * (x - alpha_[k]) - radius_at(k, y);
  double umin = 1.0;
  if (k <= failure_index_)
    for (int j = 0; j < k; ++j) {
      if (recall_[j] == 0.0 || compliance_[j] == 0.0) continue;
      const double aj = x - s * radius_at(j, y);
      const double phi = threshold_.empty() ? aj : Material::recalled(aj, threshold_at(j, y));
      umin = std::min(umin, 1.0 - recall_at(j, y) * compliance_[j] * s * phi);
    }
  g[kRootSaturation] = umin - kSaturation;
  if (densify_) g[kRootDetach] = status == EvalStatus::ok ? r.detach : 1.0;
}

void RateIndependent::on_roots(double t, const double* y, const int* found) {
  if (it_ >= 0)
    for (int j = 0; j < n_; ++j)
      if (found[root_threshold_ + 2 * j + 1] != 0) capped_[j] = 1;
  if (found[kRootGamma] != 0 || found[kRootEpsV] != 0)
    throw RunEnd{RunStatus::collapse,
                 std::string("collapse: |") + (found[kRootGamma] ? "γ" : "ε_v") +
                     "| exceeded collapse_strain = " + number_text(options_.collapse_strain) +
                     " at " + describe(t, y),
                 true};
  if (found[kRootSaturation] != 0)
    throw RunEnd{RunStatus::collapse,
                 "incremental collapse: recall saturated at " + describe(t, y)};
}

void RateIndependent::start(double t, double t_next, double* y) {
  Formulation::start(t, t_next, y);
  if (it_ >= 0)
    for (int j = 0; j < n_; ++j) y[it_ + j] = material_.virgin_threshold(j);
  // A path starting outside the innermost surfaces drags them there without strain.
  const double x0 = material_.driving(p_of(t, y), q_of(t, y));
  for (int j = 0; j < failure_index_; ++j)
    if (std::abs(x0) > radius_[j]) alpha_[j] = x0 - sign_of(x0) * radius_[j];
  decide(t, t_next, y);
}

double RateIndependent::backstress(int j, const Rates& r, const double* y) const {
  return (j < k_ && j < failure_index_) ? r.x - s_ * radius_at(j, y) : alpha_[j];
}

void RateIndependent::fill_surfaces(const double* y, double x, State& st) const {
  if (ik_ >= 0) st.kappa = y[ik_];
  if (ic_ >= 0) st.eps_c = y[ic_];
  for (int j = 0; j < n_; ++j)
    st.backstress[j] = (j < k_ && j < failure_index_) ? x - s_ * radius_at(j, y) : alpha_[j];
  if (it_ >= 0) {
    st.threshold.resize(n_);
    for (int j = 0; j < n_; ++j) st.threshold[j] = threshold_at(j, y);
  }
  st.active = k_;
  st.direction = k_ > 0 ? s_ : 0;
}

int RateIndependent::active_surfaces(const double* /*y*/, double /*x*/) const {
  return k_;
}

// Number of consecutive surfaces, from index `from`, on which the stress point sits for
// flow direction s (within a relative 1e-9 of the radius: roots land just past a crossing).
int RateIndependent::engaged_count(int s, double x, int from, const double* y) const {
  int m = from;
  while (m < n_ && m <= failure_index_ &&
         s * (x - alpha_[m]) - radius_at(m, y) >= -1e-9 * radius_at(m, y))
    ++m;
  return m;
}

int RateIndependent::keep_up(double t, const double* y, int k, int s, Rates& r) const {
  while (densify_ && k > 1 && k <= failure_index_ && r.detach < 0.0) {
    --k;
    if (eval(t, y, k, s, r) != EvalStatus::ok) break;
  }
  return k;
}

// Chooses the rate-independent mode at time t from the state in y_, looking at the rates
// just after t (t_next bounds the smooth piece of the path). Ends the run on collapse.
bool RateIndependent::only_touches_failure(int s, double t_next) const {
  if (p_strain_ || q_strain_ || failure_index_ >= n_) return false;
  const double x_next = material_.driving(path_.p.value(t_next), path_.q.value(t_next));
  const double r = radius_[failure_index_];
  return s * (x_next - alpha_[failure_index_]) - r <= 1e-9 * r;
}

void RateIndependent::decide(double t, double t_next, const double* y) {
  touching_failure_ = false;
  for (int j = 0; j < n_ && it_ >= 0; ++j)
    if (y[it_ + j] >= threshold_[j]) capped_[j] = 1;
  const double x = material_.driving(p_of(t, y), q_of(t, y));
  // Freeze the centres of the sliding elements where they are now.
  for (int j = 0; j < k_ && j < failure_index_; ++j) alpha_[j] = x - s_ * radius_at(j, y);
  if (densify_ && failure_index_ < n_ && failure_index_ > 0 &&
      radius_at(failure_index_ - 1, y) >= radius_[failure_index_])
    throw RunEnd{RunStatus::numerical_failure,
                 "densification has grown surface " + std::to_string(failure_index_) +
                     " to the failure surface's radius at " + describe(t, y) +
                     ": the nested surfaces would cross; lower densification.hardening (now " +
                     number_text(model_.densification.hardening) + ")"};
  const double te = t + 1e-9 * (t_next - t);
  Rates r;
  auto collapse = [&](const std::string& why) {
    throw RunEnd{RunStatus::collapse, why + " at " + describe(t, y)};
  };
  if (k_ > 0) {
    const int k = engaged_count(s_, x, std::min(k_, failure_index_), y);
    const EvalStatus st = eval(te, y, k, s_, r);
    if (st == EvalStatus::saturated) collapse("incremental collapse: recall saturated");
    if (st == EvalStatus::ok && r.multiplier > 0.0) {
      k_ = keep_up(te, y, k, s_, r);
      return;
    }
    if (st == EvalStatus::infeasible && k > failure_index_) {
      Rates e;
      if (eval(te, y, 0, 0, e) == EvalStatus::ok && s_ * e.xdot > 0.0) {
        if (only_touches_failure(s_, t_next) &&
            eval(te, y, failure_index_, s_, r) == EvalStatus::ok) {
          k_ = failure_index_;
          touching_failure_ = true;
          return;
        }
        collapse("incremental collapse: the stress path loads beyond the failure surface");
      }
    }
    k_ = 0;
    s_ = 0;
  }
  const EvalStatus st = eval(te, y, 0, 0, r);
  if (st != EvalStatus::ok)
    throw RunEnd{RunStatus::numerical_failure,
                 "the elastic rate equations cannot be evaluated at " + describe(t, y) + ": " +
                     rhs_problem_};
  const int s = static_cast<int>(sign_of(r.xdot));
  if (s != 0) {
    const int k = engaged_count(s, x, 0, y);
    if (k > 0) {
      Rates pr;
      const EvalStatus ps = eval(te, y, k, s, pr);
      if (ps == EvalStatus::saturated) collapse("incremental collapse: recall saturated");
      if (ps == EvalStatus::infeasible && k > failure_index_) {
        if (only_touches_failure(s, t_next)) {
          k_ = failure_index_;
          s_ = s;
          touching_failure_ = true;
          return;
        }
        collapse("incremental collapse: the stress path loads beyond the failure surface");
      }
      if (ps == EvalStatus::ok && pr.multiplier > 0.0) {
        k_ = keep_up(te, y, k, s, pr);
        s_ = s;
      }
    }
  }
}

}  // namespace shakedown::plasticity::cvode
