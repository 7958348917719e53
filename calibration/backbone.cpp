// Analytic backbones and the surfaces that interpolate them (calibration/detail/backbone.hpp).
#include "calibration/detail/backbone.hpp"

#include <fmt/format.h>

#include <cmath>

#include "common/error.hpp"

namespace shakedown::calibration {

std::string to_string(Backbone backbone) {
  switch (backbone) {
    case Backbone::hyperbolic:
      return "hyperbolic";
    case Backbone::ramberg_osgood:
      return "ramberg_osgood";
    case Backbone::geometric:
      break;
  }
  return "geometric";
}

double BackboneCurve::strain(double tau) const {
  if (kind == Backbone::hyperbolic) {
    const double tau_max = shear_modulus * reference_strain;
    return reference_strain * tau / (tau_max - tau);
  }
  return tau / shear_modulus *
         (1.0 + alpha * std::pow(std::abs(tau / failure_stress), exponent - 1.0));
}

double BackboneCurve::plastic_strain(double tau) const {
  if (kind == Backbone::hyperbolic) {
    // γ − τ/G = τ² / (G (τ_max − τ)), written without the cancellation.
    const double tau_max = shear_modulus * reference_strain;
    return tau * tau / (shear_modulus * (tau_max - tau));
  }
  return alpha * tau / shear_modulus * std::pow(std::abs(tau / failure_stress), exponent - 1.0);
}

double BackboneCurve::plastic_slope(double tau) const {
  if (kind == Backbone::hyperbolic) {
    const double tau_max = shear_modulus * reference_strain;
    const double u = tau_max - tau;
    return tau * (2.0 * u + tau) / (shear_modulus * u * u);
  }
  return alpha * exponent / shear_modulus *
         std::pow(std::abs(tau / failure_stress), exponent - 1.0);
}

double BackboneCurve::plastic_curvature(double tau) const {
  if (kind == Backbone::hyperbolic) {
    const double tau_max = shear_modulus * reference_strain;
    const double u = tau_max - tau;
    return 2.0 * reference_strain * tau_max / (u * u * u);
  }
  return alpha * exponent * (exponent - 1.0) / (shear_modulus * failure_stress) *
         std::pow(std::abs(tau / failure_stress), exponent - 2.0);
}

double BackboneCurve::stress(double gamma) const {
  if (kind == Backbone::hyperbolic) return shear_modulus * gamma / (1.0 + gamma / reference_strain);
  // γ(τ) increases strictly: bisection on [0, τ_f] (γ ≤ γ(τ_f) here) to the last bit.
  double lo = 0.0, hi = failure_stress;
  if (gamma >= strain(hi)) return hi;
  for (int k = 0; k < 200 && hi - lo > 1e-16 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (strain(mid) < gamma ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

void check_backbone(const BackboneCurve& c, const std::string& where) {
  const std::string name = to_string(c.kind);
  if (!(std::isfinite(c.shear_modulus) && c.shear_modulus > 0.0 &&
        std::isfinite(c.failure_stress) && c.failure_stress > 0.0))
    throw Error(
        fmt::format("{}: backbone {} needs shear_modulus > 0 and radius_max > 0", where, name));
  if (c.kind == Backbone::hyperbolic) {
    if (!(std::isfinite(c.reference_strain) && c.reference_strain > 0.0))
      throw Error(fmt::format("{}: backbone hyperbolic: reference_strain = {} must be > 0", where,
                              c.reference_strain));
    if (!(c.failure_stress < c.shear_modulus * c.reference_strain))
      throw Error(fmt::format(
          "{}: backbone hyperbolic: radius_max = {} (the failure stress) must be below the "
          "asymptote shear_modulus × reference_strain = {}",
          where, c.failure_stress, c.shear_modulus * c.reference_strain));
  } else if (c.kind == Backbone::ramberg_osgood) {
    if (!(std::isfinite(c.alpha) && c.alpha > 0.0 && std::isfinite(c.exponent) && c.exponent > 1.0))
      throw Error(fmt::format(
          "{}: backbone ramberg_osgood: ro_alpha = {} must be > 0 and ro_exponent = {} > 1", where,
          c.alpha, c.exponent));
  } else {
    throw Error(fmt::format("{}: backbone geometric has no analytic curve", where));
  }
}

BackboneSurfaces backbone_surfaces(const BackboneCurve& c, double first_yield, int n,
                                   bool failure_surface) {
  require(n >= 2,
          fmt::format("backbone {} needs at least 2 surfaces, not {}", to_string(c.kind), n));
  check_backbone(c, "backbone_surfaces");
  if (!(first_yield > 0.0 && first_yield < c.failure_stress))
    throw Error(fmt::format("backbone {}: radius_min = {} must be in (0, radius_max = {})",
                            to_string(c.kind), first_yield, c.failure_stress));
  BackboneSurfaces s;
  const double g1 = c.strain(first_yield), gn = c.strain(c.failure_stress);
  for (int k = 0; k < n; ++k)
    s.radius.push_back(c.stress(g1 * std::pow(gn / g1, static_cast<double>(k) / (n - 1))));
  s.radius.front() = first_yield;  // pinned exactly (pow and the inverse may round)
  s.radius.back() = c.failure_stress;
  for (int k = 0; k + 1 < n; ++k)
    s.modulus.push_back((s.radius[k + 1] - s.radius[k]) /
                        (c.plastic_strain(s.radius[k + 1]) - c.plastic_strain(s.radius[k])));
  s.modulus.push_back(failure_surface ? 0.0 : 1.0 / c.plastic_slope(c.failure_stress));
  return s;
}

std::pair<double, double> backbone_error_interval(const BackboneCurve& c,
                                                  const std::vector<double>& radius, double tau) {
  const double delta = c.plastic_strain(radius.front());
  if (tau <= radius.front()) return {-c.plastic_strain(tau), 0.0};
  for (std::size_t k = 0; k + 1 < radius.size(); ++k)
    if (tau <= radius[k + 1]) {
      const double a = radius[k], b = radius[k + 1];
      const double curvature = std::max(c.plastic_curvature(a), c.plastic_curvature(b));
      return {-delta, -delta + 0.5 * (tau - a) * (b - tau) * curvature};
    }
  return {-delta, -delta};
}

}  // namespace shakedown::calibration
