#pragma once
/// @file
/// Analytic shear backbones and the nested surfaces that follow them (calibration/fit.hpp,
/// "Parametrisation"; stress form, τ ≡ q, γ = ε_2 − ε_1, dq = G dγ^e).
///
///   hyperbolic       τ = G γ / (1 + γ/γ_ref)   ⇔   γ(τ) = γ_ref τ / (τ_max − τ), τ_max = G γ_ref
///   Ramberg–Osgood   γ(τ) = τ/G (1 + α |τ/τ_f|^(ρ−1))      (τ_ref = τ_f, the failure stress)
///
/// Both start with the elastic tangent G. Unloading and reloading need no extra rule: the
/// nested surfaces reproduce Masing's (loops are the backbone scaled by 2 from the
/// reversal, docs/physics.md §3).
///
/// Discretisation. The nested model of n surfaces is elastic below R_1 and has plastic
/// modulus H_k between R_k and R_{k+1}: its monotonic plastic strain γ^p is piecewise linear
/// in τ, 0 up to R_1. It is made to interpolate the backbone's plastic strain
/// g(τ) = γ(τ) − τ/G shifted by δ_1 = g(R_1) (the plastic strain the model cannot have in
/// its elastic range): 1/H_k = (g(R_{k+1}) − g(R_k)) / (R_{k+1} − R_k). Because g is convex,
/// these secants increase, so H_1 > H_2 > … as the model requires, whatever n and R_1 (an
/// interpolation through (R_1, 0) and the curve beyond would not keep that for n ≳ 20). The
/// radii R_k are the stresses at strains γ_k geometric from γ(R_1) to γ(R_n): for a power
/// law γ ∝ τ^m — Ramberg–Osgood above the knee, the hyperbola near its asymptote in
/// (τ_max − τ) — geometric strain levels give every segment the same relative
/// interpolation error, so the surfaces crowd where the curve bends most. The last
/// surface is the failure surface (H_n = 0) or, without one, has the backbone's tangent
/// at R_n: 1/H_n = g'(R_n).
///
/// Error (what the test asserts): with e(τ) = γ_model(τ) − γ(τ) on monotonic loading,
///   τ ≤ R_1:              e = −g(τ)                  ∈ [−δ_1, 0]
///   R_k ≤ τ ≤ R_{k+1}:    e + δ_1 = chord − g  ∈ [0, (τ − R_k)(R_{k+1} − τ)/2 · max g'']
/// (the chord of a convex function lies above it, by at most that: linear interpolation's
/// remainder), max g'' = max(g''(R_k), g''(R_{k+1})) since g'' is monotone on each segment
/// for both curves. backbone_error_interval() returns that interval. It holds for the model
/// without recall: recall (ζ > 0) adds strain on first loading as the elements near
/// saturation, so the fitted backbone is the recall-free part of the curve; viscosity adds
/// rate-dependent strain, densification moves the radii with ε_c. All three combine with
/// the backbone's surfaces as with geometric ones.

#include <utility>
#include <vector>

#include "calibration/fit.hpp"

namespace shakedown::calibration {

/// One analytic backbone (kind hyperbolic or ramberg_osgood).
struct BackboneCurve {
  Backbone kind = Backbone::hyperbolic;
  double shear_modulus = 0.0;     ///< G [stress]
  double failure_stress = 0.0;    ///< τ_f = R_n [stress]; Ramberg–Osgood's τ_ref
  double reference_strain = 0.0;  ///< γ_ref [1] (hyperbolic; τ_max = G γ_ref > τ_f)
  double alpha = 0.0;             ///< α > 0 [1] (Ramberg–Osgood)
  double exponent = 0.0;          ///< ρ > 1 [1] (Ramberg–Osgood)

  /// γ(τ) for 0 ≤ τ (< τ_max for the hyperbola).
  [[nodiscard]] double strain(double tau) const;
  /// g(τ) = γ(τ) − τ/G, its first and second derivatives.
  [[nodiscard]] double plastic_strain(double tau) const;
  [[nodiscard]] double plastic_slope(double tau) const;
  [[nodiscard]] double plastic_curvature(double tau) const;
  /// τ(γ) on [0, τ_f]: closed form for the hyperbola, bisection for Ramberg–Osgood.
  [[nodiscard]] double stress(double gamma) const;
};

/// Throws Error naming `where` unless the curve's parameters are in range (G, τ_f > 0;
/// hyperbolic γ_ref > 0 and G γ_ref > τ_f; Ramberg–Osgood α > 0, ρ > 1).
void check_backbone(const BackboneCurve& curve, const std::string& where);

/// The radii R_1 … R_n and moduli H_1 … H_n of n ≥ 2 surfaces that follow `curve` from the
/// first yield `first_yield` (0 < R_1 < τ_f) to R_n = τ_f, as in the file comment.
struct BackboneSurfaces {
  std::vector<double> radius, modulus;
};
BackboneSurfaces backbone_surfaces(const BackboneCurve& curve, double first_yield, int n,
                                   bool failure_surface);

/// The interval [lo, hi] that e(τ) = γ_model(τ) − γ(τ) lies in on monotonic loading from
/// the virgin state, for 0 ≤ τ ≤ R_n (file comment).
std::pair<double, double> backbone_error_interval(const BackboneCurve& curve,
                                                  const std::vector<double>& radius, double tau);

}  // namespace shakedown::calibration
