#include "plasticity/accuracy.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/error.hpp"

namespace shakedown::plasticity {

namespace {

struct Timed {
  Response response;
  double seconds = 0;
};

Timed timed_run(const ModelParameters& model, const LoadPath& path,
                const IntegrationOptions& options, double min_seconds) {
  Timed out;
  int runs = 0;
  const auto start = std::chrono::steady_clock::now();
  double elapsed = 0;
  do {
    out.response = simulate(model, path, options);
    ++runs;
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  } while (elapsed < min_seconds && runs < 1000);
  out.seconds = elapsed / runs;
  return out;
}

double last(const Table& cycles, const char* column) {
  const auto& v = cycles.values(column);
  return v.empty() ? NAN : v.back();
}

}  // namespace

AccuracyStudy run_accuracy_study(const ModelParameters& model_in, const LoadPath& path,
                                 const AccuracyOptions& options) {
  ModelParameters model = model_in;
  model.viscosity = 0.0;
  std::string why;
  if (!exact_supports(model, path, &why))
    throw Error("model accuracy needs the exact integrator as the reference, but " + why);
  AccuracyStudy study;
  study.cycles = path.cycles;
  IntegrationOptions base;
  base.samples_per_cycle = 0;
  base.integrator = Integrator::exact;
  const Timed ref = timed_run(model, path, base, options.min_timing_seconds);
  if (!ref.response.complete())
    throw Error("model accuracy: the exact reference run did not complete: " +
                ref.response.message + " (choose a smaller amplitude)");
  study.reference_gamma = last(ref.response.cycles, "gamma");
  study.reference_dissipation = last(ref.response.cycles, "loop_dissipation");
  study.reference_seconds = ref.seconds;
  const double gamma_scale =
      std::max(std::abs(study.reference_gamma), last(ref.response.cycles, "resilient_strain"));

  auto record = [&](const std::string& name, const std::string& formulation, double rtol,
                    double viscosity, double fraction, const Timed& t) {
    AccuracyCase c;
    c.integrator = name;
    c.formulation = formulation;
    c.relative_tolerance = rtol;
    c.viscosity = viscosity;
    c.relaxation_fraction = fraction;
    c.seconds = t.seconds;
    c.steps = t.response.steps;
    c.rhs_evaluations = t.response.rhs_evaluations;
    c.status = t.response.message;
    if (t.response.complete()) {
      c.gamma_error =
          std::abs(last(t.response.cycles, "gamma") - study.reference_gamma) / gamma_scale;
      c.dissipation_error =
          std::abs(last(t.response.cycles, "loop_dissipation") - study.reference_dissipation) /
          std::abs(study.reference_dissipation);
    } else {
      c.gamma_error = c.dissipation_error = NAN;
    }
    study.cases.push_back(c);
  };
  record("exact", "rate-independent", 0, 0, 0, ref);

  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    for (double rtol : options.tolerances) {
      IntegrationOptions o = base;
      o.integrator = integrator;
      o.relative_tolerance = rtol;
      o.absolute_tolerance = std::max(1e-14, rtol * 1e-4);
      record(to_string(integrator), "rate-independent", rtol, 0, 0,
             timed_run(model, path, o, options.min_timing_seconds));
    }
  }
  const double c1 = element_compliances(model).front();
  for (double fraction : options.relaxation_fractions) {
    ModelParameters vp = model;
    vp.viscosity = std::isfinite(c1) && c1 > 0 ? fraction * path.period / c1
                                               : fraction * path.period * model.surfaces[0].radius;
    for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
      IntegrationOptions o = base;
      o.integrator = integrator;
      o.relative_tolerance = options.viscoplastic_tolerance;
      o.absolute_tolerance = std::max(1e-14, options.viscoplastic_tolerance * 1e-4);
      record(to_string(integrator), "viscoplastic", o.relative_tolerance, vp.viscosity, fraction,
             timed_run(vp, path, o, options.min_timing_seconds));
    }
  }

  // The fastest CVODE setting whose errors are both within 1e-6.
  const AccuracyCase* best = nullptr;
  for (const AccuracyCase& c : study.cases) {
    if (c.integrator == "exact" || c.formulation != "rate-independent") continue;
    if (!(c.gamma_error <= 1e-6 && c.dissipation_error <= 1e-6)) continue;
    if (!best || c.seconds < best->seconds) best = &c;
  }
  if (best)
    study.recommendation = fmt::format(
        "fastest CVODE setting within 1e-6 of the exact answer: {} at rtol {:g} ({:.3g} ms per "
        "run, errors {:.2g} / {:.2g}); the exact integrator takes {:.3g} ms and is the default "
        "where it applies",
        best->integrator, best->relative_tolerance, 1e3 * best->seconds, best->gamma_error,
        best->dissipation_error, 1e3 * study.reference_seconds);
  else
    study.recommendation = "no CVODE setting reached 1e-6 of the exact answer";
  return study;
}

void write_accuracy_csv(const std::string& path, const AccuracyStudy& s) {
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial);
    if (!out) throw Error("cannot write " + partial);
    out << "integrator,formulation,relative_tolerance,viscosity,relaxation_time_over_period,"
           "gamma_error,dissipation_error,seconds_per_run,steps,rhs_evaluations,status\n";
    for (const AccuracyCase& c : s.cases) {
      std::string status = c.status;
      std::replace(status.begin(), status.end(), ',', ';');
      out << fmt::format("{},{},{:.3g},{:.6g},{:.3g},{:.6g},{:.6g},{:.6g},{},{},{}\n", c.integrator,
                         c.formulation, c.relative_tolerance, c.viscosity, c.relaxation_fraction,
                         c.gamma_error, c.dissipation_error, c.seconds, c.steps, c.rhs_evaluations,
                         status);
    }
    if (!out) throw Error("write error on " + partial);
  }
  std::filesystem::rename(partial, path);
}

}  // namespace shakedown::plasticity
