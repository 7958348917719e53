#pragma once
/// @file
/// The nested-surface model as an ODE for SUNDIALS CVODE (internal to plasticity/; the tests
/// use it to check the analytic Jacobian). Two formulations share one state layout and one
/// driver (cvode_driver.hpp):
///
///  RateIndependent (viscosity 0): the solver integrates within one *mode* — k sliding
///    surfaces in direction s (k = 0: elastic). The centres of the sliding elements are tied
///    to the stress point, α_j = x − s R_j, the others are frozen, so the state holds no
///    backstress at all: strains, plastic strains, the five energy integrals, p / q only
///    where that component is strain-controlled, and κ / ε_c with recall fading /
///    densification (docs/plasticity.md §2, §3). Mode changes are root functions (engagement
///    of the next surface, unloading s·ẋ = 0, saturated recall, the collapse strain, a
///    surface outgrown by densification); the mode is re-decided there and CVODE restarted.
///  Viscoplastic (viscosity > 0, Perzyna per element): every backstress is a state (and κ,
///    ε_c with recall fading / densification); the problem is stiff as η_v → 0, so BDF uses
///    Newton with an analytic Jacobian. The Macaulay kinks f_j = 0 are root functions so
///    that no step straddles one.
///
/// State layout: the fixed slots below (increments since the last restart, added to a base
/// there: CVODE's relative tolerance then applies to what happens within a segment, not to
/// a total that grows cycle by cycle), then p and q where strain-controlled, then the
/// formulation's own states.

#include <nvector/nvector_serial.h>
#include <sundials/sundials_matrix.h>

#include <cmath>
#include <string>
#include <vector>

#include "common/number_format.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

namespace shakedown::plasticity::cvode {

/// Fixed slots of the ODE state.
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

/// Ends the run from deep inside (collapse, failure); caught by Driver::run().
struct RunEnd {
  RunStatus status;
  std::string message;
  bool strain_limit = false;  ///< collapse by IntegrationOptions::collapse_strain
};

/// Everything the rate equations give at one (t, y).
struct Rates {
  double p = 0, q = 0, x = 0;
  double pdot = 0, qdot = 0, eps_v_dot = 0, gamma_dot = 0;
  double xdot = 0;
  double gamma_p_dot = 0, eps_v_p_dot = 0;
  double multiplier = 0;  ///< s·ẋ (regular plastic mode), s·λ (failure mode)
  double dissipation_rate = 0, stored_rate = 0;
  double kappa_dot = 0, eps_c_dot = 0;  ///< recall fading, densification (when on)
  /// Densification: 1 + h D⁺ Σ_j w_j (R⁰_j − R⁰_k) ≥ 0 while the outermost sliding surface k
  /// keeps up with the stress point (it stops sliding when its growth outruns it).
  double detach = 1.0;
};

inline double sign_of(double v) {
  return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0);
}

/// What both formulations share: the model's pointwise quantities on the state vector, the
/// state layout, tolerances, the energy bookkeeping, states and messages.
class Formulation {
 public:
  Formulation(const ModelParameters& model, const LoadPath& path,
              const IntegrationOptions& options);
  virtual ~Formulation() = default;
  Formulation(const Formulation&) = delete;
  Formulation& operator=(const Formulation&) = delete;

  [[nodiscard]] int size() const { return size_; }
  [[nodiscard]] virtual int root_count() const = 0;

  /// ẏ at (t, y); 0 on success, 1 (recoverable: CVODE retries a smaller step) if the rates
  /// cannot be evaluated there (rhs_problem() says why).
  virtual int rhs(double t, const double* y, double* ydot) = 0;
  /// The Jacobian ∂ẏ/∂y into J (dense, size × size); fy = ẏ(t, y); t1, t2 scratch vectors.
  virtual int jacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J, N_Vector t1,
                       N_Vector t2) = 0;
  /// The root functions at (t, y) into g[0 … root_count()).
  virtual void roots(double t, const double* y, double* g) = 0;
  /// Root directions to set after start() / decide(); empty: both directions, set once.
  [[nodiscard]] virtual std::vector<int> root_directions() const { return {}; }
  /// Sets the virgin state y at t (zeros on entry) and decides how to begin; t_next ends
  /// the first smooth piece of the path.
  virtual void start(double t, double t_next, double* y);
  /// At an event or a breakpoint: re-decides what the rates are from here to t_next.
  virtual void decide(double /*t*/, double /*t_next*/, const double* /*y*/) {}
  /// After a root: ends the run (throws RunEnd) on collapse; `found` as CVodeGetRootInfo.
  virtual void on_roots(double t, const double* y, const int* found) = 0;

  /// Absolute tolerances per component (options.absolute_tolerance is a strain).
  void absolute_tolerances(double t0, double* at);
  /// Adds the state's increments to the base and zeroes them (at a restart).
  void rebase(double* y);

  [[nodiscard]] State make_state(double t, const double* y) const;
  /// "t = … (γ = …, q = …, p = …, active surfaces = …)".
  [[nodiscard]] std::string describe(double t, const double* y) const;
  /// What to try after a numerical failure.
  [[nodiscard]] std::string suggestion() const;
  [[nodiscard]] const std::string& rhs_problem() const { return rhs_problem_; }
  [[nodiscard]] long extra_rhs_evaluations() const { return jac_rhs_evals_; }

 protected:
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
  [[nodiscard]] bool pressure_ok(double p) const {
    if (!std::isfinite(p)) return false;
    if (ratio_ || model_.elasticity.exponent != 0.0 || dilatancy_on_) return p > 0.0;
    return true;
  }

  /// α_j at (y, r) for the stress-ratio form's pressure term.
  [[nodiscard]] virtual double backstress(int j, const Rates& r, const double* y) const = 0;
  /// Backstresses, active surfaces and flow direction of the state (x the driving variable).
  virtual void fill_surfaces(const double* y, double x, State& st) const = 0;
  [[nodiscard]] virtual int active_surfaces(const double* y, double x) const = 0;
  /// Tolerances of the formulation's own states (x_scale: the driving variable's scale).
  virtual void own_tolerances(double* /*at*/, double /*atol*/, double /*x_scale*/) const {}

  /// The stress-ratio form's ṗ Σ c α²/2 term, ydot from the rates, and the finiteness check
  /// every rhs ends with.
  int finish_rhs(double t, const double* y, Rates& r, double* ydot);
  void add_pressure_term(const double* y, Rates& r) const;
  void fill_rhs(const Rates& r, double* ydot) const;

  const ModelParameters& model_;
  Material material_;
  const LoadPath& path_;
  const IntegrationOptions& options_;

  int n_ = 0;
  bool p_strain_ = false, q_strain_ = false, ratio_ = false, dilatancy_on_ = false;
  int ip_ = -1, iq_ = -1, size_ = 0;
  int failure_index_ = 0;  ///< first element with c = ∞ (n if none)
  std::vector<double> radius_, compliance_, recall_;
  std::vector<double> threshold_;  ///< a_j (empty without a threshold; model.hpp)
  double stress_scale_ = 1.0;
  double base_[kFixedSlots] = {};
  mutable std::string rhs_problem_;  ///< why the last rate evaluation was refused
  long jac_rhs_evals_ = 0;
};

/// The rate-independent formulation (see the file comment).
class RateIndependent final : public Formulation {
 public:
  RateIndependent(const ModelParameters& model, const LoadPath& path,
                  const IntegrationOptions& options);

  [[nodiscard]] int root_count() const override;
  int rhs(double t, const double* y, double* ydot) override;
  int jacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J, N_Vector t1, N_Vector t2) override;
  void roots(double t, const double* y, double* g) override;
  [[nodiscard]] std::vector<int> root_directions() const override;
  void start(double t, double t_next, double* y) override;
  void decide(double t, double t_next, const double* y) override;
  void on_roots(double t, const double* y, const int* found) override;

 private:
  enum class EvalStatus { ok, infeasible, saturated, bad_pressure };
  EvalStatus eval(double t, const double* y, int k, int s, Rates& r) const;
  [[nodiscard]] double backstress(int j, const Rates& r, const double* y) const override;
  void fill_surfaces(const double* y, double x, State& st) const override;
  [[nodiscard]] int active_surfaces(const double* y, double x) const override;
  void own_tolerances(double* at, double atol, double x_scale) const override;
  /// ζ_j at the state y (faded with κ when recall fading is on).
  [[nodiscard]] double recall_at(int j, const double* y) const {
    return fading_ ? recall_[j] * material_.recall_factor(y[ik_]) : recall_[j];
  }
  /// R_j at the state y (hardening surfaces grow with ε_c when densification is on).
  [[nodiscard]] double radius_at(int j, const double* y) const {
    return densify_ && j < failure_index_ ? radius_[j] * material_.radius_scale(y[ic_])
                                          : radius_[j];
  }
  /// Element j's recall threshold at the state y: its memory state (held at the cap once it
  /// got there), else a_j; 0 without a threshold.
  [[nodiscard]] double threshold_at(int j, const double* y) const {
    if (it_ < 0) return threshold_.empty() ? 0.0 : threshold_[j];
    return capped_[j] ? threshold_[j] : std::min(y[it_ + j], threshold_[j]);
  }
  [[nodiscard]] int engaged_count(int s, double x, int from, const double* y) const;
  /// Densification: drops outer sliding surfaces whose growth outruns the stress point.
  int keep_up(double t, const double* y, int k, int s, Rates& r) const;
  /// The stress path touches the failure surface and turns back before passing it.
  [[nodiscard]] bool only_touches_failure(int s, double t_next) const;

  bool fading_ = false, densify_ = false;
  int ik_ = -1, ic_ = -1;  ///< κ, ε_c slots (absolute values)
  /// The threshold memory (model.hpp): first of the n threshold slots (absolute values), β,
  /// and which thresholds have reached their cap (set where a root says so).
  int it_ = -1;
  double memory_ = 0.0;
  std::vector<unsigned char> capped_;
  int root_threshold_ = -1;  ///< first of the threshold roots (2 per element), -1 without
  // The stress path touches the failure surface and turns back before passing it (within
  // the root finder's resolution): the failure element is not engaged on this piece.
  bool touching_failure_ = false;
  // Mode: k sliding surfaces, direction s; frozen centres in alpha_.
  int k_ = 0, s_ = 0;
  std::vector<double> alpha_;
};

/// The viscoplastic (Perzyna) formulation (see the file comment).
class Viscoplastic final : public Formulation {
 public:
  Viscoplastic(const ModelParameters& model, const LoadPath& path,
               const IntegrationOptions& options);

  [[nodiscard]] int root_count() const override;
  int rhs(double t, const double* y, double* ydot) override;
  int jacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J, N_Vector t1, N_Vector t2) override;
  void roots(double t, const double* y, double* g) override;
  void on_roots(double t, const double* y, const int* found) override;
  void start(double t, double t_next, double* y) override;
  void decide(double t, double t_next, const double* y) override;
  /// The analytic Jacobian (what jacobian() gives CVODE), public for its test.
  void analytic_jacobian(double t, const double* y, SUNMatrix J) const;
  /// Index of backstress j in the state.
  [[nodiscard]] int backstress_slot(int j) const { return ia_ + j; }
  /// Index of element j's threshold in the state (with memory; -1 without).
  [[nodiscard]] int threshold_slot(int j) const { return it_ < 0 ? -1 : it_ + j; }

 private:
  void eval(double t, const double* y, double* ydot, Rates& r) const;
  [[nodiscard]] double backstress(int j, const Rates& r, const double* y) const override;
  void fill_surfaces(const double* y, double x, State& st) const override;
  [[nodiscard]] int active_surfaces(const double* y, double x) const override;
  void own_tolerances(double* at, double atol, double x_scale) const override;
  /// R_j at the state y (hardening surfaces grow with ε_c when densification is on).
  [[nodiscard]] double radius_at(int j, const double* y) const;

  /// Element j's recall threshold at the state y (its memory state, held at the cap once it
  /// got there, else a_j; 0 without a threshold).
  [[nodiscard]] double threshold_at(int j, const double* y) const;
  /// Whether element j's threshold grows at the state: memory on, below its cap, the centre
  /// beyond it and moving outward (α̇ = adot).
  [[nodiscard]] bool threshold_grows(int j, double aj, double adot, const double* y) const;

  int ia_ = -1;  ///< first backstress slot
  bool fading_ = false, densify_ = false;
  int ik_ = -1, ic_ = -1;  ///< κ, ε_c slots (absolute values)
  /// The threshold memory: first of the n threshold slots, β, and the capped thresholds.
  int it_ = -1;
  double memory_ = 0.0;
  std::vector<unsigned char> capped_;
};

}  // namespace shakedown::plasticity::cvode
