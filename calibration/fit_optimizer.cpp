// The optimiser driver (calibration/fit.hpp, fit_model): NLopt stages on the unit cube of
// the fitted parameters, the objective that counts, times and records every evaluation,
// and the algorithm comparison.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <nlopt.h>
#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "calibration/detail/fit_misfit.hpp"
#include "common/error.hpp"

namespace shakedown::calibration {

using namespace detail;

namespace {

using Clock = std::chrono::steady_clock;

bool needs_local_optimizer(const std::string& name) {
  return name.find("MLSL") != std::string::npos || name.find("AUGLAG") != std::string::npos;
}
bool is_local(const std::string& name) {
  return !name.empty() && name[0] == 'L';
}

nlopt::algorithm algorithm_of(const std::string& name) {
  return static_cast<nlopt::algorithm>(nlopt_algorithm_from_string(name.c_str()));
}

/// An optimiser on the unit cube; MLSL / AUGLAG get a subsidiary local optimiser.
nlopt::opt make_optimizer(const std::string& name, unsigned dimension, const FitSpec& spec) {
  nlopt::opt opt(algorithm_of(name), dimension);
  opt.set_lower_bounds(std::vector<double>(dimension, 0.0));
  opt.set_upper_bounds(std::vector<double>(dimension, 1.0));
  if (needs_local_optimizer(name)) {
    const std::string sub =
        is_local(spec.local_algorithm) && !needs_local_optimizer(spec.local_algorithm)
            ? spec.local_algorithm
            : "LN_BOBYQA";
    nlopt::opt local(algorithm_of(sub), dimension);
    local.set_lower_bounds(std::vector<double>(dimension, 0.0));
    local.set_upper_bounds(std::vector<double>(dimension, 1.0));
    local.set_ftol_rel(std::max(spec.relative_tolerance, 1e-4));
    local.set_xtol_rel(std::max(spec.relative_tolerance, 1e-4));
    opt.set_local_optimizer(local);
  }
  return opt;
}

FitStatus status_of(nlopt::result r) {
  switch (r) {
    case nlopt::MAXEVAL_REACHED:
      return FitStatus::max_evaluations;
    case nlopt::MAXTIME_REACHED:
      return FitStatus::max_time;
    case nlopt::FORCED_STOP:
      return FitStatus::interrupted;
    case nlopt::SUCCESS:
    case nlopt::STOPVAL_REACHED:
    case nlopt::FTOL_REACHED:
    case nlopt::XTOL_REACHED:
    case nlopt::ROUNDOFF_LIMITED:
      return FitStatus::converged;
    default:
      return FitStatus::failed;
  }
}

/// The objective on the unit cube: counts, times, keeps the best point and the progress.
class Objective {
 public:
  enum class Stop { none, interrupt, evaluations, time };

  Objective(const FitSpec& spec, const Prepared& prepared, const FitOptions& options)
      : spec_(spec), prepared_(prepared), options_(options), start_(Clock::now()) {}

  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

  /// One evaluation (counted, recorded). `check` = obey the stop conditions.
  double value(const std::vector<double>& x, bool check) {
    if (check) {
      if (options_.interrupt && options_.interrupt->load()) stop(Stop::interrupt);
      if (evaluations_ >= spec_.max_evaluations) stop(Stop::evaluations);
      if (seconds() > spec_.max_seconds) stop(Stop::time);
    }
    double misfit = spec_.infeasible_misfit;
    bool feasible = false;
    try {
      const plasticity::ModelParameters model =
          model_from_parameters(spec_, parameters_from_unit(spec_, x));
      const Evaluation e = evaluate(spec_, prepared_, model, true, false,
                                    check ? options_.interrupt : nullptr, nullptr, nullptr);
      misfit = e.misfit;
      feasible = e.feasible;
    } catch (const Interrupted&) {
      stop(Stop::interrupt);
    } catch (const Error&) {
      // invalid parameter combination (e.g. radius_min ≥ radius_max): infeasible
    }
    if (!std::isfinite(misfit)) misfit = spec_.infeasible_misfit, feasible = false;
    ++evaluations_;
    if (!feasible) ++infeasible_;
    if (misfit < best_ || best_x_.empty()) {
      best_ = misfit;
      best_x_ = x;
    }
    ProgressPoint point{evaluations_, seconds(), misfit, best_, stage_};
    progress_.push_back(point);
    if (options_.progress) options_.progress(point);
    return misfit;
  }

  /// The NLopt callback: forward differences for gradient-based algorithms.
  double operator()(const std::vector<double>& x, std::vector<double>& grad) {
    const double f = value(x, true);
    for (std::size_t i = 0; i < grad.size(); ++i) {
      std::vector<double> y = x;
      const double h = y[i] + 1e-6 <= 1.0 ? 1e-6 : -1e-6;
      y[i] += h;
      grad[i] = (value(y, true) - f) / h;
    }
    return f;
  }
  static double callback(const std::vector<double>& x, std::vector<double>& grad, void* data) {
    return (*static_cast<Objective*>(data))(x, grad);
  }

  void set_stage(std::string stage) { stage_ = std::move(stage); }
  [[nodiscard]] Stop stopped() const { return stop_; }
  void clear_stop() { stop_ = Stop::none; }
  [[nodiscard]] int evaluations() const { return evaluations_; }
  [[nodiscard]] int infeasible() const { return infeasible_; }
  [[nodiscard]] double best() const { return best_; }
  [[nodiscard]] const std::vector<double>& best_x() const { return best_x_; }
  std::vector<ProgressPoint>& progress() { return progress_; }

 private:
  [[noreturn]] void stop(Stop why) {
    stop_ = why;
    throw nlopt::forced_stop();
  }
  const FitSpec& spec_;
  const Prepared& prepared_;
  const FitOptions& options_;
  Clock::time_point start_;
  std::string stage_ = "global";
  int evaluations_ = 0, infeasible_ = 0;
  double best_ = std::numeric_limits<double>::infinity();
  std::vector<double> best_x_;
  std::vector<ProgressPoint> progress_;
  Stop stop_ = Stop::none;
};

/// Runs one NLopt stage from `x`; returns its status and a message.
FitStatus run_stage(Objective& objective, const std::string& algorithm, const FitSpec& spec,
                    std::vector<double> x, int max_evaluations, bool global, std::string* message) {
  const unsigned d = static_cast<unsigned>(x.size());
  nlopt::opt opt = make_optimizer(algorithm, d, spec);
  opt.set_min_objective(&Objective::callback, &objective);
  opt.set_maxeval(std::max(1, max_evaluations));
  opt.set_maxtime(std::max(1e-3, spec.max_seconds - objective.seconds()));
  if (!global) {
    opt.set_ftol_rel(spec.relative_tolerance);
    opt.set_xtol_rel(spec.relative_tolerance);
  }
  nlopt::srand(spec.seed);
  objective.clear_stop();
  double f = 0.0;
  try {
    const nlopt::result r = opt.optimize(x, f);
    *message =
        fmt::format("{}: {}", algorithm, nlopt_result_to_string(static_cast<nlopt_result>(r)));
    return status_of(r);
  } catch (const nlopt::forced_stop&) {
    switch (objective.stopped()) {
      case Objective::Stop::evaluations:
        *message = fmt::format("{}: the evaluation budget is spent", algorithm);
        return FitStatus::max_evaluations;
      case Objective::Stop::time:
        *message = fmt::format("{}: max_seconds = {} reached", algorithm, spec.max_seconds);
        return FitStatus::max_time;
      default:
        *message = fmt::format("{}: interrupted", algorithm);
        return FitStatus::interrupted;
    }
  } catch (const nlopt::roundoff_limited&) {
    *message = fmt::format("{}: stopped by roundoff", algorithm);
    return FitStatus::converged;
  } catch (const std::invalid_argument& e) {
    throw Error(fmt::format("{}: NLopt refused the algorithm {} ({}); see nlopt_algorithm_names()",
                            spec.source, algorithm, e.what()));
  } catch (const std::exception& e) {
    *message = fmt::format("{}: NLopt failed ({})", algorithm, e.what());
    return FitStatus::failed;
  }
}

}  // namespace

std::string to_string(FitStatus status) {
  switch (status) {
    case FitStatus::converged:
      return "converged";
    case FitStatus::max_evaluations:
      return "max evaluations";
    case FitStatus::max_time:
      return "max time";
    case FitStatus::interrupted:
      return "interrupted";
    case FitStatus::failed:
      return "failed";
  }
  return "failed";
}

std::vector<std::string> nlopt_algorithm_names() {
  std::vector<std::string> names;
  for (int i = 0; i < NLOPT_NUM_ALGORITHMS; ++i)
    names.emplace_back(nlopt_algorithm_to_string(static_cast<nlopt_algorithm>(i)));
  return names;
}

void check_algorithm_name(const std::string& name, const std::string& where) {
  if (name == "none") return;
  const auto names = nlopt_algorithm_names();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw Error(fmt::format("{} = \"{}\" is not an NLopt algorithm (valid: none, {})", where, name,
                            fmt::join(names, ", ")));
}

FitResult fit_model(const FitSpec& spec, const std::vector<DemRun>& fit_runs,
                    const std::vector<DemRun>& validation_runs, const FitOptions& options) {
  require(spec.parameters.size() == parameter_names().size(),
          fmt::format("{}: the fit needs all {} parameters ({})", spec.source,
                      parameter_names().size(), fmt::join(parameter_names(), ", ")));
  for (std::size_t i = 0; i < spec.parameters.size(); ++i)
    require(spec.parameters[i].name == parameter_names()[i],
            fmt::format("{}: parameter {} is {}, expected {}", spec.source, i,
                        spec.parameters[i].name, parameter_names()[i]));
  const std::vector<int> fitted = fitted_indices(spec);
  if (fitted.empty())
    throw Error(
        fmt::format("{}: no parameter is fitted (give bounds to at least one)", spec.source));
  for (int i : fitted) {
    const ParameterSpec& p = spec.parameters[i];
    if (!(std::isfinite(p.lower) && std::isfinite(p.upper) && p.lower < p.upper) ||
        (p.log_scale && !(p.lower > 0.0)))
      throw Error(
          fmt::format("{}: parameters.{}.bounds = [{}, {}] must be finite with lower < "
                      "upper (and lower > 0 on the log scale)",
                      spec.source, p.name, p.lower, p.upper));
  }
  check_algorithm_name(spec.global_algorithm, spec.source + ": optimizer.global");
  check_algorithm_name(spec.local_algorithm, spec.source + ": optimizer.local");
  if (spec.global_algorithm == "none" && spec.local_algorithm == "none")
    throw Error(
        fmt::format("{}: optimizer.global and optimizer.local are both \"none\"", spec.source));
  if (fit_runs.empty()) throw Error(fmt::format("{}: no DEM run to fit", spec.source));
  const Prepared prepared = prepare(spec, fit_runs);
  {
    bool any = false;
    for (const PreparedGroup& g : prepared.groups)
      for (int m = 0; m < kMeasures; ++m)
        any = any || (weight(spec, m) > 0.0 && g.scale[m] > 0.0 &&
                      (g.cycles >= spec.first_cycle || m == kCollapse));
    if (!any)
      throw Error(
          fmt::format("{}: nothing to compare: no run has a cycle at or after "
                      "misfit.first_cycle = {} with a measure of weight > 0 that is "
                      "not 0 throughout",
                      spec.source, spec.first_cycle));
  }
  if (!spec.auto_integrator && spec.integration.integrator == plasticity::Integrator::exact) {
    std::string why;
    const auto model = model_from_parameters(spec, start_parameters(spec));
    if (!plasticity::exact_supports(model, fit_runs.front().path, &why))
      throw Error(
          fmt::format("{}: integration.integrator = \"exact\" does not support {}; use "
                      "\"auto\" or \"cvode-bdf\"",
                      spec.source, why));
  }

  FitResult result;
  result.global_algorithm = spec.global_algorithm;
  result.local_algorithm = spec.local_algorithm;
  Objective objective(spec, prepared, options);
  const bool global = spec.global_algorithm != "none";
  const bool local = spec.local_algorithm != "none";
  const int global_budget =
      !global ? 0
              : (!local ? spec.max_evaluations
                        : std::max(1, static_cast<int>(std::lround(spec.global_fraction *
                                                                   spec.max_evaluations))));
  const std::vector<double> x_start = unit_from_parameters(spec, start_parameters(spec));
  // The start point is evaluated first (unconditionally), so that every fit, even one
  // interrupted before it began, has a best point.
  objective.set_stage(global ? "global" : "local");
  objective.value(x_start, false);
  FitStatus status = FitStatus::converged;
  std::string message;
  bool stop = false;
  if (global && global_budget > objective.evaluations()) {
    status = run_stage(objective, spec.global_algorithm, spec, x_start,
                       global_budget - objective.evaluations(), true, &message);
    stop = status == FitStatus::interrupted || status == FitStatus::max_time ||
           status == FitStatus::failed;
  }
  if (local && !stop) {
    const int remaining = spec.max_evaluations - objective.evaluations();
    if (remaining > 0) {
      objective.set_stage("local");
      std::string local_message;
      status = run_stage(objective, spec.local_algorithm, spec, objective.best_x(), remaining,
                         false, &local_message);
      message = message.empty() ? local_message : message + "; " + local_message;
    } else {
      status = FitStatus::max_evaluations;
    }
  }
  if (options.interrupt && options.interrupt->load()) status = FitStatus::interrupted;
  if (objective.best() >= spec.infeasible_misfit) {
    status = FitStatus::failed;
    message += "; no feasible parameters were found";
  }
  result.status = status;
  result.message = message;
  result.evaluations = objective.evaluations();
  result.infeasible = objective.infeasible();
  result.progress = std::move(objective.progress());
  result.parameters = parameters_from_unit(spec, objective.best_x());
  try {
    result.model = model_from_parameters(spec, result.parameters);
  } catch (const Error&) {
    result.model = {};  // only when nothing feasible was found
  }
  if (!fit_runs.empty()) {
    result.model.stress_unit = fit_runs.front().stress_unit;
    result.model.time_unit = fit_runs.front().time_unit;
  }
  result.misfit = objective.best();
  // Bound hits: where the optimiser's best point presses against a bound.
  const std::vector<double>& best_unit = objective.best_x();
  for (std::size_t k = 0; k < fitted.size() && k < best_unit.size(); ++k) {
    const double u = best_unit[k];
    if (u <= kBoundDistance || u >= 1.0 - kBoundDistance)
      result.at_bound.push_back({spec.parameters[fitted[k]].name, u > 0.5, u > 0.5 ? 1.0 - u : u});
  }
  result.relative_misfit = kNaN;
  result.validation_misfit = kNaN;
  result.validation_relative_misfit = kNaN;
  result.relative_noise_floor = relative_noise_floor(prepared);
  result.validation_relative_noise_floor = kNaN;
  if (!validation_runs.empty())
    result.validation_verdict = validation_not_judged("the fit found no feasible model");
  if (!result.model.surfaces.empty()) {
    const Evaluation at_best =
        evaluate(spec, prepared, result.model, true, true, nullptr, nullptr, &result.fitting);
    result.relative_misfit = at_best.relative_misfit;
    if (!validation_runs.empty()) {
      const Prepared judged = prepare(spec, validation_runs);
      std::vector<ComparedPoint> points;
      const Evaluation v = evaluate(spec, judged, result.model, false, true, nullptr, nullptr,
                                    &result.validation, -1, &points);
      result.validation_misfit = v.misfit;
      result.validation_relative_misfit = v.relative_misfit;
      result.validation_relative_noise_floor = relative_noise_floor(judged);
      result.validation_verdict =
          v.feasible ? judge_validation(points) : validation_infeasible(v.why);
    }
    if (options.identifiability && status != FitStatus::interrupted && status != FitStatus::failed)
      result.identifiability = identifiability(spec, fit_runs, result.parameters);
  }
  result.seconds = objective.seconds();
  return result;
}

std::vector<AlgorithmComparison> compare_algorithms(
    const FitSpec& spec, const std::vector<DemRun>& fit_runs,
    const std::vector<std::pair<std::string, std::string>>& algorithms, const FitOptions& options) {
  for (const auto& [g, l] : algorithms) {
    check_algorithm_name(g, "global algorithm");
    check_algorithm_name(l, "local algorithm");
  }
  std::vector<AlgorithmComparison> out;
  for (const auto& [g, l] : algorithms) {
    FitSpec s = spec;
    s.global_algorithm = g;
    s.local_algorithm = l;
    FitOptions o = options;
    o.identifiability = false;
    const FitResult r = fit_model(s, fit_runs, {}, o);
    AlgorithmComparison row;
    row.global_algorithm = g;
    row.local_algorithm = l;
    row.misfit = r.misfit;
    row.seconds = r.seconds;
    row.evaluations = r.evaluations;
    row.status = r.status;
    row.progress = r.progress;
    row.message = r.message;
    out.push_back(std::move(row));
    if (options.interrupt && options.interrupt->load()) break;
  }
  return out;
}

}  // namespace shakedown::calibration
