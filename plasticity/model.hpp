#pragma once
/// @file
/// The nested-surface kinematic-hardening model of docs/physics.md §3 as plain, validated
/// values, and the pointwise relations every integrator shares.
///
/// Stress space is the (p, q) plane of the biaxial test; compression positive,
/// p = (σ_1 + σ_2)/2, q = (σ_2 − σ_1)/2, ε_v = ε_1 + ε_2, γ = ε_2 − ε_1.
///
/// The yield surfaces live on one "driving" variable x:
///   form = stress        x = q            radii R_k and moduli H_k in stress units
///   form = stress_ratio  x = η = q / p    radii m_k and moduli H_k dimensionless
/// Surface k is |x − α_k| ≤ R_k with R_1 < … < R_n. While the stress point sits on
/// surfaces 1..k and moves outward, those surfaces translate with it (Mróz; in 1D a rigid
/// shift, so they stay tangent at the stress point and never cross) and, with no recall,
/// the plastic shear strain grows at dγ^p = dx / H_k. H_1 > H_2 > … > H_n ≥ 0;
/// H_n = 0 makes surface n the failure surface.
///
/// Equivalent series form (exact in 1D, Iwan 1967): surface j is an element with
/// compliance c_j = 1/H_j − 1/H_{j−1} (1/H_0 = 0), backstress α_j and plastic strain
/// γ_j; the elements on which the stress point sits slide, γ^p = Σ γ_j, so
/// 1/H_k = Σ_{j≤k} c_j. Armstrong–Frederick recall acts per element:
///   dα_j = dγ_j / c_j − ζ_j α_j |dγ_j|   ⇔   dγ_j = c_j dα_j / (1 − ζ_j c_j s α_j)
/// with s = sign(dγ_j). Because a sliding element's centre is tied to the stress point
/// (α_j = x − s R_j), recall changes how much plastic strain each element makes, not
/// where the surfaces are: the nesting holds for any ζ. With every ζ_j = 0 the model is
/// exactly Mróz / Iwan. Recall saturates element j at |α_j| → 1/(ζ_j c_j); a stress
/// point beyond R_j + 1/(ζ_j c_j) cannot be carried (incremental collapse).
///
/// Elasticity: dp = K(p) dε_v^e, dq = G(p) dγ^e, K, G ∝ (p / p_ref)^n (n = 0: constant).
/// Dilatancy / compaction: dε_v^p = d_0 (1 − |η| / M_d) |dγ^p|, compaction positive
/// below the stress ratio M_d, dilation above it (η = q/p in either form).
/// Viscoplastic regularisation (viscosity η_v > 0, Perzyna overstress, per element):
///   dγ_j/dt = ⟨|x − α_j| − R_j⟩ / η_v · sign(x − α_j)
/// which tends to the rate-independent model as η_v → 0. η_v is in [x]·[time].
///
/// Fading recall (optional, docs/plasticity.md §2): ζ_j(κ) = ζ_j⁰ [r + (1 − r) e^{−κ/κ₀}],
/// κ = ∫ Σ_j |dγ_j| the accumulated plastic shear strain (= ∫ |dγ^p| while every sliding
/// element moves one way, as in the rate-independent form). r = 0: the recall dies out and a
/// stress cycle shakes down after a post-compaction phase; r > 0: a steady ratchet remains.
/// Threshold recall (optional, docs/plasticity.md §7; Chaboche's threshold in the dynamic
/// recovery): element j recalls only the part of its centre's excursion beyond a_j =
/// θ (R_n − R_j), φ_j(α) = sign(α) ⟨|α| − a_j⟩:
///   dα_j = dγ_j / c_j − ζ̃_j φ_j(α_j) |dγ_j|,   ζ̃_j = ζ_j / (1 − θ),
/// the scaling keeping an element that saturated at the failure surface (|α_j| = R_n − R_j)
/// saturated there. While every centre stays within its threshold the model is Mróz / Iwan
/// (closed loops: plastic shakedown); beyond it the ratchet grows from zero like the square
/// of the excess. With memory (β > 0) the threshold is a state: it starts at initial · a_j and
/// grows by β times every outward move of |α_j| beyond it, up to a_j, so the recall dies out
/// in cycles whose excursions stay below a_j (post-compaction, then shakedown) and a steady
/// ratchet remains above. θ = 0 is plain Armstrong–Frederick recall.
/// Densification hardening (optional, docs/plasticity.md §3): every hardening surface
/// (H_j > 0) grows with the densification strain ε_c, R_j = R_j⁰ (1 + h ε_c), where
/// dε_c = ⟨D⟩ Σ_{j hardening} |dγ_j| is the compaction that the hardening elements' flow makes
/// (the dilatancy coupling above feeds it; dilation does not soften). The failure surface
/// keeps its radius (critical-state strength does not depend on density).
///
/// Energy (per unit volume): plastic work ∫ (q dγ^p + p dε_v^p); energy stored in the
/// backstresses ψ = s_x Σ_j c_j α_j² / 2, s_x = 1 (stress form) or p (ratio form), a state
/// function (a failure surface, c_j = ∞, never moves and stores nothing); dissipation =
/// plastic work − Δψ, integrated on its own from the rate
///   s_x Σ_j [(x − α_j) dγ_j + ζ_j c_j α_j² |dγ_j|] + p dε_v^p − ṗ Σ_j c_j α_j² / 2 [ratio form]
/// (≥ 0 in the stress form without dilation), so the balance holds pointwise and a periodic
/// cycle dissipates exactly its plastic work.

#include <cmath>
#include <string>
#include <vector>

#include "common/key_reference.hpp"

namespace shakedown::plasticity {

/// Which variable the surfaces are drawn in.
enum class SurfaceForm {
  stress,        ///< x = q: radii and moduli in stress units
  stress_ratio,  ///< x = η = q/p: radii and moduli dimensionless (frictional cones)
};

/// Elastic moduli K(p) = bulk (p/p_ref)^exponent, G(p) = shear (p/p_ref)^exponent.
struct Elasticity {
  double bulk_modulus = 0.0;        ///< K at p_ref [stress]
  double shear_modulus = 0.0;       ///< G at p_ref [stress]
  double reference_pressure = 1.0;  ///< p_ref [stress]
  double exponent = 0.0;            ///< n ∈ [0, 1]; 0 = constant moduli
};

/// One yield surface.
struct Surface {
  double radius = 0.0;   ///< R_k [x]
  double modulus = 0.0;  ///< H_k, tangent plastic modulus while on surface k [x]
  double recall = 0.0;   ///< ζ_k ≥ 0, Armstrong–Frederick recall of element k [1]
};

/// dε_v^p = rate (1 − |η| / stress_ratio) |dγ^p|.
struct Dilatancy {
  double rate = 0.0;          ///< d_0 ≥ 0 [1]; 0 switches the coupling off
  double stress_ratio = 1.0;  ///< M_d > 0: compaction below, dilation above [1]
};

/// Recall fading with accumulated plastic shear strain (see the file comment).
struct RecallFading {
  double strain = 0.0;  ///< κ₀ ≥ 0 [1]; 0 switches fading off (constant recall)
  double floor = 0.0;   ///< r ∈ [0, 1]: the share of the recall that never fades [1]
  [[nodiscard]] bool on() const noexcept { return strain > 0.0; }
};

/// A threshold on the recall (see the file comment; docs/plasticity.md §7): element j's recall
/// acts only on the part of its centre's excursion beyond a_j = fraction · (R_n − R_j).
struct RecallThreshold {
  double fraction = 0.0;  ///< θ ∈ [0, 1) [1]; 0 switches the threshold off (plain AF recall)
  /// β ∈ [0, 1] [1]: with memory the threshold starts at initial · a_j and takes up the share β
  /// of every outward excursion of the centre beyond it, up to a_j; 0 = no memory (fixed a_j).
  double memory = 0.0;
  double initial = 0.0;  ///< a_j(0) / a_j ∈ [0, 1] with memory [1]
  [[nodiscard]] bool on() const noexcept { return fraction > 0.0; }
  [[nodiscard]] bool has_memory() const noexcept { return on() && memory > 0.0; }
};

/// Densification hardening of the hardening surfaces (see the file comment).
struct Densification {
  double hardening = 0.0;  ///< h ≥ 0 [1]: R_j = R_j⁰ (1 + h ε_c); 0 switches it off
  [[nodiscard]] bool on() const noexcept { return hardening > 0.0; }
};

/// The model's parameters: plain values, validated by validate().
struct ModelParameters {
  std::string name = "model";
  SurfaceForm form = SurfaceForm::stress;
  Elasticity elasticity;
  std::vector<Surface> surfaces;  ///< innermost first
  Dilatancy dilatancy;
  RecallFading recall_fading;        ///< off by default
  RecallThreshold recall_threshold;  ///< off by default
  Densification densification;       ///< off by default
  double viscosity = 0.0;            ///< η_v ≥ 0 [x·time]; 0 = rate independent
  std::string stress_unit = "k_n";   ///< label only: the unit of the stresses used
  std::string time_unit = "t_s";     ///< label only

  [[nodiscard]] int size() const noexcept { return static_cast<int>(surfaces.size()); }
  [[nodiscard]] bool rate_independent() const noexcept { return viscosity == 0.0; }
  [[nodiscard]] bool has_recall() const noexcept;
  [[nodiscard]] bool has_failure_surface() const noexcept {
    return !surfaces.empty() && surfaces.back().modulus == 0.0;
  }
};

/// Throws Error naming `where` (a file or "model"), the parameter and the allowed range
/// unless: 1 ≤ n ≤ 1000 surfaces; radii finite, > 0 and strictly increasing; moduli finite,
/// ≥ 0 and strictly decreasing (0 only on the outermost); recall finite and ≥ 0 (and 0 on a failure
/// surface); K, G > 0 finite; p_ref > 0; exponent ∈ [0, 1]; dilatancy rate ≥ 0, M_d > 0; viscosity
/// ≥ 0; recall_fading.strain ≥ 0 (> 0 only with some recall), floor ∈ [0, 1];
/// densification.hardening ≥ 0 (> 0 only with dilatancy.rate > 0 and a hardening surface);
/// recall_threshold.fraction ∈ [0, 1) (> 0 only with some recall and n ≥ 2), memory and initial
/// ∈ [0, 1] (memory > 0 only with fraction > 0).
void validate(const ModelParameters& model, const std::string& where = "model");

/// Every key of a model file (`shakedown keys model`); parse_model() allows these keys only.
std::vector<input::KeyDoc> model_file_keys();

/// Reads a model from TOML text (keys: model_file_keys(), docs/reference.md); `source` names
/// the file in errors. Unknown keys are errors. `overrides` are "table.key=value" strings
/// (`--set`, input::apply_overrides) applied to the text before it is read. The result is
/// validated.
ModelParameters parse_model(const std::string& toml_text, const std::string& source,
                            const std::vector<std::string>& overrides = {});
/// Reads and parses a model file (with `overrides`, as parse_model).
ModelParameters load_model(const std::string& path, const std::vector<std::string>& overrides = {});
/// The model as TOML that parse_model() reads back to the same values (17 digits).
std::string to_toml(const ModelParameters& model);

/// Element compliances c_j = 1/H_j − 1/H_{j−1} (1/H_0 = 0) [1/x], > 0; +inf on a failure
/// surface (H_j = 0).
std::vector<double> element_compliances(const ModelParameters& model);

/// The model an Iwan parallel–series system of elastic–perfectly-plastic elements
/// (stiffness k_i, yield strain ε_yi; F(ε) = Σ k_i min(ε, ε_yi)) is equivalent to in 1D:
/// G = Σ k_i, R_k = F(ε_yk) (elements sorted by ε_y), H_k = 1/(1/E_t,k − 1/G) with
/// E_t,k = Σ_{i>k} k_i (H_n = 0). Stress form, K = G.
ModelParameters mroz_from_iwan(const std::vector<double>& stiffness,
                               const std::vector<double>& yield_strain);

/// Pointwise relations shared by every integrator.
struct Material {
  explicit Material(const ModelParameters& model);

  const ModelParameters* model;
  std::vector<double> radius;      ///< R_j
  std::vector<double> compliance;  ///< c_j (see element_compliances)
  /// ζ_j⁰ (before fading); with a threshold the scaled recall ζ̃_j = ζ_j / (1 − θ).
  std::vector<double> recall;
  /// a_j = θ (R_n − R_j), the largest threshold of element j [x]; empty without a threshold.
  std::vector<double> threshold;

  /// φ_j(α) = sign(α) ⟨|α| − a⟩: the part of a centre's excursion the recall acts on, for a
  /// threshold a ≥ 0 (α itself at a = 0).
  [[nodiscard]] static double recalled(double alpha, double a) {
    if (a == 0.0) return alpha;
    return alpha > a ? alpha - a : (alpha < -a ? alpha + a : 0.0);
  }
  /// The threshold of element j in the virgin state: a_j, or initial · a_j with memory; 0
  /// without a threshold.
  [[nodiscard]] double virgin_threshold(int j) const;

  /// ζ_j(κ) / ζ_j⁰ = r + (1 − r) e^{−κ/κ₀}; exactly 1 with fading off.
  [[nodiscard]] double recall_factor(double kappa) const;
  /// d(recall_factor)/dκ.
  [[nodiscard]] double recall_factor_slope(double kappa) const;
  /// R_j(ε_c) / R_j⁰ for a hardening surface: 1 + h ε_c (1 with densification off).
  [[nodiscard]] double radius_scale(double eps_c) const {
    return 1.0 + model->densification.hardening * eps_c;
  }

  [[nodiscard]] double bulk(double p) const;   ///< K(p) [stress]
  [[nodiscard]] double shear(double p) const;  ///< G(p) [stress]
  /// x(p, q): q or q/p.
  [[nodiscard]] double driving(double p, double q) const {
    return model->form == SurfaceForm::stress ? q : q / p;
  }
  /// dε_v^p / |dγ^p| at the stress (p, q).
  [[nodiscard]] double dilatancy(double p, double q) const {
    const Dilatancy& d = model->dilatancy;
    if (d.rate == 0.0) return 0.0;
    const double eta = p > 0.0 ? q / p : 0.0;
    return d.rate * (1.0 - std::abs(eta) / d.stress_ratio);
  }
  /// The factor s_x that turns x-space work into stress work: 1 or p.
  [[nodiscard]] double work_scale(double p) const {
    return model->form == SurfaceForm::stress ? 1.0 : p;
  }
};

}  // namespace shakedown::plasticity
