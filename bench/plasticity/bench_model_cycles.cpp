/// @file
/// Cycles per second of the nested-surface model on the DEM biaxial path, 10 surfaces
/// (examples/model_10_surfaces.toml, recall on), 200 cycles per run, cycles table only
/// (samples_per_cycle 0: what calibration runs), for each integrator:
///   exact; CVODE BDF and Adams at rtol 1e-6 and 1e-8 (names `_rtol_1e6`, `_rtol_1e8`);
///   CVODE BDF viscoplastic with a relaxation time of 1e-4 of the period.
/// and for each optional term of the model (docs/plasticity.md), the same run with the term
/// switched on (`term_<term>/<integrator>`):
///   pressure     elasticity.exponent = 0.5, p_ref = P0          (exact: quadrature mode)
///   dilatancy    dilatancy.rate = 0.5, stress_ratio = 0.04      (exact: quadrature mode)
///   ratio        the stress_ratio form, radii and moduli / P0   (exact: quadrature mode)
///   all          the three together                             (exact: quadrature mode)
///   threshold    recall_threshold.fraction = 0.5               (exact: closed form)
///   memory       the threshold with memory 0.3 from 0            (exact: closed form)
///   fading       recall_fading.strain = 1e-3, floor = 0.1       (exact: collocation in κ)
///   fading_memory  fading and the threshold with memory          (exact: collocation in κ)
///   densify      dilatancy.rate = 0.5, stress_ratio = 1 + densification.hardening = 2
///                (exact: collocation in ε_c)
/// Counters: `cycles_per_second`, `steps`, `evaluations` (CVODE's right sides; the exact
/// integrator's collocation sweeps and Newton steps), and for the terms `err_gamma` and `err_loop`:
/// the relative error of γ_200 and of the last loop dissipation against the reference (the exact
/// integrator where it is closed form or quadrature, else CVODE BDF at rtol 1e-12, which is
/// also the reference of the collocation in κ and in ε_c): the error-against-run-time table of
/// the terms.
///
/// Sample runs:
///   bench_model_cycles
///   bench_model_cycles --benchmark_filter=exact --benchmark_repetitions=5
///   bench_model_cycles --benchmark_filter=term_
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <string>

#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"

namespace {

using namespace shakedown::plasticity;

constexpr int kCycles = 200;
constexpr double kP0 = 6e-4;

const ModelParameters& model() {
  static const ModelParameters m =
      load_model(std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/model_10_surfaces.toml");
  return m;
}

const LoadPath& dem_path() {
  static const LoadPath path = cyclic_biaxial_path(kP0, 0.1, 1000.0, kCycles);
  return path;
}

IntegrationOptions options(Integrator integrator, double rtol) {
  IntegrationOptions o;
  o.integrator = integrator;
  if (rtol > 0) {  // the exact integrator has no tolerance
    o.relative_tolerance = rtol;
    o.absolute_tolerance = rtol * 1e-4;
  }
  o.samples_per_cycle = 0;
  return o;
}

void run(benchmark::State& state, Integrator integrator, double rtol, double relaxation) {
  ModelParameters m = model();
  const LoadPath& path = dem_path();
  if (relaxation > 0) m.viscosity = relaxation * path.period / element_compliances(m).front();
  const IntegrationOptions o = options(integrator, rtol);
  long steps = 0;
  for (auto _ : state) {
    const Response r = simulate(m, path, o);
    if (!r.complete()) {
      state.SkipWithError(r.message.c_str());
      return;
    }
    steps = r.steps;
    benchmark::DoNotOptimize(r.final_state.gamma);
  }
  state.counters["cycles_per_second"] =
      benchmark::Counter(static_cast<double>(kCycles) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
  state.counters["steps"] = static_cast<double>(steps);
}

/// The example model with one optional term on (see the file comment).
ModelParameters with_term(const std::string& term) {
  ModelParameters m = model();
  auto pressure = [&] {
    m.elasticity.exponent = 0.5;
    m.elasticity.reference_pressure = kP0;
  };
  // η = q/p ≤ 0.048 on this path: compaction below M_d = 0.04, dilation above.
  auto dilatancy = [&] { m.dilatancy = {0.5, 0.04}; };
  auto ratio = [&] {
    m.form = SurfaceForm::stress_ratio;
    for (Surface& s : m.surfaces) {
      s.radius /= kP0;
      s.modulus /= kP0;
      s.recall *= kP0;  // ζ c is dimensionless and stays as it was
    }
  };
  if (term == "pressure") pressure();
  if (term == "dilatancy") dilatancy();
  if (term == "ratio") ratio();
  if (term == "all") {
    pressure();
    dilatancy();
    ratio();
  }
  if (term == "threshold") m.recall_threshold = {0.5, 0.0, 0.0};
  if (term == "memory") m.recall_threshold = {0.5, 0.3, 0.0};
  if (term == "fading") m.recall_fading = {1e-3, 0.1};
  if (term == "fading_memory") {
    m.recall_fading = {1e-3, 0.1};
    m.recall_threshold = {0.5, 0.3, 0.0};
  }
  if (term == "densify") {
    m.dilatancy = {0.5, 1.0};         // compaction everywhere on this path
    m.densification.hardening = 2.0;  // radii +~10 % over the 200 cycles
  }
  validate(m, "bench " + term);
  return m;
}

/// The reference run of a term: exact where it applies in closed form or by quadrature, else
/// (and for the exact integrator's collocation) CVODE BDF at rtol 1e-12.
const Response& reference(const std::string& term) {
  static std::map<std::string, Response> cache;
  auto it = cache.find(term);
  if (it != cache.end()) return it->second;
  const ModelParameters m = with_term(term);
  const bool exact =
      exact_supports(m, dem_path(), nullptr) && !m.recall_fading.on() && !m.densification.on();
  Response r =
      simulate(m, dem_path(),
               exact ? options(Integrator::exact, 0.0) : options(Integrator::cvode_bdf, 1e-12));
  return cache.emplace(term, std::move(r)).first->second;
}

void run_term(benchmark::State& state, std::string term, Integrator integrator, double rtol) {
  const ModelParameters m = with_term(term);
  const IntegrationOptions o = options(integrator, rtol);
  if (integrator == Integrator::exact && !exact_supports(m, dem_path(), nullptr)) {
    state.SkipWithError("the exact integrator does not support this term");
    return;
  }
  const Response& ref = reference(term);
  if (!ref.complete()) {
    state.SkipWithError(("reference: " + ref.message).c_str());
    return;
  }
  Response r;
  for (auto _ : state) {
    r = simulate(m, dem_path(), o);
    if (!r.complete()) {
      state.SkipWithError(r.message.c_str());
      return;
    }
    benchmark::DoNotOptimize(r.final_state.gamma);
  }
  auto last = [](const Response& x, const char* name) { return x.cycles.values(name).back(); };
  auto error = [&](const char* name) {
    return std::abs(last(r, name) - last(ref, name)) / std::abs(last(ref, name));
  };
  state.counters["cycles_per_second"] =
      benchmark::Counter(static_cast<double>(kCycles) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
  state.counters["steps"] = static_cast<double>(r.steps);
  state.counters["evaluations"] = static_cast<double>(r.rhs_evaluations);
  state.counters["err_gamma"] = error("gamma");
  state.counters["err_loop"] = error("loop_dissipation");
}

}  // namespace

BENCHMARK_CAPTURE(run, exact, Integrator::exact, 0.0, 0.0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, bdf_rtol_1e6, Integrator::cvode_bdf, 1e-6, 0.0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, bdf_rtol_1e8, Integrator::cvode_bdf, 1e-8, 0.0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, adams_rtol_1e6, Integrator::cvode_adams, 1e-6, 0.0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, adams_rtol_1e8, Integrator::cvode_adams, 1e-8, 0.0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, bdf_viscoplastic_tau_1e4, Integrator::cvode_bdf, 1e-8, 1e-4)
    ->Unit(benchmark::kMillisecond);

#define SHAKEDOWN_TERM_CVODE(term)                                                                \
  BENCHMARK_CAPTURE(run_term, term_##term##_adams_rtol_1e6, #term, Integrator::cvode_adams, 1e-6) \
      ->Unit(benchmark::kMillisecond);                                                            \
  BENCHMARK_CAPTURE(run_term, term_##term##_adams_rtol_1e8, #term, Integrator::cvode_adams, 1e-8) \
      ->Unit(benchmark::kMillisecond);                                                            \
  BENCHMARK_CAPTURE(run_term, term_##term##_bdf_rtol_1e8, #term, Integrator::cvode_bdf, 1e-8)     \
      ->Unit(benchmark::kMillisecond);
#define SHAKEDOWN_TERM_EXACT(term)                                                \
  BENCHMARK_CAPTURE(run_term, term_##term##_exact, #term, Integrator::exact, 0.0) \
      ->Unit(benchmark::kMillisecond);

SHAKEDOWN_TERM_EXACT(pressure)
SHAKEDOWN_TERM_CVODE(pressure)
SHAKEDOWN_TERM_EXACT(dilatancy)
SHAKEDOWN_TERM_CVODE(dilatancy)
SHAKEDOWN_TERM_EXACT(ratio)
SHAKEDOWN_TERM_CVODE(ratio)
SHAKEDOWN_TERM_EXACT(all)
SHAKEDOWN_TERM_CVODE(all)
SHAKEDOWN_TERM_EXACT(threshold)
SHAKEDOWN_TERM_CVODE(threshold)
SHAKEDOWN_TERM_EXACT(memory)
SHAKEDOWN_TERM_CVODE(memory)
SHAKEDOWN_TERM_EXACT(fading)
SHAKEDOWN_TERM_CVODE(fading)
SHAKEDOWN_TERM_EXACT(fading_memory)
SHAKEDOWN_TERM_CVODE(fading_memory)
SHAKEDOWN_TERM_EXACT(densify)
SHAKEDOWN_TERM_CVODE(densify)

BENCHMARK_MAIN();
