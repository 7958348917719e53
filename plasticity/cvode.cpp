// simulate_cvode: the nested-surface model (model.hpp) integrated with SUNDIALS CVODE.
//
// Two formulations share one CVODE memory, re-initialised (CVodeReInit) at every event
// and at every path breakpoint:
//
//  rate independent (viscosity 0): the solver integrates within one *mode* — k sliding
//    surfaces in direction s (k = 0: elastic). The centres of the sliding elements are
//    tied to the stress point, α_j = x − s R_j, the others are frozen, so the state holds
//    no backstress at all: strains, plastic strains, the five energy integrals, and p / q
//    only where that component is strain-controlled. Mode changes are root functions
//    (engagement of the next surface, unloading s·ẋ = 0, saturated recall, collapse
//    strain); the mode is re-decided at the root and CVODE restarted.
//
//  viscoplastic (viscosity > 0, Perzyna per element): every backstress is a state; the
//    problem is stiff as η_v → 0, so BDF uses Newton with an analytic Jacobian. The
//    Macaulay kinks f_j = 0 are root functions so that no step straddles one.
//
// Everything a SUNDIALS call returns is checked; failures end the run with
// RunStatus::numerical_failure and a message that says what, when, and what to try.

#include <fmt/format.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_matrix.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "plasticity/integrate.hpp"

namespace shakedown::plasticity {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Fixed slots of the ODE state; p, q (when strain-controlled) and the backstresses
// (viscoplastic only) follow.
enum Slot : int {
  kGamma = 0,
  kEpsV,
  kGammaP,
  kEpsVP,
  kWorkDev,
  kWorkTotal,
  kPlasticWork,
  kDissipation,
  kStored,
  kFixedSlots
};

// Recall saturation is declared at 1 − ζ c s α = kSaturation: the plastic strain still to
// come before the true singularity is ln(1/kSaturation)/ζ, far beyond any collapse strain.
constexpr double kSaturation = 1e-9;

// Root-function slots of the rate-independent formulation.
// kRootDetach follows them only with densification hardening (docs/plasticity.md §3).
enum RootSlot : int { kRootA = 0, kRootB, kRootSaturation, kRootGamma, kRootEpsV, kRiRoots };
constexpr int kRootDetach = kRiRoots;

enum class EvalStatus { ok, infeasible, saturated, bad_pressure };

// Everything the rate equations give at one (t, y).
struct Rates {
  double p = 0, q = 0, x = 0;
  double pdot = 0, qdot = 0, eps_v_dot = 0, gamma_dot = 0;
  double xdot = 0;
  double gamma_p_dot = 0, eps_v_p_dot = 0;
  double multiplier = 0;  // s·ẋ (regular plastic mode), s·λ (failure mode)
  double dissipation_rate = 0, stored_rate = 0;
  double kappa_dot = 0, eps_c_dot = 0;  // recall fading, densification (when on)
  // Densification: 1 + h D⁺ Σ_j w_j (R⁰_j − R⁰_k) ≥ 0 while the outermost sliding surface k
  // keeps up with the stress point (it stops sliding when its growth outruns it).
  double detach = 1.0;
};

double channel_magnitude(const Channel& ch) {
  if (ch.kind == Channel::Kind::cosine)
    return std::max(std::abs(ch.base), std::abs(ch.base + ch.range));
  double m = 0.0;
  for (double v : ch.values) m = std::max(m, std::abs(v));
  return m;
}

double sign_of(double v) {
  return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0);
}

std::string flag_name(long flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string out = name ? name : std::to_string(flag);
  std::free(name);
  return out;
}

std::string fmt_num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

// Ends the run from deep inside (collapse, failure); caught by CvodeRun::execute().
struct RunEnd {
  RunStatus status;
  std::string message;
  bool strain_limit = false;  ///< collapse by IntegrationOptions::collapse_strain
};

class CvodeRun {
 public:
  CvodeRun(const ModelParameters& model, const LoadPath& path, const IntegrationOptions& options)
      : model_(model),
        material_(model),
        path_(path),
        options_(options),
        recorder_(model, path, options.samples_per_cycle) {
    n_ = model.size();
    viscous_ = !model.rate_independent();
    p_strain_ = path.p.control == Control::strain;
    q_strain_ = path.q.control == Control::strain;
    ratio_ = model.form == SurfaceForm::stress_ratio;
    radius_ = material_.radius;
    compliance_ = material_.compliance;
    recall_ = material_.recall;
    failure_index_ = n_;
    for (int j = 0; j < n_; ++j)
      if (std::isinf(compliance_[j])) {
        failure_index_ = j;
        break;
      }
    int next = kFixedSlots;
    if (p_strain_) ip_ = next++;
    if (q_strain_) iq_ = next++;
    if (viscous_) {
      ia_ = next;
      next += n_;
    }
    size_ = next;
    alpha_.assign(n_, 0.0);
    dilatancy_on_ = model.dilatancy.rate > 0.0;
    fading_ = model.recall_fading.on();
    densify_ = model.densification.on();
    // Absolute states of the optional terms after p and q (none without them: the state,
    // and so CVODE's steps, stay what they were before these terms existed).
    if (fading_) ik_ = size_++;
    if (densify_) ic_ = size_++;
    integrator_name_ = options.integrator == Integrator::cvode_adams ? "cvode-adams" : "cvode-bdf";
  }

  ~CvodeRun() {
    if (mem_) CVodeFree(&mem_);
    if (nls_) SUNNonlinSolFree(nls_);
    if (ls_) SUNLinSolFree(ls_);
    if (matrix_) SUNMatDestroy(matrix_);
    if (abstol_) N_VDestroy(abstol_);
    if (y_) N_VDestroy(y_);
    if (ctx_) SUNContext_Free(&ctx_);
  }
  CvodeRun(const CvodeRun&) = delete;
  CvodeRun& operator=(const CvodeRun&) = delete;

  Response execute();

 private:
  // ---- model pointwise ----------------------------------------------------------------
  [[nodiscard]] double p_of(double t, const double* y) const {
    return p_strain_ ? y[ip_] : path_.p.value(t);
  }
  [[nodiscard]] double q_of(double t, const double* y) const {
    return q_strain_ ? y[iq_] : path_.q.value(t);
  }
  [[nodiscard]] double gamma_of(double t, const double* y) const {
    return q_strain_ ? path_.q.value(t) : base_[kGamma] + y[kGamma];
  }
  [[nodiscard]] double eps_v_of(double t, const double* y) const {
    return p_strain_ ? path_.p.value(t) : base_[kEpsV] + y[kEpsV];
  }
  /// The cumulative value of fixed slot i (the state holds its increment since the last
  /// restart).
  [[nodiscard]] double total(const double* y, int i) const { return base_[i] + y[i]; }
  [[nodiscard]] double dilatancy(double p, double q) const {
    return dilatancy_on_ ? material_.dilatancy(p, q) : 0.0;
  }
  /// ζ_j at the state y (faded with κ when recall fading is on).
  [[nodiscard]] double recall_at(int j, const double* y) const {
    return fading_ ? recall_[j] * material_.recall_factor(y[ik_]) : recall_[j];
  }
  /// R_j at the state y (hardening surfaces grow with ε_c when densification is on).
  [[nodiscard]] double radius_at(int j, const double* y) const {
    return densify_ && j < failure_index_ ? radius_[j] * material_.radius_scale(y[ic_])
                                          : radius_[j];
  }
  [[nodiscard]] bool pressure_ok(double p) const {
    if (!std::isfinite(p)) return false;
    if (ratio_ || model_.elasticity.exponent != 0.0 || dilatancy_on_) return p > 0.0;
    return true;
  }

  EvalStatus eval_ri(double t, const double* y, int k, int s, Rates& r) const;
  void eval_vp(double t, const double* y, double* ydot, Rates& r) const;
  void fill_rhs(const Rates& r, double* ydot) const;
  void add_pressure_term(const double* y, Rates& r) const;
  void jacobian_vp(double t, const double* y, SUNMatrix J) const;

  static int rhs_fn(sunrealtype t, N_Vector y, N_Vector ydot, void* data);
  static int root_fn(sunrealtype t, N_Vector y, sunrealtype* g, void* data);
  static int jac_fn(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* data, N_Vector t1,
                    N_Vector t2, N_Vector t3);
  static void error_fn(int code, const char* module, const char* function, char* msg, void* data);

  // ---- run control --------------------------------------------------------------------
  void setup(double t0);
  void restart(double t);
  void check(int flag, const char* function, double t);
  void accumulate_statistics();
  void decide_mode(double t, double t_next);
  [[nodiscard]] int engaged_count(int s, double x, int from, const double* y) const;
  /// Densification: drops outer sliding surfaces whose growth outruns the stress point.
  int keep_up(double t, const double* y, int k, int s, Rates& r) const;
  void set_root_directions();
  [[nodiscard]] State make_state(double t) const;
  [[nodiscard]] std::string describe(double t) const;
  [[nodiscard]] std::string suggestion() const;
  void check_finite(double t);

  const ModelParameters& model_;
  Material material_;
  const LoadPath& path_;
  const IntegrationOptions& options_;
  Recorder recorder_;

  int n_ = 0;
  bool viscous_ = false, p_strain_ = false, q_strain_ = false, ratio_ = false;
  bool dilatancy_on_ = false, fading_ = false, densify_ = false;
  int ip_ = -1, iq_ = -1, ia_ = -1, ik_ = -1, ic_ = -1, size_ = 0;
  int failure_index_ = 0;  // first element with c = ∞ (n if none)
  // The stress path touches the failure surface and turns back before passing it (within
  // the root finder's resolution): the failure element is not engaged on this piece.
  bool touching_failure_ = false;
  [[nodiscard]] bool only_touches_failure(int s, double t_next) const;
  std::vector<double> radius_, compliance_, recall_;
  std::string integrator_name_;

  // Rate-independent mode: k sliding surfaces, direction s; frozen centres in alpha_.
  int k_ = 0, s_ = 0;
  std::vector<double> alpha_;
  std::vector<int> root_direction_;

  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr, abstol_ = nullptr;
  SUNMatrix matrix_ = nullptr;
  SUNLinearSolver ls_ = nullptr;
  SUNNonlinearSolver nls_ = nullptr;
  void* mem_ = nullptr;
  double stress_scale_ = 1.0;
  // The cumulative slots (strains, plastic strains, energies) are integrated as increments
  // from the last restart and added to base_ there: CVODE's relative tolerance then applies
  // to what happens within a segment, not to a total that grows cycle by cycle, so the
  // error of a long run does not grow with the number of events.
  double base_[kFixedSlots] = {};

  mutable std::string rhs_problem_;  // why the last rate evaluation was refused
  std::string solver_message_;       // the last message CVODE's error handler gave
  long steps_ = 0, rhs_evals_ = 0, events_ = 0, jac_rhs_evals_ = 0;
  mutable long own_rhs_evals_ = 0;
};

// ---- rate-independent rates ------------------------------------------------------------

EvalStatus CvodeRun::eval_ri(double t, const double* y, int k, int s, Rates& r) const {
  const double p = p_of(t, y), q = q_of(t, y);
  r.p = p;
  r.q = q;
  if (!pressure_ok(p) || !std::isfinite(q)) {
    rhs_problem_ = "p = " + fmt_num(p) +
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
    const double u = 1.0 - zj * cj * s * aj;
    if (!(u > 0.0)) {
      rhs_problem_ = "recall of element " + std::to_string(j + 1) + " is saturated";
      return EvalStatus::saturated;
    }
    const double w = cj / u;
    C += w;
    diss_lin += s * rj * w;
    diss_abs += zj * cj * aj * aj * w;
    stored_coef += cj * aj;
    if (densify_) {
      B += w * radius_[j];
      densify_diss += (rj + zj * cj * aj * aj) * w * radius_[j];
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

// ---- viscoplastic rates ----------------------------------------------------------------

void CvodeRun::eval_vp(double t, const double* y, double* ydot, Rates& r) const {
  const double p = p_of(t, y), q = q_of(t, y);
  r.p = p;
  r.q = q;
  const double x = material_.driving(p, q);
  const double sx = material_.work_scale(p);
  r.x = x;
  const double eta = model_.viscosity;
  double gp = 0.0, diss = 0.0, stored = 0.0;
  for (int j = 0; j < n_; ++j) {
    const double cj = compliance_[j];
    const double aj = y[ia_ + j];
    double adot = 0.0;
    if (cj != 0.0) {
      const double d = x - aj;
      const double f = std::abs(d) - radius_[j];
      if (f > 0.0) {
        const double g = sign_of(d) * f / eta;
        gp += g;
        if (std::isfinite(cj)) {
          adot = g / cj - recall_[j] * aj * std::abs(g);
          diss += d * g + recall_[j] * cj * aj * aj * std::abs(g);
          stored += cj * aj * adot;
        } else {
          diss += d * g;
        }
      }
    }
    ydot[ia_ + j] = adot;
  }
  const double D = dilatancy(p, q);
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

// Stress-ratio form: the stored energy is the state function ψ = p Σ_j c_j α_j² / 2, so
// besides p Σ c_j α_j α̇_j its rate has ṗ Σ_j c_j α_j² / 2, which the dissipation (plastic
// work − ψ̇) gives back. Without it, ψ would drift in a periodic cycle of p.
void CvodeRun::add_pressure_term(const double* y, Rates& r) const {
  if (model_.form != SurfaceForm::stress_ratio || r.pdot == 0.0) return;
  double sum = 0.0;
  for (int j = 0; j < n_; ++j) {
    const double cj = compliance_[j];
    if (!std::isfinite(cj)) continue;
    const double aj =
        viscous_ ? y[ia_ + j]
                 : ((j < k_ && j < failure_index_) ? r.x - s_ * radius_at(j, y) : alpha_[j]);
    sum += 0.5 * cj * aj * aj;
  }
  r.stored_rate += r.pdot * sum;
  r.dissipation_rate -= r.pdot * sum;
}

void CvodeRun::fill_rhs(const Rates& r, double* ydot) const {
  ydot[kGamma] = r.gamma_dot;
  ydot[kEpsV] = r.eps_v_dot;
  ydot[kGammaP] = r.gamma_p_dot;
  ydot[kEpsVP] = r.eps_v_p_dot;
  ydot[kWorkDev] = r.q * r.gamma_dot;
  ydot[kWorkTotal] = r.p * r.eps_v_dot + r.q * r.gamma_dot;
  ydot[kPlasticWork] = r.q * r.gamma_p_dot + r.p * r.eps_v_p_dot;
  ydot[kDissipation] = r.dissipation_rate;
  ydot[kStored] = r.stored_rate;
  if (ip_ >= 0) ydot[ip_] = r.pdot;
  if (iq_ >= 0) ydot[iq_] = r.qdot;
  if (ik_ >= 0) ydot[ik_] = r.kappa_dot;
  if (ic_ >= 0) ydot[ic_] = r.eps_c_dot;
}

int CvodeRun::rhs_fn(sunrealtype t, N_Vector yv, N_Vector ydotv, void* data) {
  auto* run = static_cast<CvodeRun*>(data);
  const double* y = N_VGetArrayPointer(yv);
  double* ydot = N_VGetArrayPointer(ydotv);
  Rates r;
  if (run->viscous_) {
    if (!run->pressure_ok(run->p_of(t, y))) {
      run->rhs_problem_ = "p = " + fmt_num(run->p_of(t, y)) + " is not positive";
      return 1;
    }
    run->eval_vp(t, y, ydot, r);
  } else {
    const EvalStatus status = run->eval_ri(t, y, run->k_, run->s_, r);
    if (status != EvalStatus::ok) {
      if (status == EvalStatus::infeasible)
        run->rhs_problem_ = "the mixed-control rate equations are singular";
      return 1;  // recoverable: CVODE retries with a smaller step
    }
  }
  run->add_pressure_term(y, r);
  run->fill_rhs(r, ydot);
  for (int i = 0; i < run->size_; ++i)
    if (!std::isfinite(ydot[i])) {
      run->rhs_problem_ = "the rate of state component " + std::to_string(i) + " is " +
                          fmt_num(ydot[i]) + " at t = " + fmt_num(t);
      return 1;
    }
  return 0;
}

// ---- Jacobians -----------------------------------------------------------------------------

// Analytic Jacobian of the viscoplastic rates with respect to the states that feed back
// (p, q when strain-controlled, and the backstresses) for the rows that they drive: the
// strains, plastic strains, p, q and the backstresses. The five energy integrals feed
// nothing back, so their rows are left at zero: Newton then converges them one iteration
// behind the rest, which is exact at convergence.
void CvodeRun::jacobian_vp(double t, const double* y, SUNMatrix J) const {
  SUNMatZero(J);
  const double p = p_of(t, y), q = q_of(t, y);
  const double x = material_.driving(p, q);
  const double eta = model_.viscosity;
  const double xp = ratio_ ? -q / (p * p) : 0.0;  // ∂x/∂p
  const double xq = ratio_ ? 1.0 / p : 1.0;       // ∂x/∂q
  double gp = 0.0, dG_dx = 0.0;
  std::vector<double> dG_da(n_, 0.0);
  auto set = [&](int row, int col, double v) { SM_ELEMENT_D(J, row, col) += v; };
  for (int j = 0; j < n_; ++j) {
    const double cj = compliance_[j];
    if (cj == 0.0) continue;
    const double aj = y[ia_ + j];
    const double d = x - aj;
    const double f = std::abs(d) - radius_[j];
    if (!(f > 0.0)) continue;
    const double sg = sign_of(d);
    const double g = sg * f / eta;
    gp += g;
    dG_dx += 1.0 / eta;
    dG_da[j] = -1.0 / eta;
    if (std::isfinite(cj)) {
      const double da_da =
          -1.0 / (cj * eta) - recall_[j] * std::abs(g) + recall_[j] * aj * sg / eta;
      const double da_dx = 1.0 / (cj * eta) - recall_[j] * aj * sg / eta;
      set(ia_ + j, ia_ + j, da_da);
      if (ip_ >= 0) set(ia_ + j, ip_, da_dx * xp);
      if (iq_ >= 0) set(ia_ + j, iq_, da_dx * xq);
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
  std::vector<int> cols;
  if (ip_ >= 0) cols.push_back(ip_);
  if (iq_ >= 0) cols.push_back(iq_);
  auto Gs_d = [&](int col) { return col == ip_ ? Gs_p : Gs_q; };
  auto E_d = [&](int col) { return col == ip_ ? E_p : E_q; };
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

int CvodeRun::jac_fn(sunrealtype t, N_Vector yv, N_Vector fy, SUNMatrix J, void* data, N_Vector t1,
                     N_Vector t2, N_Vector /*t3*/) {
  auto* run = static_cast<CvodeRun*>(data);
  const double* y = N_VGetArrayPointer(yv);
  if (run->viscous_) {
    run->jacobian_vp(t, y, J);
    return 0;
  }
  // Rate independent: the rates depend on the state only through p and q (when
  // strain-controlled; otherwise the Jacobian is zero). Those ≤ 2 columns are taken by
  // forward differences of the rate function: the tied backstresses, the mixed-control
  // solve and K(p), G(p), D(p, q) make an analytic form long for no gain — this problem
  // is not stiff.
  SUNMatZero(J);
  const double* f0 = N_VGetArrayPointer(fy);
  for (int col : {run->ip_, run->iq_}) {
    if (col < 0) continue;
    N_VScale(1.0, yv, t1);
    double* yp = N_VGetArrayPointer(t1);
    const double h = 1e-7 * std::max(std::abs(y[col]), run->stress_scale_);
    yp[col] += h;
    const double hh = yp[col] - y[col];
    if (rhs_fn(t, t1, t2, data) != 0) continue;
    ++run->jac_rhs_evals_;
    const double* f1 = N_VGetArrayPointer(t2);
    for (int i = 0; i < run->size_; ++i) SM_ELEMENT_D(J, i, col) = (f1[i] - f0[i]) / hh;
  }
  return 0;
}

// ---- roots ---------------------------------------------------------------------------------

int CvodeRun::root_fn(sunrealtype t, N_Vector yv, sunrealtype* g, void* data) {
  auto* run = static_cast<CvodeRun*>(data);
  const double* y = N_VGetArrayPointer(yv);
  const int n = run->n_;
  const double cs = run->options_.collapse_strain;
  const double gamma = run->gamma_of(t, y), eps_v = run->eps_v_of(t, y);
  if (run->viscous_) {
    const double x = run->material_.driving(run->p_of(t, y), run->q_of(t, y));
    for (int j = 0; j < n; ++j)
      g[j] = run->compliance_[j] == 0.0 ? 1.0 : std::abs(x - y[run->ia_ + j]) - run->radius_[j];
    g[n] = std::abs(gamma) - cs;
    g[n + 1] = std::abs(eps_v) - cs;
    return 0;
  }
  g[kRootGamma] = std::abs(gamma) - cs;
  g[kRootEpsV] = std::abs(eps_v) - cs;
  const int k = run->k_, s = run->s_;
  const double p = run->p_of(t, y), q = run->q_of(t, y);
  const double x = run->material_.driving(p, q);
  if (k == 0) {
    const double d = x - run->alpha_[0];
    g[kRootA] = d - run->radius_at(0, y);
    g[kRootB] = -d - run->radius_at(0, y);
    g[kRootSaturation] = 1.0;
    if (run->densify_) g[kRootDetach] = 1.0;
    return 0;
  }
  Rates r;
  const EvalStatus status = run->eval_ri(t, y, k, s, r);
  g[kRootA] = status == EvalStatus::ok ? r.multiplier : 1.0;
  g[kRootB] = 1.0;
  if (k < n && k <= run->failure_index_ && !(run->touching_failure_ && k == run->failure_index_))
    g[kRootB] = s * (x - run->alpha_[k]) - run->radius_at(k, y);
  double umin = 1.0;
  if (k <= run->failure_index_)
    for (int j = 0; j < k; ++j) {
      if (run->recall_[j] == 0.0 || run->compliance_[j] == 0.0) continue;
      umin = std::min(umin, 1.0 - run->recall_at(j, y) * run->compliance_[j] * s *
                                      (x - s * run->radius_at(j, y)));
    }
  g[kRootSaturation] = umin - kSaturation;
  if (run->densify_) g[kRootDetach] = status == EvalStatus::ok ? r.detach : 1.0;
  return 0;
}

void CvodeRun::set_root_directions() {
  if (viscous_) return;  // both directions for every element, set once
  root_direction_[kRootA] = k_ == 0 ? 1 : -1;
  root_direction_[kRootB] = 1;
  root_direction_[kRootSaturation] = -1;
  root_direction_[kRootGamma] = 1;
  root_direction_[kRootEpsV] = 1;
  if (densify_) root_direction_[kRootDetach] = -1;
  check(CVodeSetRootDirection(mem_, root_direction_.data()), "CVodeSetRootDirection", 0.0);
}

void CvodeRun::error_fn(int code, const char* /*module*/, const char* function, char* msg,
                        void* data) {
  auto* run = static_cast<CvodeRun*>(data);
  if (code < 0) run->solver_message_ = std::string(function) + ": " + msg;
}

// ---- run control ---------------------------------------------------------------------------

std::string CvodeRun::describe(double t) const {
  const double* y = N_VGetArrayPointer(y_);
  std::ostringstream os;
  os.precision(8);
  os << "t = " << t << " (γ = " << gamma_of(t, y) << ", q = " << q_of(t, y)
     << ", p = " << p_of(t, y) << ", active surfaces = ";
  if (viscous_) {
    const double x = material_.driving(p_of(t, y), q_of(t, y));
    int active = 0;
    for (int j = 0; j < n_; ++j)
      if (compliance_[j] != 0.0 && std::abs(x - y[ia_ + j]) > radius_[j]) ++active;
    os << active;
  } else {
    os << k_;
  }
  os << ")";
  return os.str();
}

std::string CvodeRun::suggestion() const {
  std::ostringstream os;
  os << "try loosening relative_tolerance (now " << options_.relative_tolerance
     << "), raising max_steps (now " << options_.max_steps << ")";
  if (viscous_) {
    os << ", a larger viscosity (now " << model_.viscosity << ")";
    if (options_.integrator == Integrator::cvode_adams) os << " or the stiff cvode-bdf integrator";
  }
  return os.str();
}

void CvodeRun::check(int flag, const char* function, double t) {
  if (flag >= 0) return;
  std::string message = std::string(function) + " failed with " + flag_name(flag) + " at " +
                        (y_ ? describe(t) : "t = " + fmt_num(t));
  if (!solver_message_.empty()) message += ": " + solver_message_;
  if (!rhs_problem_.empty()) message += "; last refused rate evaluation: " + rhs_problem_;
  message += "; " + suggestion();
  throw RunEnd{RunStatus::numerical_failure, message};
}

void CvodeRun::check_finite(double t) {
  const double* y = N_VGetArrayPointer(y_);
  for (int i = 0; i < size_; ++i)
    if (!std::isfinite(y[i]))
      throw RunEnd{RunStatus::numerical_failure, "CVode returned a non-finite state (component " +
                                                     std::to_string(i) + " = " + fmt_num(y[i]) +
                                                     ") at " + describe(t) + "; " + suggestion()};
}

void CvodeRun::accumulate_statistics() {
  long v = 0;
  check(CVodeGetNumSteps(mem_, &v), "CVodeGetNumSteps", 0.0);
  steps_ += v;
  check(CVodeGetNumRhsEvals(mem_, &v), "CVodeGetNumRhsEvals", 0.0);
  rhs_evals_ += v;
}

void CvodeRun::setup(double t0) {
  check(SUNContext_Create(nullptr, &ctx_), "SUNContext_Create", t0);
  y_ = N_VNew_Serial(size_, ctx_);
  abstol_ = N_VNew_Serial(size_, ctx_);
  if (!y_ || !abstol_) throw RunEnd{RunStatus::numerical_failure, "N_VNew_Serial failed"};
  N_VConst(0.0, y_);

  // Absolute tolerances: options.absolute_tolerance is a strain; energies get it times
  // the stress scale of the path, stresses times the elastic modulus (the stress a strain
  // error of atol makes), backstresses times the element stiffness 1/c_j.
  const double p0 = p_strain_ ? model_.elasticity.reference_pressure : path_.p.value(t0);
  const double K0 = material_.bulk(std::max(p0, 1e-300)),
               G0 = material_.shear(std::max(p0, 1e-300));
  double scale = 0.0;
  scale = std::max(scale, p_strain_ ? std::abs(p0) + K0 * channel_magnitude(path_.p)
                                    : channel_magnitude(path_.p));
  scale = std::max(scale, q_strain_ ? G0 * channel_magnitude(path_.q) : channel_magnitude(path_.q));
  if (!(scale > 0.0) || !std::isfinite(scale)) scale = std::max(std::abs(p0), 1.0);
  stress_scale_ = scale;
  // A strain tolerance above the strains of the path would let the solver ignore them
  // (Δσ = 1e-8 gives strains ~1e-10): atol is capped at rtol × the deviatoric strain
  // scale, and the energies' tolerance follows the deviatoric work scale.
  const double q_mag = q_strain_ ? G0 * channel_magnitude(path_.q) : channel_magnitude(path_.q);
  const double strain_scale = q_mag / G0;
  double atol = options_.absolute_tolerance;
  if (strain_scale > 0.0 && std::isfinite(strain_scale))
    atol = std::min(atol, options_.relative_tolerance * strain_scale);
  const double energy_scale = q_mag > 0.0 && std::isfinite(q_mag) ? std::min(scale, q_mag) : scale;
  double* at = N_VGetArrayPointer(abstol_);
  for (int i = 0; i < size_; ++i) at[i] = atol;
  for (int i = kWorkDev; i <= kStored; ++i) at[i] = atol * energy_scale;
  if (ip_ >= 0) at[ip_] = atol * K0;
  if (iq_ >= 0) at[iq_] = atol * G0;
  const double x_scale = ratio_ ? scale / std::max(std::abs(p0), 1e-300) : scale;
  if (viscous_)
    for (int j = 0; j < n_; ++j) {
      const double c = compliance_[j];
      at[ia_ + j] = (c > 0.0 && std::isfinite(c)) ? atol / c : atol * x_scale;
    }

  const bool adams = options_.integrator == Integrator::cvode_adams;
  mem_ = CVodeCreate(adams ? CV_ADAMS : CV_BDF, ctx_);
  if (!mem_) throw RunEnd{RunStatus::numerical_failure, "CVodeCreate failed"};
  check(CVodeSetErrHandlerFn(mem_, error_fn, this), "CVodeSetErrHandlerFn", t0);
  check(CVodeInit(mem_, rhs_fn, t0, y_), "CVodeInit", t0);
  check(CVodeSetUserData(mem_, this), "CVodeSetUserData", t0);
  check(CVodeSVtolerances(mem_, options_.relative_tolerance, abstol_), "CVodeSVtolerances", t0);
  check(CVodeSetMaxNumSteps(mem_, options_.max_steps), "CVodeSetMaxNumSteps", t0);
  check(CVodeSetMaxHnilWarns(mem_, -1), "CVodeSetMaxHnilWarns", t0);
  if (adams) {
    // Fixed-point iteration: the rate-independent rates under stress control do not depend
    // on the state at all (one iteration converges), and the strain-controlled ones only
    // weakly; a stiff viscoplastic model is what cvode-bdf is for.
    nls_ = SUNNonlinSol_FixedPoint(y_, 0, ctx_);
    if (!nls_) throw RunEnd{RunStatus::numerical_failure, "SUNNonlinSol_FixedPoint failed"};
    check(CVodeSetNonlinearSolver(mem_, nls_), "CVodeSetNonlinearSolver", t0);
  } else {
    matrix_ = SUNDenseMatrix(size_, size_, ctx_);
    ls_ = SUNLinSol_Dense(y_, matrix_, ctx_);
    if (!matrix_ || !ls_) throw RunEnd{RunStatus::numerical_failure, "SUNLinSol_Dense failed"};
    check(CVodeSetLinearSolver(mem_, ls_, matrix_), "CVodeSetLinearSolver", t0);
    check(CVodeSetJacFn(mem_, jac_fn), "CVodeSetJacFn", t0);
  }
  const int nroots = viscous_ ? n_ + 2 : kRiRoots + (densify_ ? 1 : 0);
  check(CVodeRootInit(mem_, nroots, root_fn), "CVodeRootInit", t0);
  check(CVodeSetNoInactiveRootWarn(mem_), "CVodeSetNoInactiveRootWarn", t0);
  root_direction_.assign(nroots, 0);
  if (!viscous_) {
    root_direction_[kRootGamma] = 1;
    root_direction_[kRootEpsV] = 1;
  }
}

void CvodeRun::restart(double t) {
  accumulate_statistics();
  double* y = N_VGetArrayPointer(y_);
  for (int i = 0; i < kFixedSlots; ++i) {
    base_[i] += y[i];
    y[i] = 0.0;
  }
  // CVODE's own first-step estimate: seeding it with the previous segment's last step was
  // measured slower (more rejected order-1 steps after a kink).
  check(CVodeReInit(mem_, t, y_), "CVodeReInit", t);
}

// Number of consecutive surfaces, from index `from`, on which the stress point sits for
// flow direction s (within a relative 1e-9 of the radius: roots land just past a crossing).
int CvodeRun::engaged_count(int s, double x, int from, const double* y) const {
  int m = from;
  while (m < n_ && m <= failure_index_ &&
         s * (x - alpha_[m]) - radius_at(m, y) >= -1e-9 * radius_at(m, y))
    ++m;
  return m;
}

int CvodeRun::keep_up(double t, const double* y, int k, int s, Rates& r) const {
  while (densify_ && k > 1 && k <= failure_index_ && r.detach < 0.0) {
    --k;
    if (eval_ri(t, y, k, s, r) != EvalStatus::ok) break;
  }
  return k;
}

// Chooses the rate-independent mode at time t from the state in y_, looking at the rates
// just after t (t_next bounds the smooth piece of the path). Ends the run on collapse.
bool CvodeRun::only_touches_failure(int s, double t_next) const {
  if (p_strain_ || q_strain_ || failure_index_ >= n_) return false;
  const double x_next = material_.driving(path_.p.value(t_next), path_.q.value(t_next));
  const double r = radius_[failure_index_];
  return s * (x_next - alpha_[failure_index_]) - r <= 1e-9 * r;
}

void CvodeRun::decide_mode(double t, double t_next) {
  const double* y = N_VGetArrayPointer(y_);
  touching_failure_ = false;
  const double x = material_.driving(p_of(t, y), q_of(t, y));
  // Freeze the centres of the sliding elements where they are now.
  for (int j = 0; j < k_ && j < failure_index_; ++j) alpha_[j] = x - s_ * radius_at(j, y);
  if (densify_ && failure_index_ < n_ && failure_index_ > 0 &&
      radius_at(failure_index_ - 1, y) >= radius_[failure_index_])
    throw RunEnd{RunStatus::numerical_failure,
                 "densification has grown surface " + std::to_string(failure_index_) +
                     " to the failure surface's radius at " + describe(t) +
                     ": the nested surfaces would cross; lower densification.hardening (now " +
                     fmt_num(model_.densification.hardening) + ")"};
  const double te = t + 1e-9 * (t_next - t);
  Rates r;
  auto collapse = [&](const std::string& why) {
    throw RunEnd{RunStatus::collapse, why + " at " + describe(t)};
  };
  if (k_ > 0) {
    const int k = engaged_count(s_, x, std::min(k_, failure_index_), y);
    const EvalStatus st = eval_ri(te, y, k, s_, r);
    if (st == EvalStatus::saturated) collapse("incremental collapse: recall saturated");
    if (st == EvalStatus::ok && r.multiplier > 0.0) {
      k_ = keep_up(te, y, k, s_, r);
      set_root_directions();
      return;
    }
    if (st == EvalStatus::infeasible && k > failure_index_) {
      Rates e;
      if (eval_ri(te, y, 0, 0, e) == EvalStatus::ok && s_ * e.xdot > 0.0) {
        if (only_touches_failure(s_, t_next) &&
            eval_ri(te, y, failure_index_, s_, r) == EvalStatus::ok) {
          k_ = failure_index_;
          touching_failure_ = true;
          set_root_directions();
          return;
        }
        collapse("incremental collapse: the stress path loads beyond the failure surface");
      }
    }
    k_ = 0;
    s_ = 0;
  }
  const EvalStatus st = eval_ri(te, y, 0, 0, r);
  if (st != EvalStatus::ok)
    throw RunEnd{
        RunStatus::numerical_failure,
        "the elastic rate equations cannot be evaluated at " + describe(t) + ": " + rhs_problem_};
  const int s = static_cast<int>(sign_of(r.xdot));
  if (s != 0) {
    const int k = engaged_count(s, x, 0, y);
    if (k > 0) {
      Rates pr;
      const EvalStatus ps = eval_ri(te, y, k, s, pr);
      if (ps == EvalStatus::saturated) collapse("incremental collapse: recall saturated");
      if (ps == EvalStatus::infeasible && k > failure_index_) {
        if (only_touches_failure(s, t_next)) {
          k_ = failure_index_;
          s_ = s;
          touching_failure_ = true;
          set_root_directions();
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
  set_root_directions();
}

State CvodeRun::make_state(double t) const {
  const double* y = N_VGetArrayPointer(y_);
  State st;
  st.t = t;
  st.p = p_of(t, y);
  st.q = q_of(t, y);
  st.eps_v = eps_v_of(t, y);
  st.gamma = gamma_of(t, y);
  st.eps_v_p = total(y, kEpsVP);
  st.gamma_p = total(y, kGammaP);
  st.work_dev = total(y, kWorkDev);
  st.work_total = total(y, kWorkTotal);
  st.plastic_work = total(y, kPlasticWork);
  st.dissipation = total(y, kDissipation);
  st.stored_energy = total(y, kStored);
  if (ik_ >= 0) st.kappa = y[ik_];
  if (ic_ >= 0) st.eps_c = y[ic_];
  const double x = material_.driving(st.p, st.q);
  st.backstress.resize(n_);
  if (viscous_) {
    double gp = 0.0;
    int active = 0;
    for (int j = 0; j < n_; ++j) {
      st.backstress[j] = y[ia_ + j];
      const double d = x - y[ia_ + j];
      if (compliance_[j] != 0.0 && std::abs(d) > radius_[j]) {
        ++active;
        gp += sign_of(d) * (std::abs(d) - radius_[j]);
      }
    }
    st.active = active;
    st.direction = static_cast<int>(sign_of(gp));
  } else {
    for (int j = 0; j < n_; ++j)
      st.backstress[j] = (j < k_ && j < failure_index_) ? x - s_ * radius_at(j, y) : alpha_[j];
    st.active = k_;
    st.direction = k_ > 0 ? s_ : 0;
  }
  return st;
}

Response CvodeRun::execute() {
  const std::vector<double>& stops = recorder_.stop_times();
  std::vector<double> breaks = path_.breakpoints();
  const double end = path_.end_time();
  breaks.push_back(end);
  State last;
  double t = 0.0;
  RunStatus status = RunStatus::complete;
  std::string message = "complete";
  bool strain_limit = false;
  try {
    setup(t);
    double* y = N_VGetArrayPointer(y_);
    // Virgin state: α = 0, strains 0, stress at the path's start (a strain-controlled p
    // starts at the reference pressure, a strain-controlled q at 0).
    if (ip_ >= 0) y[ip_] = model_.elasticity.reference_pressure;
    if (iq_ >= 0) y[iq_] = 0.0;
    if (p_strain_) y[kEpsV] = path_.p.value(t);
    if (q_strain_) y[kGamma] = path_.q.value(t);
    std::size_t b = 0;
    while (b + 1 < breaks.size() && breaks[b] <= t) ++b;
    double seg_end = breaks[b];
    if (!viscous_) {
      // A path starting outside the innermost surfaces drags them there without strain.
      const double x0 = material_.driving(p_of(t, y), q_of(t, y));
      for (int j = 0; j < failure_index_; ++j)
        if (std::abs(x0) > radius_[j]) alpha_[j] = x0 - sign_of(x0) * radius_[j];
      decide_mode(t, seg_end);
    }
    check(CVodeReInit(mem_, t, y_), "CVodeReInit", t);
    check(CVodeSetStopTime(mem_, seg_end), "CVodeSetStopTime", t);
    std::size_t next = 0;
    last = make_state(t);
    if (!stops.empty() && stops[0] <= t) {
      recorder_.observe(last);
      next = 1;
    }
    double last_event_t = -kInf;
    int events_here = 0;
    std::vector<int> found(viscous_ ? n_ + 2 : kRiRoots + (densify_ ? 1 : 0));
    while (next < stops.size()) {
      const double tout = std::min(stops[next], seg_end);
      sunrealtype tret = tout;
      int flag = CV_SUCCESS;
      // An event can land on a stop or breakpoint to within rounding; CVODE refuses an
      // output time that close to its start (CV_TOO_CLOSE), and nothing happens in between.
      if (tout - t > 1e-13 * std::max(1.0, std::abs(t))) {
        flag = CVode(mem_, tout, y_, &tret, CV_NORMAL);
        t = tret;
        if (flag < 0) check(flag, "CVode", tret);
        check_finite(tret);
      }
      if (flag == CV_ROOT_RETURN) {
        ++events_;
        t = tret;
        if (t - last_event_t <= 1e-12 * std::max(1.0, std::abs(t))) {
          if (++events_here > 50)
            throw RunEnd{RunStatus::numerical_failure, "event chattering: more than 50 events at " +
                                                           describe(t) + "; " + suggestion()};
        } else {
          events_here = 0;
        }
        last_event_t = t;
        check(CVodeGetRootInfo(mem_, found.data()), "CVodeGetRootInfo", t);
        last = make_state(t);
        recorder_.observe_extremum(last);
        const int ig = viscous_ ? n_ : kRootGamma;
        if (found[ig] != 0 || found[ig + 1] != 0)
          throw RunEnd{RunStatus::collapse,
                       std::string("collapse: |") + (found[ig] ? "γ" : "ε_v") +
                           "| exceeded collapse_strain = " + fmt_num(options_.collapse_strain) +
                           " at " + describe(t),
                       true};
        if (!viscous_ && found[kRootSaturation] != 0)
          throw RunEnd{RunStatus::collapse,
                       "incremental collapse: recall saturated at " + describe(t)};
        if (!viscous_) decide_mode(t, seg_end);
        restart(t);
        check(CVodeSetStopTime(mem_, seg_end), "CVodeSetStopTime", t);
        continue;
      }
      t = tout;
      if (tout == stops[next]) {
        last = make_state(t);
        recorder_.observe(last);
        ++next;
        if (options_.interrupt && options_.interrupt->load()) {
          status = RunStatus::interrupted;
          message = "interrupted at t = " + fmt_num(t);
          break;
        }
      }
      if (tout == seg_end && b + 1 < breaks.size()) {
        // A breakpoint (table knot, half period) can be a turning point: within-cycle
        // extremes must see it even when it is not an output time.
        if (next == 0 || tout != stops[next - 1]) recorder_.observe_extremum(make_state(t));
        ++b;
        seg_end = breaks[b];
        if (!viscous_) decide_mode(t, seg_end);
        restart(t);
        check(CVodeSetStopTime(mem_, seg_end), "CVodeSetStopTime", t);
      }
    }
    if (status == RunStatus::complete)
      message = "complete: " + std::to_string(recorder_.cycles_done()) + " cycles";
  } catch (const RunEnd& e) {
    status = e.status;
    message = e.message;
    strain_limit = e.strain_limit;
    if (y_) last = make_state(t);
  }
  if (mem_) {
    long v = 0;
    if (CVodeGetNumSteps(mem_, &v) >= 0) steps_ += v;
    if (CVodeGetNumRhsEvals(mem_, &v) >= 0) rhs_evals_ += v;
  }
  Response response = recorder_.finish(status, message, integrator_name_, last);
  response.strain_limit = strain_limit;
  response.steps = steps_;
  response.rhs_evaluations = rhs_evals_ + jac_rhs_evals_;
  response.events = events_;
  return response;
}

}  // namespace

Response simulate_cvode(const ModelParameters& model, const LoadPath& path,
                        const IntegrationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  validate(model);
  require(
      options.integrator == Integrator::cvode_bdf || options.integrator == Integrator::cvode_adams,
      "simulate_cvode: integrator must be cvode-bdf or cvode-adams");
  require(options.relative_tolerance > 0.0 && std::isfinite(options.relative_tolerance),
          "relative_tolerance must be positive and finite");
  require(options.absolute_tolerance > 0.0 && std::isfinite(options.absolute_tolerance),
          "absolute_tolerance must be positive and finite");
  require(options.max_steps > 0, "max_steps must be positive");
  require(options.collapse_strain > 0.0, "collapse_strain must be positive");
  // The model starts from its virgin state, x = 0 with every α = 0 and zero strain. The
  // exact integrator loads to a path start elsewhere in closed form; CVODE has no such
  // closed form, so it refuses a start away from it.
  if (path.q.control == Control::stress && path.q.value(0.0) != 0.0)
    throw Error(fmt::format(
        "the path starts at q = {:.6g}, but the model starts from its virgin state at q = 0: "
        "begin the path at q = 0 (add a first row to the table) or use the exact integrator, "
        "which loads to the starting stress at t = 0",
        path.q.value(0.0)));
  if (path.q.control == Control::strain && path.q.value(0.0) != 0.0)
    throw Error(
        fmt::format("the path starts at gamma = {:.6g}, but the model starts from its "
                    "virgin state at gamma = 0: begin the strain table at 0",
                    path.q.value(0.0)));
  if (path.p.control == Control::strain && path.p.value(0.0) != 0.0)
    throw Error(
        fmt::format("the path starts at eps_v = {:.6g}, but the model starts from its "
                    "virgin state at eps_v = 0: begin the strain table at 0",
                    path.p.value(0.0)));
  if (!model.rate_independent() && (model.recall_fading.on() || model.densification.on()))
    throw Error(fmt::format(
        "recall fading and densification hardening are implemented for the rate-independent "
        "model only (model.viscosity = {} > 0): set model.viscosity = 0, or switch them off",
        model.viscosity));
  CvodeRun run(model, path, options);
  Response response = run.execute();
  response.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return response;
}

}  // namespace shakedown::plasticity
