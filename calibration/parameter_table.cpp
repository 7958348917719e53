#include "calibration/parameter_table.hpp"

#include <algorithm>

namespace shakedown::calibration {

namespace {

using P = Parameter;
using R = ParameterRange;
constexpr std::optional<double> kRequired = std::nullopt;
constexpr std::optional<Backbone> kEvery = std::nullopt;

}  // namespace

const std::array<ParameterDescriptor, kParameterCount>& parameter_table() {
  static const std::array<ParameterDescriptor, kParameterCount> table = {{
      {P::shear_modulus, "shear_modulus", "stress", "elastic shear modulus G", true, R::positive,
       kRequired, kEvery},
      {P::bulk_modulus, "bulk_modulus", "stress", "elastic bulk modulus K", true, R::positive,
       kRequired, kEvery},
      {P::radius_min, "radius_min", "x", "radius R_1 of the innermost surface (first yield)", true,
       R::positive, kRequired, kEvery},
      {P::radius_max, "radius_max", "x",
       "radius R_n of the outermost surface (the failure stress with failure_surface)", true,
       R::positive, kRequired, kEvery},
      {P::modulus_max, "modulus_max", "x", "plastic modulus H_1 of the innermost surface", true,
       R::positive, kRequired, Backbone::geometric},
      {P::modulus_min, "modulus_min", "x",
       "plastic modulus H_{n-1} (H_n with failure_surface = false)", true, R::positive, kRequired,
       Backbone::geometric},
      {P::recall, "recall", "1",
       "Armstrong-Frederick recall: zeta_j = recall h_j / (R_n - R_j); 1 saturates every "
       "element at the failure surface, 0 is pure Mroz",
       false, R::non_negative, 0.0, kEvery},
      {P::dilatancy_rate, "dilatancy_rate", "1", "dilatancy d_0: deps_v^p = D |dgamma^p|", false,
       R::non_negative, 0.0, kEvery},
      {P::dilatancy_ratio, "dilatancy_ratio", "1",
       "stress ratio M_d of D = d_0 (1 - |q/p| / M_d): compaction below, dilation above", false,
       R::positive, 1.0, kEvery},
      {P::viscosity, "viscosity", "x·time", "overstress viscosity eta_v (0: rate independent)",
       true, R::non_negative, 0.0, kEvery},
      {P::recall_fading_strain, "recall_fading_strain", "1",
       "recall fades with the accumulated plastic strain over kappa_0 (0: no fading)", true,
       R::non_negative, 0.0, kEvery},
      {P::recall_fading_floor, "recall_fading_floor", "1", "share r of the recall that never fades",
       false, R::unit, 0.0, kEvery},
      {P::densification_hardening, "densification_hardening", "1",
       "densification hardening h: R_j = R_j0 (1 + h eps_c)", false, R::non_negative, 0.0, kEvery},
      {P::reference_strain, "reference_strain", "1",
       "reference strain gamma_ref of the hyperbolic backbone", true, R::positive, kRequired,
       Backbone::hyperbolic},
      {P::ro_alpha, "ro_alpha", "1",
       "Ramberg-Osgood alpha: plastic over elastic strain at the failure stress", true, R::positive,
       kRequired, Backbone::ramberg_osgood},
      {P::ro_exponent, "ro_exponent", "1", "Ramberg-Osgood exponent rho", false, R::above_one,
       kRequired, Backbone::ramberg_osgood},
      {P::recall_threshold, "recall_threshold", "1",
       "threshold theta of the recall: element j recalls only beyond theta (R_n - R_j) (0: "
       "plain recall)",
       false, R::unit_open, 0.0, kEvery},
      {P::threshold_memory, "threshold_memory", "1",
       "memory beta of the threshold: it grows by beta of each outward excursion beyond it "
       "(0: fixed)",
       false, R::unit, 0.0, kEvery},
      {P::threshold_initial, "threshold_initial", "1",
       "the threshold's virgin value over its cap, with memory", false, R::unit, 0.0, kEvery},
  }};
  return table;
}

input::Bounds ParameterDescriptor::bounds(plasticity::SurfaceForm form) const {
  switch (range) {
    case R::positive:
      if ((id == P::radius_min || id == P::radius_max) &&
          form == plasticity::SurfaceForm::stress_ratio)
        return input::Bounds{0.0, 1.0, true, true, {}, "the stress_ratio form"};
      return input::above(0.0);
    case R::non_negative:
      return input::at_least(0.0);
    case R::unit:
      return input::closed(0.0, 1.0);
    case R::unit_open:
      return input::Bounds{0.0, 1.0, false, true, {}, {}};
    case R::above_one:
      return input::above(1.0);
  }
  return input::any_finite();
}

std::optional<Parameter> find_parameter(std::string_view name) {
  for (const ParameterDescriptor& d : parameter_table())
    if (name == d.name) return d.id;
  return std::nullopt;
}

const std::vector<std::string>& parameter_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const ParameterDescriptor& d : parameter_table()) out.emplace_back(d.name);
    return out;
  }();
  return names;
}

}  // namespace shakedown::calibration
