// The viscoplastic (Perzyna) CVODE formulation (cvode_formulation.hpp): every backstress
// a state, the Macaulay kinks root functions, an analytic Jacobian for BDF's Newton
// iteration (checked against differences in tests/test_plasticity_cvode.cpp).

#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "plasticity/detail/cvode_formulation.hpp"

namespace shakedown::plasticity::cvode {

Viscoplastic::Viscoplastic(const ModelParameters& model, const LoadPath& path,
                           const IntegrationOptions& options)
    : Formulation(model, path, options) {
  ia_ = size_;
  size_ += n_;
  // κ and ε_c after the backstresses, only when recall fading / densification are on.
  fading_ = model.recall_fading.on();
  densify_ = model.densification.on();
  if (fading_) ik_ = size_++;
  if (densify_) ic_ = size_++;
  // The threshold's memory: one state per element after them (model.hpp).
  if (model.recall_threshold.has_memory()) {
    memory_ = model.recall_threshold.memory;
    it_ = size_;
    size_ += n_;
    capped_.assign(n_, 0);
  }
}

int Viscoplastic::root_count() const {
  return n_ + 2 + (threshold_.empty() ? 0 : 2 * n_);
}

double Viscoplastic::threshold_at(int j, const double* y) const {
  if (it_ < 0) return threshold_.empty() ? 0.0 : threshold_[j];
  return capped_[j] ? threshold_[j] : std::min(y[it_ + j], threshold_[j]);
}

bool Viscoplastic::threshold_grows(int j, double aj, double adot, const double* y) const {
  return it_ >= 0 && !capped_[j] && std::abs(aj) > threshold_at(j, y) && sign_of(aj) * adot > 0.0;
}

double Viscoplastic::radius_at(int j, const double* y) const {
  return densify_ && j < failure_index_ && compliance_[j] > 0.0
             ? radius_[j] * material_.radius_scale(y[ic_])
             : radius_[j];
}

void Viscoplastic::eval(double t, const double* y, double* ydot, Rates& r) const {
  const double p = p_of(t, y), q = q_of(t, y);
  r.p = p;
  r.q = q;
  const double x = material_.driving(p, q);
  const double sx = material_.work_scale(p);
  r.x = x;
  const double eta = model_.viscosity;
  // Recall fading and densification (docs/plasticity.md §2, §3): ζ_j(κ), R_j(ε_c), with
  // κ̇ = Σ_j |γ̇_j| and ε̇_c = D⁺ Σ_{j hardening} |γ̇_j|.
  const double fade = fading_ ? material_.recall_factor(y[ik_]) : 1.0;
  double gp = 0.0, diss = 0.0, stored = 0.0, flow = 0.0, hardening_flow = 0.0;
  for (int j = 0; j < n_; ++j) {
    const double cj = compliance_[j];
    const double aj = y[ia_ + j];
    const double zj = fading_ ? recall_[j] * fade : recall_[j];
    double adot = 0.0;
    if (cj != 0.0) {
      const double d = x - aj;
      const double f = std::abs(d) - radius_at(j, y);
      if (f > 0.0) {
        const double g = sign_of(d) * f / eta;
        gp += g;
        flow += std::abs(g);
        if (std::isfinite(cj)) {
          // φ_j: the part of the centre's excursion the recall acts on (α_j without a threshold).
          const double phi = threshold_.empty() ? aj : Material::recalled(aj, threshold_at(j, y));
          adot = g / cj - zj * phi * std::abs(g);
          diss += d * g + zj * cj * aj * phi * std::abs(g);
          stored += cj * aj * adot;
          hardening_flow += std::abs(g);
        } else {
          diss += d * g;
        }
      }
    }
    ydot[ia_ + j] = adot;
    // The threshold takes up the share β of the centre's outward motion beyond it.
    if (it_ >= 0) ydot[it_ + j] = threshold_grows(j, aj, adot, y) ? memory_ * std::abs(adot) : 0.0;
  }
  const double D = dilatancy(p, q);
  if (fading_) ydot[ik_] = flow;
  if (densify_) ydot[ic_] = std::max(D, 0.0) * hardening_flow;
  const double K = material_.bulk(p), G = material_.shear(p);
  r.gamma_p_dot = gp;
  r.eps_v_p_dot = D * std::abs(gp);
  if (p_strain_) {
    r.eps_v_dot = path_.p.rate(t);
    r.pdot = K * (r.eps_v_dot - r.eps_v_p_dot);
  } else {
    r.pdot = path_.p.rate(t);
    r.eps_v_dot = r.pdot / K + r.eps_v_p_dot;
  }
  if (q_strain_) {
    r.gamma_dot = path_.q.rate(t);
    r.qdot = G * (r.gamma_dot - gp);
  } else {
    r.qdot = path_.q.rate(t);
    r.gamma_dot = r.qdot / G + gp;
  }
  r.dissipation_rate = sx * diss + p * r.eps_v_p_dot;
  r.stored_rate = sx * stored;
}

int Viscoplastic::rhs(double t, const double* y, double* ydot) {
  if (!pressure_ok(p_of(t, y))) {
    rhs_problem_ = "p = " + number_text(p_of(t, y)) + " is not positive";
    return 1;
  }
  Rates r;
  eval(t, y, ydot, r);
  return finish_rhs(t, y, r, ydot);
}

// Analytic Jacobian of the viscoplastic rates with respect to the states that feed back
// (p, q when strain-controlled, and the backstresses) for the rows that they drive: the
// strains, plastic strains, p, q and the backstresses. The five energy integrals feed
// nothing back, so their rows are left at zero: Newton then converges them one iteration
// behind the rest, which is exact at convergence.
void Viscoplastic::analytic_jacobian(double t, const double* y, SUNMatrix J) const {
  SUNMatZero(J);
  const double p = p_of(t, y), q = q_of(t, y);
  const double x = material_.driving(p, q);
  const double eta = model_.viscosity;
  const double xp = ratio_ ? -q / (p * p) : 0.0;  // ∂x/∂p
  const double xq = ratio_ ? 1.0 / p : 1.0;       // ∂x/∂q
  double gp = 0.0, dG_dx = 0.0;
  std::vector<double> dG_da(n_, 0.0);
  auto set = [&](int row, int col, double v) { SM_ELEMENT_D(J, row, col) += v; };
  // Recall fading, densification: ζ_j = ζ_j⁰ φ(κ), R_j = R_j⁰ (1 + h ε_c) (hardening j).
  const double fade = fading_ ? material_.recall_factor(y[ik_]) : 1.0;
  const double fade_slope = fading_ ? material_.recall_factor_slope(y[ik_]) : 0.0;
  const double h = model_.densification.hardening;
  double dG_dc = 0.0;               // ∂γ̇^p/∂ε_c
  double dF_dx = 0.0, dF_dc = 0.0;  // F = Σ_j |γ̇_j| (κ̇)
  double dH_dx = 0.0, dH_dc = 0.0;  // H = Σ_hardening |γ̇_j| (ε̇_c = D⁺ H)
  double hardening_flow = 0.0;
  std::vector<double> dF_da(n_, 0.0), dH_da(n_, 0.0);
  for (int j = 0; j < n_; ++j) {
    const double cj = compliance_[j];
    if (cj == 0.0) continue;
    const double aj = y[ia_ + j];
    const double d = x - aj;
    const double f = std::abs(d) - radius_at(j, y);
    if (!(f > 0.0)) continue;
    const double sg = sign_of(d);
    const double g = sg * f / eta;
    const double zj = fading_ ? recall_[j] * fade : recall_[j];
    const bool grows = densify_ && std::isfinite(cj) && j < failure_index_;
    // ∂f_j/∂ε_c = −R_j⁰ h for a growing surface.
    const double df_dc = grows ? -radius_[j] * h : 0.0;
    gp += g;
    dG_dx += 1.0 / eta;
    dG_da[j] = -1.0 / eta;
    dG_dc += sg * df_dc / eta;
    dF_dx += sg / eta;
    dF_da[j] = -sg / eta;
    dF_dc += df_dc / eta;
    if (std::isfinite(cj)) {
      // φ = recalled(α, a): dφ/dα = 1 beyond the threshold, 0 inside; dφ/da = −sign(α) beyond.
      const double thr = threshold_.empty() ? 0.0 : threshold_at(j, y);
      const double phi = threshold_.empty() ? aj : Material::recalled(aj, thr);
      const double beyond = threshold_.empty() || std::abs(aj) > thr ? 1.0 : 0.0;
      const double da_da = -1.0 / (cj * eta) - zj * beyond * std::abs(g) + zj * phi * sg / eta;
      const double da_dx = 1.0 / (cj * eta) - zj * phi * sg / eta;
      const double da_dc = sg * df_dc / (eta * cj) - zj * phi * df_dc / eta;
      const double da_dk = -recall_[j] * fade_slope * phi * std::abs(g);
      // With memory and a threshold below its cap, ∂α̇/∂a; the threshold's own row is β
      // sign(α) times α̇'s while it grows.
      const bool memory_state = it_ >= 0 && !capped_[j] && y[it_ + j] < threshold_[j];
      const double da_dt = memory_state ? zj * beyond * sign_of(aj) * std::abs(g) : 0.0;
      set(ia_ + j, ia_ + j, da_da);
      if (ip_ >= 0) set(ia_ + j, ip_, da_dx * xp);
      if (iq_ >= 0) set(ia_ + j, iq_, da_dx * xq);
      if (fading_) set(ia_ + j, ik_, da_dk);
      if (densify_) set(ia_ + j, ic_, da_dc);
      if (memory_state) set(ia_ + j, it_ + j, da_dt);
      const double adot = g / cj - zj * phi * std::abs(g);
      if (threshold_grows(j, aj, adot, y)) {
        const double b = memory_ * sign_of(aj);
        set(it_ + j, ia_ + j, b * da_da);
        if (ip_ >= 0) set(it_ + j, ip_, b * da_dx * xp);
        if (iq_ >= 0) set(it_ + j, iq_, b * da_dx * xq);
        if (fading_) set(it_ + j, ik_, b * da_dk);
        if (densify_) set(it_ + j, ic_, b * da_dc);
        if (memory_state) set(it_ + j, it_ + j, b * da_dt);
      }
      hardening_flow += std::abs(g);
      dH_dx += sg / eta;
      dH_da[j] = -sg / eta;
      dH_dc += df_dc / eta;
    }
  }
  const double D = dilatancy(p, q);
  const double sG = sign_of(gp);
  // ∂D/∂p, ∂D/∂q of D = d0 (1 − |q/p| / M_d)
  double Dp = 0.0, Dq = 0.0;
  if (dilatancy_on_) {
    const double d0 = model_.dilatancy.rate, Md = model_.dilatancy.stress_ratio;
    Dp = d0 * std::abs(q) / (p * p * Md);
    Dq = -d0 * sign_of(q) / (p * Md);
  }
  const double K = material_.bulk(p), G = material_.shear(p);
  const double nexp = model_.elasticity.exponent;
  const double Kp = nexp * K / p, Gp = nexp * G / p;
  // Derivatives of γ̇^p (=: Gs) and ε̇_v^p (=: E) with respect to p, q and α_j.
  const double Gs_p = dG_dx * xp, Gs_q = dG_dx * xq;
  const double E_p = Dp * std::abs(gp) + D * sG * Gs_p;
  const double E_q = Dq * std::abs(gp) + D * sG * Gs_q;
  // ε_c enters γ̇^p (and so ε̇_v^p and the p, q rows) like p and q do: one more column.
  const double Gs_c = dG_dc, E_c = D * sG * dG_dc;
  std::vector<int> cols;
  if (ip_ >= 0) cols.push_back(ip_);
  if (iq_ >= 0) cols.push_back(iq_);
  if (ic_ >= 0) cols.push_back(ic_);
  auto Gs_d = [&](int col) { return col == ip_ ? Gs_p : (col == iq_ ? Gs_q : Gs_c); };
  auto E_d = [&](int col) { return col == ip_ ? E_p : (col == iq_ ? E_q : E_c); };
  // The κ and ε_c rows.
  if (fading_) {
    if (ip_ >= 0) set(ik_, ip_, dF_dx * xp);
    if (iq_ >= 0) set(ik_, iq_, dF_dx * xq);
    if (ic_ >= 0) set(ik_, ic_, dF_dc);
    for (int j = 0; j < n_; ++j)
      if (dF_da[j] != 0.0) set(ik_, ia_ + j, dF_da[j]);
  }
  if (densify_ && D > 0.0) {
    if (ip_ >= 0) set(ic_, ip_, Dp * hardening_flow + D * dH_dx * xp);
    if (iq_ >= 0) set(ic_, iq_, Dq * hardening_flow + D * dH_dx * xq);
    set(ic_, ic_, D * dH_dc);
    for (int j = 0; j < n_; ++j)
      if (dH_da[j] != 0.0) set(ic_, ia_ + j, D * dH_da[j]);
  }
  for (int col : cols) {
    set(kGammaP, col, Gs_d(col));
    set(kEpsVP, col, E_d(col));
  }
  for (int j = 0; j < n_; ++j) {
    if (dG_da[j] == 0.0) continue;
    set(kGammaP, ia_ + j, dG_da[j]);
    set(kEpsVP, ia_ + j, D * sG * dG_da[j]);
  }
  // ε_v and p rows
  if (p_strain_) {
    const double ev = path_.p.rate(t), E = D * std::abs(gp);
    for (int col : cols) set(ip_, col, -K * E_d(col));
    set(ip_, ip_, Kp * (ev - E));
    for (int j = 0; j < n_; ++j)
      if (dG_da[j] != 0.0) set(ip_, ia_ + j, -K * D * sG * dG_da[j]);
  } else {
    for (int col : cols) set(kEpsV, col, E_d(col));
    for (int j = 0; j < n_; ++j)
      if (dG_da[j] != 0.0) set(kEpsV, ia_ + j, D * sG * dG_da[j]);
  }
  // γ and q rows
  if (q_strain_) {
    const double gd = path_.q.rate(t);
    for (int col : cols) set(iq_, col, -G * Gs_d(col));
    if (ip_ >= 0) set(iq_, ip_, Gp * (gd - gp));
    for (int j = 0; j < n_; ++j)
      if (dG_da[j] != 0.0) set(iq_, ia_ + j, -G * dG_da[j]);
  } else {
    const double qd = path_.q.rate(t);
    for (int col : cols) set(kGamma, col, Gs_d(col));
    if (ip_ >= 0) set(kGamma, ip_, -qd * Gp / (G * G));
    for (int j = 0; j < n_; ++j)
      if (dG_da[j] != 0.0) set(kGamma, ia_ + j, dG_da[j]);
  }
}

int Viscoplastic::jacobian(double t, N_Vector yv, N_Vector /*fy*/, SUNMatrix J, N_Vector /*t1*/,
                           N_Vector /*t2*/) {
  analytic_jacobian(t, N_VGetArrayPointer(yv), J);
  return 0;
}

void Viscoplastic::roots(double t, const double* y, double* g) {
  const int n = n_;
  const double cs = options_.collapse_strain;
  const double gamma = gamma_of(t, y), eps_v = eps_v_of(t, y);
  const double x = material_.driving(p_of(t, y), q_of(t, y));
  for (int j = 0; j < n; ++j)
    g[j] = compliance_[j] == 0.0 ? 1.0 : std::abs(x - y[ia_ + j]) - radius_at(j, y);
  g[n] = std::abs(gamma) - cs;
  g[n + 1] = std::abs(eps_v) - cs;
  // The kinks of the threshold recall: |α_j| = a_j, and a_j reaching its cap (memory).
  if (!threshold_.empty())
    for (int j = 0; j < n; ++j) {
      double* gj = g + n + 2 + 2 * j;
      gj[0] = gj[1] = 1.0;
      if (recall_[j] == 0.0 || !(compliance_[j] > 0.0) || !std::isfinite(compliance_[j])) continue;
      gj[0] = std::abs(y[ia_ + j]) - threshold_at(j, y);
      if (it_ >= 0 && !capped_[j]) gj[1] = threshold_[j] - y[it_ + j];
    }
}

void Viscoplastic::decide(double /*t*/, double /*t_next*/, const double* y) {
  for (int j = 0; j < n_ && it_ >= 0; ++j)
    if (y[it_ + j] >= threshold_[j]) capped_[j] = 1;
}

void Viscoplastic::start(double t, double t_next, double* y) {
  Formulation::start(t, t_next, y);
  if (it_ >= 0)
    for (int j = 0; j < n_; ++j) y[it_ + j] = material_.virgin_threshold(j);
}

void Viscoplastic::on_roots(double t, const double* y, const int* found) {
  if (it_ >= 0)
    for (int j = 0; j < n_; ++j)
      if (found[n_ + 2 + 2 * j + 1] != 0) capped_[j] = 1;
  if (found[n_] != 0 || found[n_ + 1] != 0)
    throw RunEnd{RunStatus::collapse,
                 std::string("collapse: |") + (found[n_] ? "γ" : "ε_v") +
                     "| exceeded collapse_strain = " + number_text(options_.collapse_strain) +
                     " at " + describe(t, y),
                 true};
}

double Viscoplastic::backstress(int j, const Rates& /*r*/, const double* y) const {
  return y[ia_ + j];
}

void Viscoplastic::fill_surfaces(const double* y, double x, State& st) const {
  if (ik_ >= 0) st.kappa = y[ik_];
  if (ic_ >= 0) st.eps_c = y[ic_];
  if (it_ >= 0) {
    st.threshold.resize(n_);
    for (int j = 0; j < n_; ++j) st.threshold[j] = threshold_at(j, y);
  }
  double gp = 0.0;
  int active = 0;
  for (int j = 0; j < n_; ++j) {
    st.backstress[j] = y[ia_ + j];
    const double d = x - y[ia_ + j];
    const double rj = radius_at(j, y);
    if (compliance_[j] != 0.0 && std::abs(d) > rj) {
      ++active;
      gp += sign_of(d) * (std::abs(d) - rj);
    }
  }
  st.active = active;
  st.direction = static_cast<int>(sign_of(gp));
}

int Viscoplastic::active_surfaces(const double* y, double x) const {
  int active = 0;
  for (int j = 0; j < n_; ++j)
    if (compliance_[j] != 0.0 && std::abs(x - y[ia_ + j]) > radius_at(j, y)) ++active;
  return active;
}

void Viscoplastic::own_tolerances(double* at, double atol, double x_scale) const {
  for (int j = 0; j < n_; ++j) {
    const double c = compliance_[j];
    at[ia_ + j] = (c > 0.0 && std::isfinite(c)) ? atol / c : atol * x_scale;
    if (it_ >= 0) at[it_ + j] = at[ia_ + j];
  }
}

}  // namespace shakedown::plasticity::cvode
