#pragma once
/// @file
/// Running the model along a path. Three integrators:
///   exact        event-driven, rate independent: closed form between events; where p
///                matters (pressure-dependent moduli, dilatancy, the ratio form with p
///                varying) quadrature along straight (p, q) pieces, and with densification
///                or recall fading collocation in ε_c and κ along them (exact_supports says
///                where); the reference for the others. Throws Error naming the unsupported
///                feature otherwise.
///   cvode_bdf    SUNDIALS CVODE, BDF + Newton + dense direct solver; root-finding locates
///                surface engagement and unloading and the solver is re-initialised at each
///                event. Rate-independent and viscoplastic. Jacobian: analytic for the
///                viscoplastic form (the stiff one); in the rate-independent form it is
///                exactly 0 under stress control (the rates do not depend on the state) and
///                by differences in the strain-controlled p, q columns otherwise.
///   cvode_adams  the same with Adams–Moulton (non-stiff) and fixed-point iteration.
/// Collapse and solver failure end the run with the status set and the tables holding
/// every cycle completed before it (never NaN in a state column; resilient_modulus and
/// Lambda are NaN where undefined, as in dem/); input errors throw Error.

#include <atomic>
#include <string>

#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

namespace shakedown::plasticity {

enum class Integrator { exact, cvode_bdf, cvode_adams };

/// "exact", "cvode-bdf", "cvode-adams"; parse_integrator throws Error listing them.
std::string to_string(Integrator integrator);
Integrator parse_integrator(const std::string& name);

struct IntegrationOptions {
  Integrator integrator = Integrator::cvode_bdf;
  double relative_tolerance = 1e-8;   ///< CVODE rtol
  double absolute_tolerance = 1e-12;  ///< CVODE atol on strains (scaled for other states)
  long max_steps = 500000;            ///< CVODE steps per output interval before giving up
  int samples_per_cycle = 100;        ///< history rows per cycle; 0 = cycles table only
  double collapse_strain = 0.5;       ///< |γ| or |ε_v| beyond this ends the run as collapse
  const std::atomic<bool>* interrupt = nullptr;  ///< checked at every stop time
};

/// Runs `model` (validated) along `path` from the virgin state: every α = 0, strains 0 at
/// q = 0 and p = p(0) (a strain-controlled p starts at elasticity.reference_pressure, a
/// strain-controlled q at 0). Elastic strains are measured from there: ε_v = ∫dp/K from
/// p(0), γ^e = ∫dq/G from 0. A stress-controlled path that starts at q ≠ 0 is loaded there
/// at t = 0 by the exact integrator; the CVODE integrators refuse it (Error).
Response simulate(const ModelParameters& model, const LoadPath& path,
                  const IntegrationOptions& options = {});

/// The individual integrators (simulate dispatches on options.integrator).
Response simulate_exact(const ModelParameters& model, const LoadPath& path,
                        const IntegrationOptions& options);
Response simulate_cvode(const ModelParameters& model, const LoadPath& path,
                        const IntegrationOptions& options);

/// Whether simulate_exact supports this model and path; if not, `why` says which
/// feature is outside its closed forms.
bool exact_supports(const ModelParameters& model, const LoadPath& path, std::string* why);

}  // namespace shakedown::plasticity
