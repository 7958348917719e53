// The parametrisation (calibration/fit.hpp, "Parametrisation"): the model a parameter
// vector describes, and the optimiser's coordinates, the unit cube of the fitted parameters.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

#include "calibration/backbone.hpp"
#include "calibration/fit_misfit.hpp"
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
  require(spec.parameters.size() == kParameterNames.size(),
          fmt::format("{}: the fit needs all {} parameters", spec.source, kParameterNames.size()));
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
  require(values.size() == kParameterNames.size(),
          fmt::format("{} values for {} parameters", values.size(), kParameterNames.size()));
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
  require(values.size() == kParameterNames.size(),
          fmt::format("model_from_parameters needs {} values ({}), got {}", kParameterNames.size(),
                      fmt::join(kParameterNames, ", "), values.size()));
  enum {
    G,
    K,
    R1,
    Rn,
    Hmax,
    Hmin,
    recall,
    d0,
    Md,
    viscosity,
    kappa0,
    floor_r,
    hardening_h,
    reference_strain,
    ro_alpha,
    ro_exponent
  };
  const int n = spec.surfaces;
  require(n >= 1 && n <= 1000,
          fmt::format("{}: fit.surfaces = {} must be in [1, 50]", spec.source, n));
  plasticity::ModelParameters m;
  m.name = "fitted";
  m.form = spec.form;
  m.elasticity.shear_modulus = values[G];
  m.elasticity.bulk_modulus = values[K];
  m.surfaces.resize(n);
  if (spec.backbone != Backbone::geometric) {
    require(spec.form == plasticity::SurfaceForm::stress,
            fmt::format("{}: fit.backbone = \"{}\" needs form = \"stress\"", spec.source,
                        to_string(spec.backbone)));
    BackboneCurve curve;
    curve.kind = spec.backbone;
    curve.shear_modulus = values[G];
    curve.failure_stress = values[Rn];
    curve.reference_strain = values[reference_strain];
    curve.alpha = values[ro_alpha];
    curve.exponent = values[ro_exponent];
    check_backbone(curve, spec.source.empty() ? "fitted model" : spec.source);
    const BackboneSurfaces b = backbone_surfaces(curve, values[R1], n, spec.failure_surface);
    for (int k = 0; k < n; ++k) {
      m.surfaces[k].radius = b.radius[k];
      m.surfaces[k].modulus = b.modulus[k];
    }
  } else {
    // Radii geometric from R_1 to R_n (one surface: R_n).
    for (int k = 0; k < n; ++k)
      m.surfaces[k].radius =
          n == 1 ? values[Rn] : values[R1] * std::pow(values[Rn] / values[R1], double(k) / (n - 1));
    // Moduli geometric from H_max over the hardening surfaces; H_n = 0 with a failure surface.
    const int hardening = spec.failure_surface ? n - 1 : n;
    for (int k = 0; k < hardening; ++k)
      m.surfaces[k].modulus = hardening == 1 ? values[Hmax]
                                             : values[Hmax] * std::pow(values[Hmin] / values[Hmax],
                                                                       double(k) / (hardening - 1));
    if (spec.failure_surface) m.surfaces[n - 1].modulus = 0.0;
    // Pin the end points exactly (pow may round them).
    if (n > 1) m.surfaces[0].radius = values[R1];
    m.surfaces[n - 1].radius = values[Rn];
  }
  m.dilatancy.rate = values[d0];
  m.dilatancy.stress_ratio = values[Md];
  m.viscosity = values[viscosity];
  m.densification.hardening = values[hardening_h];
  plasticity::validate(m, spec.source.empty() ? "fitted model" : spec.source);
  // ζ_j = recall · h_j / (R_n − R_j): element j saturates (|α_j| = 1/(ζ_j c_j)) exactly
  // when the stress reaches R_n at recall = 1. The outermost element has no recall (a
  // failure surface cannot have any; without one there is no R_n − R_n scale).
  if (values[recall] != 0.0) {
    const std::vector<double> c = plasticity::element_compliances(m);
    for (int j = 0; j < n - 1; ++j)
      m.surfaces[j].recall = values[recall] / (c[j] * (values[Rn] - m.surfaces[j].radius));
    plasticity::validate(m, spec.source.empty() ? "fitted model" : spec.source);
  }
  // Fading acts on the recall just set, so it is checked once the recall is there.
  if (values[kappa0] != 0.0 || values[floor_r] != 0.0) {
    m.recall_fading.strain = values[kappa0];
    m.recall_fading.floor = values[floor_r];
    plasticity::validate(m, spec.source.empty() ? "fitted model" : spec.source);
  }
  return m;
}

}  // namespace shakedown::calibration
