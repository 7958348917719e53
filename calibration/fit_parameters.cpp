// The parametrisation (calibration/fit.hpp, "Parametrisation"): the model a parameter
// vector describes, and the optimiser's coordinates, the unit cube of the fitted parameters.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

#include "calibration/detail/backbone.hpp"
#include "calibration/detail/fit_misfit.hpp"
#include "common/error.hpp"

namespace shakedown::calibration {

double detail::checked_unit(double u) {
  return std::clamp(std::isfinite(u) ? u : 0.5, 0.0, 1.0);
}

using detail::checked_unit;

std::vector<int> fitted_indices(const FitSpec& spec) {
  std::vector<int> out;
  for (std::size_t i = 0; i < spec.parameters.size(); ++i)
    if (spec.parameters[i].fitted) out.push_back(static_cast<int>(i));
  return out;
}

double to_unit(const ParameterSpec& p, double value) {
  return p.log_scale ? std::log(value / p.lower) / std::log(p.upper / p.lower)
                     : (value - p.lower) / (p.upper - p.lower);
}

double from_unit(const ParameterSpec& p, double u) {
  return p.log_scale ? p.lower * std::pow(p.upper / p.lower, u) : p.lower + u * (p.upper - p.lower);
}

std::vector<double> parameters_from_unit(const FitSpec& spec, const std::vector<double>& unit) {
  require(
      spec.parameters.size() == parameter_names().size(),
      fmt::format("{}: the fit needs all {} parameters", spec.source, parameter_names().size()));
  std::vector<double> values;
  for (const ParameterSpec& p : spec.parameters) values.push_back(p.value);
  const std::vector<int> fitted = fitted_indices(spec);
  require(unit.size() == fitted.size(),
          fmt::format("{} unit coordinates for {} fitted parameters", unit.size(), fitted.size()));
  for (std::size_t k = 0; k < fitted.size(); ++k) {
    const ParameterSpec& p = spec.parameters[fitted[k]];
    const double u = checked_unit(unit[k]);
    values[fitted[k]] = from_unit(p, u);
    if (u == 0.0) values[fitted[k]] = p.lower;  // exactly at the bounds
    if (u == 1.0) values[fitted[k]] = p.upper;
  }
  return values;
}

std::vector<double> unit_from_parameters(const FitSpec& spec, const std::vector<double>& values) {
  require(values.size() == parameter_names().size(),
          fmt::format("{} values for {} parameters", values.size(), parameter_names().size()));
  std::vector<double> unit;
  for (int i : fitted_indices(spec)) {
    const ParameterSpec& p = spec.parameters[i];
    unit.push_back(checked_unit(to_unit(p, values[i])));
  }
  return unit;
}

std::vector<double> start_parameters(const FitSpec& spec) {
  std::vector<double> values;
  for (const ParameterSpec& p : spec.parameters) {
    double v = p.value;
    if (p.fitted && !p.has_start && v == 0.0)
      v = p.log_scale ? std::sqrt(p.lower * p.upper) : 0.5 * (p.lower + p.upper);
    values.push_back(v);
  }
  return values;
}

plasticity::ModelParameters model_from_parameters(const FitSpec& spec,
                                                  const std::vector<double>& values) {
  require(values.size() == parameter_table().size(),
          fmt::format("model_from_parameters needs {} values ({}), got {}",
                      parameter_table().size(), fmt::join(parameter_names(), ", "), values.size()));
  using P = Parameter;
  const ParameterValues v(values);
  const int n = spec.surfaces;
  require(n >= 1 && n <= 1000,
          fmt::format("{}: fit.surfaces = {} must be in [1, 1000]", spec.source, n));
  plasticity::ModelParameters m;
  m.name = "fitted";
  m.form = spec.form;
  m.elasticity.shear_modulus = v[P::shear_modulus];
  m.elasticity.bulk_modulus = v[P::bulk_modulus];
  m.surfaces.resize(n);
  const double r1 = v[P::radius_min], rn = v[P::radius_max];
  if (spec.backbone != Backbone::geometric) {
    require(spec.form == plasticity::SurfaceForm::stress,
            fmt::format("{}: fit.backbone = \"{}\" needs form = \"stress\"", spec.source,
                        to_string(spec.backbone)));
    BackboneCurve curve;
    curve.kind = spec.backbone;
    curve.shear_modulus = v[P::shear_modulus];
    curve.failure_stress = rn;
    curve.reference_strain = v[P::reference_strain];
    curve.alpha = v[P::ro_alpha];
    curve.exponent = v[P::ro_exponent];
    check_backbone(curve, spec.source.empty() ? "fitted model" : spec.source);
    const BackboneSurfaces b = backbone_surfaces(curve, r1, n, spec.failure_surface);
    for (int k = 0; k < n; ++k) {
      m.surfaces[k].radius = b.radius[k];
      m.surfaces[k].modulus = b.modulus[k];
    }
  } else {
    // Radii geometric from R_1 to R_n (one surface: R_n).
    for (int k = 0; k < n; ++k)
      m.surfaces[k].radius = n == 1 ? rn : r1 * std::pow(rn / r1, double(k) / (n - 1));
    // Moduli geometric from H_max over the hardening surfaces; H_n = 0 with a failure surface.
    const double h_max = v[P::modulus_max], h_min = v[P::modulus_min];
    const int hardening = spec.failure_surface ? n - 1 : n;
    for (int k = 0; k < hardening; ++k)
      m.surfaces[k].modulus =
          hardening == 1 ? h_max : h_max * std::pow(h_min / h_max, double(k) / (hardening - 1));
    if (spec.failure_surface) m.surfaces[n - 1].modulus = 0.0;
    // Pin the end points exactly (pow may round them).
    if (n > 1) m.surfaces[0].radius = r1;
    m.surfaces[n - 1].radius = rn;
  }
  m.dilatancy.rate = v[P::dilatancy_rate];
  m.dilatancy.stress_ratio = v[P::dilatancy_ratio];
  m.viscosity = v[P::viscosity];
  m.densification.hardening = v[P::densification_hardening];
  const std::string where = spec.source.empty() ? "fitted model" : spec.source;
  plasticity::validate(m, where);
  // ζ_j = recall · h_j / (R_n − R_j): element j saturates (|α_j| = 1/(ζ_j c_j)) exactly
  // when the stress reaches R_n at recall = 1. The outermost element has no recall (a
  // failure surface cannot have any; without one there is no R_n − R_n scale).
  const double recall = v[P::recall];
  if (recall != 0.0) {
    const std::vector<double> c = plasticity::element_compliances(m);
    for (int j = 0; j < n - 1; ++j)
      m.surfaces[j].recall = recall / (c[j] * (rn - m.surfaces[j].radius));
    plasticity::validate(m, where);
  }
  // Fading acts on the recall just set, so it is checked once the recall is there.
  if (v[P::recall_fading_strain] != 0.0 || v[P::recall_fading_floor] != 0.0) {
    m.recall_fading.strain = v[P::recall_fading_strain];
    m.recall_fading.floor = v[P::recall_fading_floor];
    plasticity::validate(m, where);
  }
  // The threshold acts on the recall too; without recall it has nothing to act on, and the
  // model is the same whatever θ is (identifiability then says so).
  if (recall != 0.0 && n >= 2 && v[P::recall_threshold] != 0.0) {
    m.recall_threshold.fraction = v[P::recall_threshold];
    m.recall_threshold.memory = v[P::threshold_memory];
    m.recall_threshold.initial = v[P::threshold_memory] != 0.0 ? v[P::threshold_initial] : 0.0;
    plasticity::validate(m, where);
  }
  return m;
}

}  // namespace shakedown::calibration
