#include "pipeline/model_side.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "calibration/regimes.hpp"

namespace shakedown::pipeline {

using namespace shakedown::calibration;

void add_model_side(const FitSpec& spec, const FitResult& fit, int samples, ReportInput& report,
                    const Console& console, Stopwatch& clock) {
  if (report.runs.empty()) return;
  double amin = report.runs.front().amplitude, amax = amin;
  int cycles = 0;
  for (const DemRun& r : report.runs) {
    amin = std::min(amin, r.amplitude);
    amax = std::max(amax, r.amplitude);
    cycles = std::max(cycles, r.cycles);
  }
  if (fit.status == FitStatus::failed || fit.parameters.empty()) {
    report.notes.push_back("The fit failed, so the model's limits were not computed.");
    return;
  }
  if (samples >= 0 && !console.interrupted()) {
    plasticity::LimitOptions lo;
    lo.relative_tolerance = 1e-3;
    lo.run.integration.interrupt = console.interrupt;
    lo.progress = [&console](const plasticity::LimitSample& s, int evaluations) {
      console.update(fmt::format("model limits: evaluation {}: amplitude {:.6g}: {}", evaluations,
                                 s.amplitude, plasticity::to_string(s.regime)));
    };
    console.tell(
        fmt::format("model limits at the best fit and over {} parameter samples", samples));
    report.model_limits =
        model_limits(spec, fit, report.runs.front().p0, report.runs.front().period, samples, lo);
    console.done();
    report.timings.emplace_back("model limits", clock.lap());
  }
  if (console.interrupted()) {
    report.notes.push_back("Interrupted: the model's limits were not computed.");
    return;
  }
  std::vector<double> grid;
  const double lo = std::max(amin / 3.0, 1e-8), hi = std::min(amax * 2.0, 100.0);
  const int points = 40;
  for (int k = 0; k < points; ++k)
    grid.push_back(lo * std::pow(hi / lo, static_cast<double>(k) / (points - 1)));
  const double p0 = report.runs.front().p0, period = report.runs.front().period;
  report.model_rates = refine_rule_onsets(
      fit.model, p0, period, std::max(cycles, 3),
      model_ratcheting_rates(fit.model, p0, period, std::max(cycles, 3), grid, spec.integration),
      spec.integration);
  report.timings.emplace_back("model rate curve", clock.lap());
}

}  // namespace shakedown::pipeline
