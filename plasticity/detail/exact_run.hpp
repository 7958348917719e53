#pragma once
/// @file
/// The event-driven exact integrator's run (plasticity/exact.cpp: the method), shared by its
/// files: exact_elements.cpp (the play operators: sliding, engagement, reversal, the
/// closed-form update of a monotone move), exact_quadrature.cpp (the path integrals where
/// the mean stress matters), exact_fading.cpp (recall fading: collocation in κ along a move),
/// exact_densification.cpp (densification, and fading with the path integrals: an ODE in ε_c
/// and κ along a piece, with moving events) and exact.cpp (the run over the path, its
/// messages, the entry points). Internal to the plasticity library.

#include <array>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "plasticity/integrate.hpp"

namespace shakedown::plasticity::exact_detail {

inline constexpr double kEps = std::numeric_limits<double>::epsilon();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// g(e) = log1p(e) − e + e²/2, accurate to rounding for e ∈ (−1, 1) (exact_elements.cpp).
double log1p_remainder(double e);
/// ln(1 + z) / z, 1 at z = 0.
double log1p_ratio(double z);
/// Recall part of an element's dissipation while sliding from u_a to u_b (u = s α):
/// c ∫ κ u² / (1 − κ u) du, κ = ζ c (exact_elements.cpp).
double recall_dissipation(double c, double kappa, double u_a, double u_b);

/// An element's recall threshold while it slides (model.hpp, docs/plasticity.md §7): the
/// current value a, its cap (a_j) and the memory β (0: a stays where it is).
struct ElementThreshold {
  double a = 0.0, cap = 0.0, memory = 0.0;
};

/// What one element with a threshold makes while it slides from u_a to u_b (u = s α,
/// u_b ≥ u_a), recall κ = ζ̃ c acting on φ(u) = sign(u) ⟨|u| − a⟩. u crosses at most three
/// stretches, each in closed form: the inner tail u < −a (φ = u + a), the dead zone |u| ≤ a
/// (no recall: c du), and the outer tail u > a, where with memory a first grows at β per
/// unit of u (φ grows at 1 − β) up to its cap, then stays.
struct ThresholdSlide {
  double strain = 0.0;     ///< ∫ c du / (1 − κ φ) = |Δγ_j|
  double recall = 0.0;     ///< recall dissipation ∫ κ u φ c du / (1 − κ φ)
  double threshold = 0.0;  ///< a at u_b
  double slope = 0.0;      ///< d|γ_j|/du at u_b: c / (1 − κ φ(u_b))
  bool saturated = false;  ///< 1 − κ φ(u_b) ≤ 0: the element cannot carry u_b
};
ThresholdSlide slide_with_threshold(double c, double kappa, const ElementThreshold& threshold,
                                    double u_a, double u_b);
/// The threshold at u along a slide that started at u_ref with threshold `threshold`
/// (closed form of the memory rule), and φ there.
double threshold_along(const ElementThreshold& threshold, double u_ref, double u);

/// The m-node Gauss–Legendre rule on [−1, 1] (nodes ascending) into node[0..m), weight[0..m).
void gauss_legendre_rule(int m, double* node, double* weight);

/// Most stages of a collocation rule (collocation()).
inline constexpr int kMaxNodes = 8;

/// The m-stage Gauss–Legendre collocation method on [0, 1] (exact_fading.cpp): nodes c_i,
/// weights b_i, and A_ik = ∫_0^{c_i} ℓ_k(t) dt for the Lagrange polynomials ℓ_k of the nodes.
/// Superconvergent at the end of a step: error O(h^{2m}) for an analytic right side.
struct Collocation {
  int m = 0;
  std::array<double, kMaxNodes> c{}, b{};
  std::array<std::array<double, kMaxNodes>, kMaxNodes> a{};
  explicit Collocation(int nodes);
};
/// The rule with m = 2, 3, 4, 6 or 8 stages (any other m: 8).
const Collocation& collocation(int m);

/// One sliding element of a move with recall fading (exact_fading.cpp): it slides from
/// y = y_on on, where u = s α_j starts at u_on and then grows as u_on + (y − y_on).
struct FadingElement {
  int j = 0;
  double y_on = 0.0, u_on = 0.0;
  double c = 0.0, kappa = 0.0;          ///< c_j and ζ_j⁰ c_j (before fading)
  ElementThreshold threshold;           ///< a, cap, memory: all 0 without a threshold
  double strain = 0.0, recall = 0.0;    ///< |Δγ_j| and its recall dissipation so far
  double phi_0 = 0.0, phi_slope = 0.0;  ///< φ at the interval's start, dφ/dy along it
};

/// One finite element in a move whose flow feeds back into the surfaces (a coupled move,
/// exact_densification.cpp): densification grows its radius R_j⁰ (1 + h ε_c), fading scales
/// its recall by f(κ), and both ε_c and κ are what the move itself accumulates.
struct CoupledElement {
  int j = 0;
  double c = 0.0, kappa = 0.0, radius = 0.0;  ///< c_j, ζ_j c_j (before fading), R_j⁰
  bool engaged = false;                       ///< slides, tied to the stress point
  double alpha = 0.0;                         ///< the centre while it does not slide [x]
  /// u = s α_j where the current stretch of its slide began, and the threshold there (all 0
  /// without one): φ(u) = recalled(u, threshold_along(threshold, u_ref, u)) until the next kink.
  double u_ref = 0.0;
  ElementThreshold threshold;
};

/// What a coupled move accumulates along its piece, as slots of one array: the states ε_c and
/// κ, then the quadratures ε_v^p, ∫ p dε_v^p, ∫ q dγ^p and the dissipation of the elements
/// (with the ratio form's −ṗ Σ c α²/2; without p dε_v^p).
enum CoupledSlot : int { kEpsC = 0, kKappa, kEpsVP, kWorkVP, kWorkQP, kDissipated, kCoupledSlots };
using CoupledValues = std::array<double, kCoupledSlots>;

/// The flow of a coupled move at one λ of its piece.
struct CoupledRates {
  CoupledValues rate{};  ///< d/dλ of every slot
  double x = 0.0;        ///< the driving variable
  double speed = 0.0;    ///< s dx/dλ ≥ 0
  /// C = Σ w_j and B = Σ w_j R_j⁰ over the engaged elements (w_j = c_j / (1 − ζ_j c_j f φ_j)),
  /// and D⁺ (0 without densification): s du_j/dλ = speed (1 + h D⁺ (B − R_j⁰ C)) / (1 + h D⁺ B).
  double C = 0.0, B = 0.0, d_plus = 0.0;
  double pole = kInf;    ///< λ to the nearest singularity of the flow (coupled_rates' scales)
  double closest = 1.0;  ///< the smallest 1 − ζ_j c_j f φ_j of an engaged element (scales)
  /// The element whose recall saturates here (coupled_rates false), else the engaged one
  /// nearest to saturation (-1: none has recall).
  int saturated = -1;
};

/// An event of a coupled move: element `element` (an index of its CoupledElement) engages
/// (s x − R_j(ε_c) reaches `level` = s α_j), reaches a kink of φ (u_j reaches `level`), or
/// detaches (its growth outruns the stress point: 1 + h D⁺ (B − R_j⁰ C) falls to 0). The
/// value rises through the window [low, high] where the event is taken.
struct CoupledEvent {
  enum Kind : unsigned char { engage, kink, detach } kind = engage;
  int element = 0;
  double level = 0.0, low = 0.0, high = 0.0;
  double start = 0.0, end = 0.0;  ///< the value at the step's start and end
};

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
  /// outgrown: densification grows a hardening surface to the failure surface's radius (a
  /// numerical failure, not a collapse: the nested surfaces would cross); stalled: a coupled
  /// move's steps shrank without end away from any saturation (a numerical failure).
  enum Kind {
    none,
    failure_surface,
    saturation,
    strain_limit,
    volume_limit,
    outgrown,
    stalled
  } kind = none;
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
  double walked = 0.0;  ///< κ = ∫ Σ_j |dγ_j| (coupled moves; State::kappa with fading)
};

/// An element's part in a monotone move of x (ExactRun::part_in_move).
enum class MovePart {
  none,     ///< it neither slides nor sits on its surface
  sits,     ///< the failure surface, reached and held (to rounding) without sliding
  slides,   ///< engaged, or engaging before the move ends
  crosses,  ///< the failure surface would be crossed: collapse under stress control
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
    threshold_ = model.recall_threshold.on();
    fading_ = model.recall_fading.on();
    memory_ = model.recall_threshold.has_memory() ? model.recall_threshold.memory : 0.0;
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
    densify_ = model.densification.on();
    hardening_ = densify_ ? model.densification.hardening : 0.0;
    coupled_mode_ = quadrature_ && (densify_ || (fading_ && plastic_quadrature_));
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
  /// Element j's part in the move of x from pt.x to x_b in direction s.
  [[nodiscard]] MovePart part_in_move(const Point& pt, int j, double x_b, int s) const;
  /// slide_elements with recall fading: the recall depends on κ = ∫ |dγ^p|, which the move
  /// itself accumulates, so the strains are integrated along the move (exact_fading.cpp).
  bool slide_fading(Point& pt, double x_b, int s, Cause* cause, ElementSums* sums);
  /// Integrates the engaged elements of `sliding_` from y0 to y1 (no breakpoint between),
  /// starting at κ = *kappa. False, with the element, if a recall saturates.
  bool integrate_fading(double y0, double y1, double* kappa, int* saturated);
  /// Quadrature mode: the move from pt.state.t to t_b (both components stress-controlled).
  bool move_quadrature(Point& pt, double t_b, Cause* cause);
  /// The quadrature mode with densification, or with fading and a p-dependent plastic term:
  /// ε_c and κ feed back into the radii and the recall, so they are an ODE along the piece,
  /// with the engagements, kinks and detachments as events (exact_densification.cpp).
  bool move_coupled(Point& pt, double t_b, Cause* cause);
  /// The rates of a coupled move at λ of `seg` with ε_c = z[0], κ = z[1] (the elements of
  /// engaged_ sliding), with `scales` also the pole. False where an engaged element's recall
  /// saturates.
  bool coupled_rates(const Segment& seg, int s, double lambda, const double* z, CoupledRates* r,
                     bool scales) const;
  /// One collocation step of `nodes` stages and length *step from λ with states z and rates
  /// `start` there: the increments of every slot into *dz. With a `target` (an engagement or
  /// a kink) the length is adjusted, up to `longest`, so that the step ends on it, and
  /// returned in *step. False if the stages do not converge or an element saturates within
  /// the step (*saturated: which).
  bool coupled_step(const Segment& seg, int s, double lambda, const double* z,
                    const CoupledRates& start, double* step, int nodes, const CoupledEvent* target,
                    double longest, CoupledValues* dz, int* saturated);
  /// The events that may happen after λ (rates r, ε_c) before the segment ends, into events_.
  void coupled_events(const Segment& seg, int s, const CoupledRates& r, double eps_c);
  /// The value of `event` at a point with rates r and ε_c.
  [[nodiscard]] double coupled_event_value(const CoupledEvent& event, int s, const CoupledRates& r,
                                           double eps_c) const;
  /// 1 + h D⁺ (B − R_j⁰ C) of element e: > 0 while its surface keeps up with the stress point.
  [[nodiscard]] double keeps_up(const CoupledElement& e, const CoupledRates& r) const {
    return 1.0 + hardening_ * r.d_plus * (r.B - e.radius * r.C);
  }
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
  /// Element j's threshold in the state (its current value with memory, else a_j).
  [[nodiscard]] ElementThreshold element_threshold(const Point& pt, int j) const {
    return {memory_ > 0.0 ? pt.state.threshold[j] : material_.threshold[j], material_.threshold[j],
            memory_};
  }
  /// The largest |u| element j can reach before its recall saturates [x].
  [[nodiscard]] double saturation_reach(int j) const {
    return (threshold_ ? material_.threshold[j] : 0.0) + 1.0 / kappa_[j];
  }
  [[nodiscard]] std::string describe(const Cause& cause, const Point& at, double t_hit) const;

  const ModelParameters& model_;
  const LoadPath& path_;
  const IntegrationOptions& options_;
  Material material_;
  std::vector<ElementKind> kind_;
  std::vector<double> kappa_;  ///< ζ_j c_j
  int failure_ = -1;
  bool ratio_form_ = false, quadrature_ = false, pressure_elastic_ = false;
  bool threshold_ = false;              ///< recall acts beyond a threshold (model.hpp)
  bool fading_ = false;                 ///< the recall fades with κ (model.hpp)
  std::vector<FadingElement> sliding_;  ///< scratch of slide_fading
  std::vector<double> fading_breaks_;   ///< scratch of slide_fading
  std::vector<FadingElement*> active_;  ///< scratch of integrate_fading: the engaged elements
  std::vector<double> flows_;           ///< scratch of integrate_fading: c/w per node, element
  double memory_ = 0.0;                 ///< β of the threshold's memory; 0: fixed thresholds
  /// The plastic parts need the quadrature too (dilatancy; ratio form with p varying), so
  /// pieces are cut at engagements; pressure-dependent moduli alone need one pass a piece.
  bool plastic_quadrature_ = false;
  std::vector<std::pair<double, int>> splits_;  ///< scratch of move_quadrature
  bool densify_ = false;                        ///< hardening radii grow with ε_c (model.hpp)
  bool coupled_mode_ = false;   ///< the quadrature mode's moves are coupled (move_coupled)
  double hardening_ = 0.0;      ///< h of R_j = R_j⁰ (1 + h ε_c); 0 without densification
  double frozen_energy_ = 0.0;  ///< scratch of move_coupled: Σ c α²/2 not sliding
  std::vector<CoupledElement> coupled_;  ///< scratch of move_coupled: the finite elements
  std::vector<int> engaged_;             ///< scratch of move_coupled: the sliding ones
  std::array<CoupledRates, kMaxNodes> stage_rates_;  ///< scratch of coupled_step
  std::vector<CoupledEvent> events_;                 ///< scratch of move_coupled
  std::vector<double> cuts_;  ///< scratch of move_coupled: the kinks of D, D⁺
  Point probe_;               ///< scratch of move_quadrature
  double p_start_ = 0.0, shear_ = 0.0, bulk_ = 0.0, scale_ = 1.0, elastic_compliance_ = 0.0;
  long increments_ = 0, evaluations_ = 0;
};

}  // namespace shakedown::plasticity::exact_detail
