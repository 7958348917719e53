/// @file
/// Cycles per second of the nested-surface model on the DEM biaxial path, 10 surfaces
/// (examples/model_10_surfaces.toml, recall on), 200 cycles per run, cycles table only
/// (samples_per_cycle 0: what calibration runs), for each integrator:
///   exact; CVODE BDF and Adams at rtol 1e-6 and 1e-8 (names `_rtol_1e6`, `_rtol_1e8`);
///   CVODE BDF viscoplastic with a relaxation time of 1e-4 of the period.
/// Counters: `cycles_per_second`; the time per iteration is the 200-cycle run time.
///
/// Sample runs:
///   bench_model_cycles
///   bench_model_cycles --benchmark_filter=exact --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <string>

#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"

namespace {

using namespace shakedown::plasticity;

constexpr int kCycles = 200;

const ModelParameters& model() {
  static const ModelParameters m =
      load_model(std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/model_10_surfaces.toml");
  return m;
}

void run(benchmark::State& state, Integrator integrator, double rtol, double relaxation) {
  ModelParameters m = model();
  const LoadPath path = cyclic_biaxial_path(6e-4, 0.1, 1000.0, kCycles);
  if (relaxation > 0) m.viscosity = relaxation * path.period / element_compliances(m).front();
  IntegrationOptions o;
  o.integrator = integrator;
  if (rtol > 0) {  // the exact integrator has no tolerance
    o.relative_tolerance = rtol;
    o.absolute_tolerance = rtol * 1e-4;
  }
  o.samples_per_cycle = 0;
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

BENCHMARK_MAIN();
