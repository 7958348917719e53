#include "dem/protocols/converge.hpp"

#include <algorithm>
#include <cmath>

#include "common/cycle_measures.hpp"
#include "common/error.hpp"
#include "common/parallel.hpp"

namespace shakedown::dem {

namespace {

/// NaN (never within a tolerance) when either value is not a number.
double relative_change(double now, double before, double floor) {
  if (!std::isfinite(now) || !std::isfinite(before)) return NAN;
  const double scale = std::max({std::abs(now), std::abs(before), floor});
  return scale > 0.0 ? std::abs(now - before) / scale : 0.0;
}

/// Runs the scenes in parallel, `jobs` at a time, each with one thread.
std::vector<RunResult> run_all(const std::vector<Scene>& scenes, const Packing& packing,
                               const ConvergenceOptions& o) {
  std::vector<RunResult> results(scenes.size());
  parallel_for(scenes.size(), o.jobs, [&](std::size_t k) {
    System system = system_from_packing(scenes[k], packing);
    RunOptions run_options;
    run_options.interrupt = o.interrupt;
    if (o.progress) {
      const double period = scenes[k].loading.period;
      run_options.progress = [&o, period](const CycleProgress& p) { o.progress(period, p); };
    }
    results[k] = run_cyclic_test(system, scenes[k], run_options);
    results[k].preparation = packing.report;
  });
  return results;
}

}  // namespace

void measures_after_cycles(const RunResult& run, double* gamma, double* lambda, double* resilient) {
  const Table& c = run.cycles;
  const std::size_t n = c.rows();
  if (n == 0) {
    *gamma = *lambda = *resilient = NAN;
    return;
  }
  const std::size_t last = std::max<std::size_t>(1, n / 3);
  const auto tail = [&](const char* name) {
    const auto& v = c.values(name);
    return median_of_finite(
        std::vector<double>(v.end() - static_cast<std::ptrdiff_t>(last), v.end()));
  };
  *gamma = c.values("gamma").back();
  *lambda = tail("Lambda");
  *resilient = tail("resilient_strain");
}

ConvergenceStudy run_convergence(const Scene& scene, const Packing& packing,
                                 const ConvergenceOptions& o) {
  require(o.cycles >= 1, "dem converge: --cycles must be at least 1");
  require(std::isfinite(o.amplitude) && o.amplitude > 0.0 && o.amplitude <= 100.0,
          "dem converge: --amplitude must be in (0, 100] (a zero load has no loop to converge)");
  require(o.tolerance > 0.0 && o.tolerance < 1.0, "dem converge: --tolerance must be in (0, 1)");
  require(o.max_doublings >= 1 && o.max_doublings <= 20,
          "dem converge: --max-doublings must be in 1 … 20");
  ConvergenceStudy study;
  auto scene_at = [&](double period, double factor) {
    Scene s = scene;
    s.loading.amplitude = o.amplitude;
    s.loading.cycles = o.cycles;
    s.loading.period = period;
    s.integration.time_step_factor = factor;
    s.integration.threads = 1;
    validate(s);
    return s;
  };
  auto add_row = [&](const Scene& s, RunResult result, const ConvergenceRow* before) {
    ConvergenceRow row;
    row.period = s.loading.period;
    row.time_step_factor = s.integration.time_step_factor;
    measures_after_cycles(result, &row.gamma, &row.lambda, &row.resilient);
    if (before) {
      row.change_gamma = relative_change(row.gamma, before->gamma, row.resilient);
      row.change_lambda = relative_change(row.lambda, before->lambda, o.lambda_floor);
      row.change_resilient = relative_change(row.resilient, before->resilient, 0.0);
      row.converged = row.change_gamma <= o.tolerance && row.change_lambda <= o.tolerance &&
                      row.change_resilient <= o.tolerance &&
                      result.cycles_done == before->result.cycles_done;
    }
    if (o.on_run) o.on_run(s, result);
    row.result = std::move(result);
    study.rows.push_back(std::move(row));
  };
  auto stopped = [&] { return o.interrupt && o.interrupt->load(); };

  // Periods in batches of `jobs`, stopping at the first converged pair.
  const double factor = scene.integration.time_step_factor;
  int doubling = 0;
  std::size_t converged_row = 0;
  while (doubling <= o.max_doublings && std::isnan(study.quasi_static_period) && !stopped()) {
    std::vector<Scene> batch;
    for (int j = 0; j < std::max(1, o.jobs) && doubling <= o.max_doublings; ++j, ++doubling)
      batch.push_back(scene_at(scene.loading.period * std::ldexp(1.0, doubling), factor));
    std::vector<RunResult> results = run_all(batch, packing, o);
    for (std::size_t k = 0; k < batch.size(); ++k) {
      const ConvergenceRow* before = study.rows.empty() ? nullptr : &study.rows.back();
      add_row(batch[k], std::move(results[k]), before);
      if (!study.rows.back().converged) continue;
      const ConvergenceRow& half = study.rows[study.rows.size() - 2];
      if (std::isnan(study.converged_period)) {
        converged_row = study.rows.size() - 2;
        study.converged_period = half.period;
      }
      if (std::isnan(study.quasi_static_period) && half.result.quasi_static.quasi_static)
        study.quasi_static_period = half.period;
    }
    // A numerical failure at a short period is a result (that period is not converged);
    // only Ctrl-C ends the study.
    if (stopped()) {
      study.interrupted = true;
      return study;
    }
  }
  // Time-step factors at the converged period (else at the longest period run).
  if (!o.time_step_factors.empty() && !stopped()) {
    const std::size_t base =
        std::isnan(study.converged_period) ? study.rows.size() - 1 : converged_row;
    const double period = study.rows[base].period;
    std::vector<Scene> batch;
    for (double f : o.time_step_factors) batch.push_back(scene_at(period, f));
    std::vector<RunResult> results = run_all(batch, packing, o);
    // Each against the reference run (add_row reads it before it appends the new row).
    for (std::size_t k = 0; k < batch.size(); ++k)
      add_row(batch[k], std::move(results[k]), &study.rows[base]);
  }
  return study;
}

Table ConvergenceStudy::table(const std::string& time_unit) const {
  Table t("convergence", "the same amplitude from one packing at doubling loading periods");
  t.add_column("period", time_unit, "loading period t0 of the run");
  t.add_column("time_step_factor", "1", "dt / shortest contact period");
  t.add_column("cycles_done", "1", "cycles completed");
  t.add_column("gamma_K", "1", "permanent deviatoric strain after the last cycle");
  t.add_column("Lambda", "1", "median Lambda_N over the last third of the cycles");
  t.add_column("resilient_strain", "1", "median resilient strain over the last third");
  t.add_column("change_gamma", "1", "relative change of gamma_K against the run before");
  t.add_column("change_Lambda", "1", "relative change of Lambda against the run before");
  t.add_column("change_resilient", "1", "relative change of the resilient strain");
  t.add_column("converged", "1", "1 if all three changes are within the tolerance");
  t.add_column("quasi_static", "1", "1 if the run passes the quasi-static criterion");
  t.add_column("median_phase_lag", "1", "median |phase lag| of the run's cycles");
  t.add_column("median_inertial_number", "1", "median largest inertial number per cycle");
  t.add_column("wall_seconds", "s", "wall-clock time of the run");
  for (const ConvergenceRow& r : rows)
    t.append_row({r.period, r.time_step_factor, static_cast<double>(r.result.cycles_done), r.gamma,
                  r.lambda, r.resilient, r.change_gamma, r.change_lambda, r.change_resilient,
                  r.converged ? 1.0 : 0.0, r.result.quasi_static.quasi_static ? 1.0 : 0.0,
                  r.result.quasi_static.median_phase_lag,
                  r.result.quasi_static.median_inertial_number, r.result.wall_seconds});
  return t;
}

}  // namespace shakedown::dem
