#include "plasticity/integrate.hpp"

#include <fmt/format.h>

#include <chrono>

#include "common/error.hpp"

namespace shakedown::plasticity {

std::string to_string(Integrator integrator) {
  switch (integrator) {
    case Integrator::exact:
      return "exact";
    case Integrator::cvode_bdf:
      return "cvode-bdf";
    case Integrator::cvode_adams:
      return "cvode-adams";
  }
  return "unknown";
}

Integrator parse_integrator(const std::string& name) {
  if (name == "exact") return Integrator::exact;
  if (name == "cvode-bdf" || name == "bdf") return Integrator::cvode_bdf;
  if (name == "cvode-adams" || name == "adams") return Integrator::cvode_adams;
  throw Error(fmt::format("integrator \"{}\" is not one of exact, cvode-bdf, cvode-adams", name));
}

Response simulate(const ModelParameters& model, const LoadPath& path,
                  const IntegrationOptions& options) {
  validate(model);
  if (!(options.relative_tolerance > 0.0 && options.relative_tolerance < 1.0))
    throw Error(fmt::format("relative tolerance {} must be in (0, 1)", options.relative_tolerance));
  if (!(options.absolute_tolerance > 0.0))
    throw Error(fmt::format("absolute tolerance {} must be > 0", options.absolute_tolerance));
  if (!(options.collapse_strain > 0.0))
    throw Error(fmt::format("collapse strain {} must be > 0", options.collapse_strain));
  const auto start = std::chrono::steady_clock::now();
  Response r = options.integrator == Integrator::exact ? simulate_exact(model, path, options)
                                                       : simulate_cvode(model, path, options);
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (options.integrator != Integrator::exact) {
    r.relative_tolerance = options.relative_tolerance;
    r.absolute_tolerance = options.absolute_tolerance;
  }
  return r;
}

}  // namespace shakedown::plasticity
