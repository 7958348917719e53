// The misfit (calibration/fit.hpp, "Misfit"): the scales of a set of DEM runs, the model
// run along each run's path and the residuals of the compared measures.
#include "calibration/fit_misfit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "common/error.hpp"

namespace shakedown::calibration {

namespace detail {

double weight(const FitSpec& spec, int m) {
  switch (m) {
    case 0:
      return spec.weight_gamma;
    case 1:
      return spec.weight_dgamma_dN;
    case 2:
      return spec.weight_resilient_strain;
    case 3:
      return spec.weight_loop_dissipation;
    case 4:
      return spec.weight_eps_v;
    default:
      return spec.weight_loops;
  }
}

Prepared prepare(const FitSpec& spec, const std::vector<DemRun>& runs) {
  Prepared out;
  double largest[kMeasures] = {0, 0, 0, 0, 0, 0};
  for (const DemRun& run : runs) {
    PreparedRun p;
    p.run = &run;
    if (run.cycles > 0) {
      for (const char* name : kCycleColumn) {
        if (!run.cycle_table.has_column(name))
          throw Error(fmt::format("{}: /cycles has no column {}", run.file, name));
        p.dem.push_back(&run.cycle_table.values(name));
        if (static_cast<int>(p.dem.back()->size()) < run.cycles)
          throw Error(fmt::format("{}: /cycles has {} rows, /meta cycles_done = {}", run.file,
                                  p.dem.back()->size(), run.cycles));
      }
      // s_{m,r} = RMS over the compared cycles of the DEM values.
      for (int m = 0; m < kCycleMeasures; ++m) {
        double sum = 0.0;
        int count = 0;
        for (int N = spec.first_cycle; N <= run.cycles; ++N, ++count)
          sum += (*p.dem[m])[N - 1] * (*p.dem[m])[N - 1];
        p.scale[m] = count > 0 ? std::sqrt(sum / count) : 0.0;
      }
      p.scale[kLoops] = p.scale[2];  // loops are scaled by the resilient strain
      if (spec.weight_loops > 0.0 && spec.first_cycle <= run.cycles) {
        if (run.history.rows() == 0 || !run.history.has_column("t") ||
            !run.history.has_column("gamma"))
          throw Error(fmt::format("{}: misfit.weights.loops > 0 needs /history with t and gamma",
                                  run.file));
        const auto& t = run.history.values("t");
        p.samples = run.samples_per_cycle;
        if (p.samples <= 0) {  // infer: the rows within the first cycle
          p.samples = 0;
          for (double ti : t)
            if (ti > 0.0 && ti <= run.period * (1.0 + 1e-12)) ++p.samples;
        }
        for (std::size_t i = 0; i < t.size(); ++i) {
          const double cycle_position = t[i] / run.period;
          const int N = static_cast<int>(std::ceil(cycle_position - 1e-9));
          if (N < spec.first_cycle || N > run.cycles) continue;
          if ((N - spec.first_cycle) % spec.loop_every != 0) continue;
          p.loop_points.emplace_back(i, N);
        }
      }
    }
    for (int m = 0; m < kMeasures; ++m) largest[m] = std::max(largest[m], p.scale[m]);
    out.runs.push_back(std::move(p));
  }
  for (PreparedRun& p : out.runs)
    for (int m = 0; m < kMeasures; ++m)
      p.scale[m] = largest[m] > 0.0 ? std::max(p.scale[m], spec.floor_fraction * largest[m]) : 0.0;
  return out;
}

namespace {

/// Linear interpolation of `y(x)` at `x0` on sorted `x`, `hint` a moving start index.
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double x0,
                   std::size_t& hint) {
  if (x.empty()) return kNaN;
  if (hint >= x.size()) hint = 0;
  if (x[hint] > x0) hint = 0;
  while (hint + 1 < x.size() && x[hint + 1] <= x0) ++hint;
  if (hint + 1 >= x.size() || x[hint] == x0) return y[hint];
  const double w = (x0 - x[hint]) / (x[hint + 1] - x[hint]);
  return y[hint] + w * (y[hint + 1] - y[hint]);
}

plasticity::IntegrationOptions run_options(const FitSpec& spec,
                                           const plasticity::ModelParameters& model,
                                           const plasticity::LoadPath& path, int samples,
                                           const std::atomic<bool>* interrupt) {
  plasticity::IntegrationOptions o = spec.integration;
  if (spec.auto_integrator)
    o.integrator = plasticity::exact_supports(model, path, nullptr)
                       ? plasticity::Integrator::exact
                       : plasticity::Integrator::cvode_bdf;
  o.samples_per_cycle = samples;
  o.interrupt = interrupt;
  return o;
}

}  // namespace

Evaluation evaluate(const FitSpec& spec, const Prepared& prepared,
                    const plasticity::ModelParameters& model, bool fitted, bool keep_history,
                    const std::atomic<bool>* interrupt, std::vector<double>* residuals,
                    std::vector<RunComparison>* comparisons) {
  Evaluation result;
  double total = 0.0;
  long total_count = 0;
  if (residuals) residuals->clear();
  for (const PreparedRun& p : prepared.runs) {
    const DemRun& run = *p.run;
    RunComparison c;
    c.file = run.file;
    c.amplitude = run.amplitude;
    c.fitted = fitted;
    c.misfit_by_measure.assign(kMeasures, kNaN);
    auto infeasible = [&](std::string why) {
      c.feasible = false;
      c.misfit = spec.infeasible_misfit;
      if (result.feasible) result.why = fmt::format("{}: {}", run.file, why);
      result.feasible = false;
    };
    if (run.cycles > 0) {
      plasticity::LoadPath path = run.path;
      path.cycles = run.cycles;
      const bool loops = spec.weight_loops > 0.0 && !p.loop_points.empty();
      const int samples =
          keep_history ? std::max(p.samples, run.samples_per_cycle) : (loops ? p.samples : 0);
      try {
        c.model =
            plasticity::simulate(model, path, run_options(spec, model, path, samples, interrupt));
      } catch (const Error& e) {
        infeasible(e.what());
      }
      const plasticity::Response& r = c.model;
      int compared = 0;  // cycles both have
      if (c.feasible) {
        if (r.status == plasticity::RunStatus::interrupted) throw Interrupted{};
        if (r.status == plasticity::RunStatus::numerical_failure)
          infeasible(r.message);
        else if (r.status == plasticity::RunStatus::collapse && !run.collapsed)
          infeasible(fmt::format("the model collapses ({}) where the DEM did not", r.message));
        else
          compared = std::min(run.cycles, r.cycles_done);
        if (c.feasible && static_cast<int>(r.cycles.rows()) < compared)
          infeasible("the model's cycle table is short");
      }
      if (c.feasible) {
        double run_sum = 0.0;
        long run_count = 0;
        auto add = [&](int m, double e, double& sum, long& count) {
          sum += e * e;
          ++count;
          if (residuals) residuals->push_back(e);
          (void)m;
        };
        for (int m = 0; m < kCycleMeasures; ++m) {
          const double w = weight(spec, m);
          if (!(w > 0.0) || !(p.scale[m] > 0.0)) continue;
          const auto& model_values = r.cycles.values(kCycleColumn[m]);
          double sum = 0.0;
          long count = 0;
          for (int N = spec.first_cycle; N <= run.cycles; ++N) {
            const double e = N <= compared
                                 ? w * (model_values[N - 1] - (*p.dem[m])[N - 1]) / p.scale[m]
                                 : w;  // a cycle the model lacks (collapsed earlier)
            add(m, e, sum, count);
          }
          if (count > 0) c.misfit_by_measure[m] = sum / count;
          run_sum += sum;
          run_count += count;
        }
        if (spec.weight_loops > 0.0 && p.scale[kLoops] > 0.0 && !p.loop_points.empty()) {
          const double w = spec.weight_loops;
          const auto& dem_t = run.history.values("t");
          const auto& dem_gamma = run.history.values("gamma");
          const auto& dem_cycle_gamma = *p.dem[0];
          const auto& model_t = r.history.values("t");
          const auto& model_gamma = r.history.values("gamma");
          const auto& model_cycle_gamma = r.cycles.values("gamma");
          std::size_t hint = 0;
          double sum = 0.0;
          long count = 0;
          for (const auto& [row, N] : p.loop_points) {
            double e = w;
            if (N <= compared) {
              const double start_dem = N >= 2 ? dem_cycle_gamma[N - 2] : 0.0;
              const double start_model = N >= 2 ? model_cycle_gamma[N - 2] : 0.0;
              const double gm = interpolate(model_t, model_gamma, dem_t[row], hint);
              e = w * ((gm - start_model) - (dem_gamma[row] - start_dem)) / p.scale[kLoops];
            }
            add(kLoops, e, sum, count);
          }
          if (count > 0) c.misfit_by_measure[kLoops] = sum / count;
          run_sum += sum;
          run_count += count;
        }
        if (!std::isfinite(run_sum)) {
          infeasible("a compared model value is not finite");
        } else {
          c.misfit = run_count > 0 ? run_sum / run_count : 0.0;
          total += run_sum;
          total_count += run_count;
        }
      }
    }
    if (comparisons) comparisons->push_back(std::move(c));
  }
  if (!result.feasible) {
    result.misfit = spec.infeasible_misfit;
    if (residuals) residuals->clear();
  } else {
    result.misfit = total_count > 0 ? total / static_cast<double>(total_count) : 0.0;
  }
  return result;
}

}  // namespace detail

using namespace detail;

const std::vector<std::string>& measure_names() {
  static const std::vector<std::string> names = {
      "gamma", "dgamma_dN", "resilient_strain", "loop_dissipation", "eps_v", "loops"};
  return names;
}

std::vector<RunComparison> compare_runs(const FitSpec& spec,
                                        const plasticity::ModelParameters& model,
                                        const std::vector<DemRun>& runs, bool fitted,
                                        std::vector<double>* residuals) {
  const Prepared prepared = prepare(spec, runs);
  std::vector<RunComparison> out;
  try {
    evaluate(spec, prepared, model, fitted, true, nullptr, residuals, &out);
  } catch (const Interrupted&) {
    // no interrupt flag is passed: cannot happen
  }
  return out;
}

}  // namespace shakedown::calibration
