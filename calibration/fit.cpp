#include "calibration/fit.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <nlopt.h>
#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "common/error.hpp"

namespace shakedown::calibration {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The five per-cycle measures, as /cycles column names, in measure_names() order.
constexpr int kCycleMeasures = 5;
const char* const kCycleColumn[kCycleMeasures] = {"gamma", "dgamma_dN", "resilient_strain",
                                                  "loop_dissipation", "eps_v"};
constexpr int kLoops = 5;  ///< index of "loops" in measure_names()
constexpr int kMeasures = 6;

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

/// Thrown through the objective when the interrupt flag stops a model run.
struct Interrupted {};

/// What one DEM run contributes, precomputed once per set of runs.
struct PreparedRun {
  const DemRun* run = nullptr;
  std::vector<const std::vector<double>*> dem;   ///< the kCycleColumn columns
  double scale[kMeasures] = {0, 0, 0, 0, 0, 0};  ///< s_{m,r} after the floor (0 = skipped)
  int samples = 0;                               ///< history samples per cycle
  /// Loop comparison points: DEM history row, cycle N.
  std::vector<std::pair<std::size_t, int>> loop_points;
};

struct Prepared {
  std::vector<PreparedRun> runs;
};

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

/// Runs and compares the model on every prepared run. Returns Σ e² / count, or the
/// infeasible misfit; residuals (if given) receive every e in a fixed order. With
/// `comparisons` the per-run results (and the model's response with its history at the
/// DEM samples) are kept.
struct Evaluation {
  double misfit = 0.0;
  bool feasible = true;
  std::string why;  ///< the first infeasibility
};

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

double checked_unit(double u) {
  return std::clamp(std::isfinite(u) ? u : 0.5, 0.0, 1.0);
}

}  // namespace

const std::vector<std::string>& measure_names() {
  static const std::vector<std::string> names = {
      "gamma", "dgamma_dN", "resilient_strain", "loop_dissipation", "eps_v", "loops"};
  return names;
}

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

std::vector<int> fitted_indices(const FitSpec& spec) {
  std::vector<int> out;
  for (std::size_t i = 0; i < spec.parameters.size(); ++i)
    if (spec.parameters[i].fitted) out.push_back(static_cast<int>(i));
  return out;
}

std::vector<double> parameters_from_unit(const FitSpec& spec, const std::vector<double>& unit) {
  require(spec.parameters.size() == kParameterNames.size(),
          fmt::format("{}: the fit needs all {} parameters", spec.source, kParameterNames.size()));
  std::vector<double> values;
  for (const ParameterSpec& p : spec.parameters) values.push_back(p.value);
  const std::vector<int> fitted = fitted_indices(spec);
  require(unit.size() == fitted.size(),
          fmt::format("{} unit coordinates for {} fitted parameters", unit.size(), fitted.size()));
  for (std::size_t k = 0; k < fitted.size(); ++k) {
    const ParameterSpec& p = spec.parameters[fitted[k]];
    const double u = checked_unit(unit[k]);
    values[fitted[k]] =
        p.log_scale ? p.lower * std::pow(p.upper / p.lower, u) : p.lower + u * (p.upper - p.lower);
    if (u == 0.0) values[fitted[k]] = p.lower;  // exactly at the bounds
    if (u == 1.0) values[fitted[k]] = p.upper;
  }
  return values;
}

std::vector<double> unit_from_parameters(const FitSpec& spec, const std::vector<double>& values) {
  require(values.size() == kParameterNames.size(),
          fmt::format("{} values for {} parameters", values.size(), kParameterNames.size()));
  std::vector<double> unit;
  for (int i : fitted_indices(spec)) {
    const ParameterSpec& p = spec.parameters[i];
    const double u = p.log_scale ? std::log(values[i] / p.lower) / std::log(p.upper / p.lower)
                                 : (values[i] - p.lower) / (p.upper - p.lower);
    unit.push_back(checked_unit(u));
  }
  return unit;
}

std::vector<double> start_parameters(const FitSpec& spec) {
  std::vector<double> values;
  for (const ParameterSpec& p : spec.parameters) {
    double v = p.value;
    if (p.fitted && !p.has_start && v == 0.0)
      v = p.log_scale ? std::sqrt(p.lower * p.upper) : 0.5 * (p.lower + p.upper);
    values.push_back(v);
  }
  return values;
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

Identifiability identifiability(const FitSpec& spec, const std::vector<DemRun>& runs,
                                const std::vector<double>& parameters) {
  const Prepared prepared = prepare(spec, runs);
  const std::vector<int> fitted = fitted_indices(spec);
  const int d = static_cast<int>(fitted.size());
  const std::vector<double> x0 = unit_from_parameters(spec, parameters);
  auto residuals_at = [&](const std::vector<double>& x, std::vector<double>* r) {
    try {
      const auto model = model_from_parameters(spec, parameters_from_unit(spec, x));
      return evaluate(spec, prepared, model, true, false, nullptr, r, nullptr).feasible;
    } catch (const Error&) {
      return false;
    } catch (const Interrupted&) {
      return false;
    }
  };
  Identifiability id;
  std::vector<double> r0;
  // The centre point itself: with fixed parameters as given, fitted ones from `parameters`.
  std::vector<double> full = parameters;
  bool ok = false;
  try {
    const auto model = model_from_parameters(spec, full);
    ok = evaluate(spec, prepared, model, true, false, nullptr, &r0, nullptr).feasible;
  } catch (const Error&) {
  }
  for (int k = 0; k < d; ++k) {
    id.names.push_back(spec.parameters[fitted[k]].name);
    id.value.push_back(parameters[fitted[k]]);
  }
  const int m = static_cast<int>(r0.size());
  id.residuals = m;
  if (!ok || m == 0 || d == 0) {
    id.undetermined = id.names;
    id.std_error.assign(d, std::numeric_limits<double>::infinity());
    id.covariance = Eigen::MatrixXd::Identity(d, d) / 12.0;
    id.correlation = Eigen::MatrixXd::Identity(d, d);
    return id;
  }
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, d);
  constexpr double h = 1e-4;
  for (int k = 0; k < d; ++k) {
    std::vector<double> xp = x0, xm = x0, rp, rm;
    xp[k] = std::min(1.0, x0[k] + h);
    xm[k] = std::max(0.0, x0[k] - h);
    const bool okp = residuals_at(xp, &rp) && static_cast<int>(rp.size()) == m;
    const bool okm = residuals_at(xm, &rm) && static_cast<int>(rm.size()) == m;
    if (okp && okm) {
      for (int i = 0; i < m; ++i) J(i, k) = (rp[i] - rm[i]) / (xp[k] - xm[k]);
    } else if (okp && xp[k] > x0[k]) {
      for (int i = 0; i < m; ++i) J(i, k) = (rp[i] - r0[i]) / (xp[k] - x0[k]);
    } else if (okm && xm[k] < x0[k]) {
      for (int i = 0; i < m; ++i) J(i, k) = (r0[i] - rm[i]) / (x0[k] - xm[k]);
    }
  }
  double sum = 0.0;
  for (double e : r0) sum += e * e;
  const double sigma2 = m > d ? sum / (m - d) : sum / std::max(1, m);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  const Eigen::MatrixXd V = svd.matrixV();
  const double smax = s.size() > 0 ? s(0) : 0.0;
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(d, d);
  std::vector<bool> undetermined(d, false);
  for (int j = 0; j < d; ++j) {
    id.singular_values.push_back(j < s.size() ? s(j) : 0.0);
    const Eigen::VectorXd v = V.col(j);
    const bool null = !(j < s.size() && s(j) > 1e-6 * smax && smax > 0.0);
    // An undetermined direction may move anywhere within the bounds: the variance of a
    // uniform distribution on [0, 1].
    const double variance = null ? 1.0 / 12.0 : sigma2 / (s(j) * s(j));
    C += variance * v * v.transpose();
    if (null)
      for (int i = 0; i < d; ++i)
        if (std::abs(v(i)) > 0.3) undetermined[i] = true;
  }
  id.covariance = C;
  id.correlation = Eigen::MatrixXd::Identity(d, d);
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j)
      if (i != j && C(i, i) > 0.0 && C(j, j) > 0.0)
        id.correlation(i, j) = C(i, j) / std::sqrt(C(i, i) * C(j, j));
  for (int k = 0; k < d; ++k) {
    const ParameterSpec& p = spec.parameters[fitted[k]];
    const double su = std::sqrt(std::max(0.0, C(k, k)));
    const double se =
        p.log_scale ? id.value[k] * su * std::log(p.upper / p.lower) : su * (p.upper - p.lower);
    id.std_error.push_back(se);
    if (!(se <= std::abs(id.value[k]))) undetermined[k] = true;
    if (undetermined[k]) id.undetermined.push_back(id.names[k]);
  }
  return id;
}

FitResult fit_model(const FitSpec& spec, const std::vector<DemRun>& fit_runs,
                    const std::vector<DemRun>& validation_runs, const FitOptions& options) {
  require(spec.parameters.size() == kParameterNames.size(),
          fmt::format("{}: the fit needs all {} parameters ({})", spec.source,
                      kParameterNames.size(), fmt::join(kParameterNames, ", ")));
  for (std::size_t i = 0; i < spec.parameters.size(); ++i)
    require(spec.parameters[i].name == kParameterNames[i],
            fmt::format("{}: parameter {} is {}, expected {}", spec.source, i,
                        spec.parameters[i].name, kParameterNames[i]));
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
    for (const PreparedRun& p : prepared.runs)
      for (int m = 0; m < kMeasures; ++m)
        any =
            any || (weight(spec, m) > 0.0 && p.scale[m] > 0.0 && p.run->cycles >= spec.first_cycle);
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
  if (!result.model.surfaces.empty()) {
    result.fitting = compare_runs(spec, result.model, fit_runs, true);
    result.validation_misfit = kNaN;
    if (!validation_runs.empty()) {
      std::vector<double> r;
      result.validation = compare_runs(spec, result.model, validation_runs, false, &r);
      bool feasible = true;
      for (const RunComparison& c : result.validation) feasible = feasible && c.feasible;
      double sum = 0.0;
      for (double e : r) sum += e * e;
      result.validation_misfit = !feasible
                                     ? spec.infeasible_misfit
                                     : (r.empty() ? 0.0 : sum / static_cast<double>(r.size()));
    }
    if (options.identifiability && status != FitStatus::interrupted && status != FitStatus::failed)
      result.identifiability = identifiability(spec, fit_runs, result.parameters);
  } else {
    result.validation_misfit = kNaN;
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
