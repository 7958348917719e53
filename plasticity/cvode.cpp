// simulate_cvode: the nested-surface model (model.hpp) integrated with SUNDIALS CVODE —
// the input checks, then one formulation (cvode_formulation.hpp: rate independent or
// viscoplastic) run by the driver (cvode_driver.hpp).

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <memory>

#include "common/error.hpp"
#include "plasticity/detail/cvode_driver.hpp"
#include "plasticity/detail/cvode_formulation.hpp"
#include "plasticity/integrate.hpp"

namespace shakedown::plasticity {

Response simulate_cvode(const ModelParameters& model, const LoadPath& path,
                        const IntegrationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  validate(model);
  require(
      options.integrator == Integrator::cvode_bdf || options.integrator == Integrator::cvode_adams,
      "simulate_cvode: integrator must be cvode-bdf or cvode-adams");
  require(options.relative_tolerance > 0.0 && std::isfinite(options.relative_tolerance),
          "relative_tolerance must be positive and finite");
  require(options.absolute_tolerance > 0.0 && std::isfinite(options.absolute_tolerance),
          "absolute_tolerance must be positive and finite");
  require(options.max_steps > 0, "max_steps must be positive");
  require(options.collapse_strain > 0.0, "collapse_strain must be positive");
  // The model starts from its virgin state, x = 0 with every α = 0 and zero strain. The
  // exact integrator loads to a path start elsewhere in closed form; CVODE has no such
  // closed form, so it refuses a start away from it.
  if (path.q.control == Control::stress && path.q.value(0.0) != 0.0)
    throw Error(fmt::format(
        "the path starts at q = {:.6g}, but the model starts from its virgin state at q = 0: "
        "begin the path at q = 0 (add a first row to the table) or use the exact integrator, "
        "which loads to the starting stress at t = 0",
        path.q.value(0.0)));
  if (path.q.control == Control::strain && path.q.value(0.0) != 0.0)
    throw Error(
        fmt::format("the path starts at gamma = {:.6g}, but the model starts from its "
                    "virgin state at gamma = 0: begin the strain table at 0",
                    path.q.value(0.0)));
  if (path.p.control == Control::strain && path.p.value(0.0) != 0.0)
    throw Error(
        fmt::format("the path starts at eps_v = {:.6g}, but the model starts from its "
                    "virgin state at eps_v = 0: begin the strain table at 0",
                    path.p.value(0.0)));
  std::unique_ptr<cvode::Formulation> formulation;
  if (model.rate_independent())
    formulation = std::make_unique<cvode::RateIndependent>(model, path, options);
  else
    formulation = std::make_unique<cvode::Viscoplastic>(model, path, options);
  Response response = cvode::Driver(*formulation, model, path, options).run();
  response.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return response;
}

}  // namespace shakedown::plasticity
