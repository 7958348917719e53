#pragma once
/// @file
/// The fit's parameters, defined once: their names, units, meaning, default scale, physical
/// range, what an omitted table means, and which backbone uses them. The fit file's parser,
/// the optimiser's coordinates, the model builder (model_from_parameters) and the report all
/// read this table; the parameter vector is indexed by `Parameter`.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/toml_input.hpp"
#include "plasticity/model.hpp"

namespace shakedown::calibration {

/// How the surfaces' radii and moduli are generated (calibration/fit.hpp, "Parametrisation").
enum class Backbone { geometric, hyperbolic, ramberg_osgood };
/// "geometric", "hyperbolic", "ramberg_osgood".
std::string to_string(Backbone backbone);

/// The parameters, in the order of the parameter vector (parameter_names()).
enum class Parameter : int {
  shear_modulus,
  bulk_modulus,
  radius_min,
  radius_max,
  modulus_max,
  modulus_min,
  recall,
  dilatancy_rate,
  dilatancy_ratio,
  viscosity,
  recall_fading_strain,
  recall_fading_floor,
  densification_hardening,
  reference_strain,
  ro_alpha,
  ro_exponent,
  recall_threshold,
  threshold_memory,
  threshold_initial,
};
inline constexpr int kParameterCount = static_cast<int>(Parameter::threshold_initial) + 1;

/// The physical range of a parameter's value and bounds.
enum class ParameterRange {
  positive,      ///< > 0 (in the stress_ratio form, radii also < 1)
  non_negative,  ///< ≥ 0
  unit,          ///< [0, 1]
  unit_open,     ///< [0, 1)
  above_one,     ///< > 1
};

/// One parameter of the parametrisation.
struct ParameterDescriptor {
  Parameter id;
  const char* name;     ///< the fit file's [parameters.<name>]
  const char* unit;     ///< "stress", "1", "stress·time"
  const char* meaning;  ///< one line, for the reference and the report
  bool log_by_default;  ///< scale = "log" unless the file says otherwise
  ParameterRange range;
  /// The value when the fit file has no [parameters.<name>] table; nullopt: the table is
  /// required (for the backbone's own parameters: by that backbone).
  std::optional<double> omitted;
  /// Only this backbone uses it (required there, refused by the others); nullopt: every one.
  std::optional<Backbone> backbone;

  /// The range as the input layer states it ("> 0", "0 … 1"), for `form`.
  [[nodiscard]] input::Bounds bounds(plasticity::SurfaceForm form) const;
};

/// The table, indexed by Parameter.
const std::array<ParameterDescriptor, kParameterCount>& parameter_table();
inline const ParameterDescriptor& descriptor(Parameter p) {
  return parameter_table()[static_cast<int>(p)];
}
/// The parameter called `name`, or nullopt.
std::optional<Parameter> find_parameter(std::string_view name);

/// The names, in the order of the parameter vector (the table's).
const std::vector<std::string>& parameter_names();

/// A parameter vector (all parameters, physical values) read by Parameter.
class ParameterValues {
 public:
  explicit ParameterValues(const std::vector<double>& values) : values_(&values) {}
  [[nodiscard]] double operator[](Parameter p) const {
    return (*values_)[static_cast<std::size_t>(p)];
  }

 private:
  const std::vector<double>* values_;
};

}  // namespace shakedown::calibration
