// The profile interval of a derived scalar (calibration/detail/profile.hpp).
#include "calibration/detail/profile.hpp"

#include <fmt/format.h>

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "calibration/detail/fit_misfit.hpp"
#include "common/error.hpp"

namespace shakedown::calibration {

namespace {

struct Search {
  const std::function<double(const std::vector<double>&)>* misfit = nullptr;
  const std::function<double(const std::vector<double>&)>* f = nullptr;
  double sign = 1.0;  ///< +1: minimise f, −1: maximise
  double threshold = 0.0;
  double f_scale = 1.0;       ///< f's change over the first steps: the objective is O(1)
  double misfit_scale = 1.0;  ///< T − misfit(x_best): the constraint is O(1) too
  int evaluations = 0;
  double best = 0.0;  ///< the extreme of sign · f over the feasible points evaluated
  std::vector<double> best_x;
  /// f at the last point: COBYLA asks for objective and constraint at the same x, and f
  /// may be expensive (a limit of the model), so it is computed once per point.
  std::vector<double> last_x;
  double last_f = 0.0;

  double f_at(const std::vector<double>& x) {
    if (x != last_x) {
      last_f = (*f)(x);
      last_x = x;
    }
    return last_f;
  }
};

double objective(const std::vector<double>& x, std::vector<double>& /*grad*/, void* data) {
  auto* s = static_cast<Search*>(data);
  return s->sign * s->f_at(x) / s->f_scale;
}

double constraint(const std::vector<double>& x, std::vector<double>& /*grad*/, void* data) {
  auto* s = static_cast<Search*>(data);
  const double m = (*s->misfit)(x);
  ++s->evaluations;
  if (m <= s->threshold) {
    const double v = s->sign * s->f_at(x);
    if (v < s->best) {
      s->best = v;
      s->best_x = x;
    }
  }
  // In units of the misfit's allowed rise: COBYLA balances objective and constraint,
  // and both of order 1 keep it from wandering out of a region much thinner than its
  // steps.
  return std::isfinite(m) ? (m - s->threshold) / s->misfit_scale : 1e300;
}

}  // namespace

ProfileInterval profile_range(const std::function<double(const std::vector<double>&)>& misfit,
                              const std::function<double(const std::vector<double>&)>& f,
                              const std::vector<double>& x_best, double threshold,
                              int max_evaluations, const std::vector<double>& initial_step) {
  require(!x_best.empty(), "profile_range: no fitted coordinate");
  require(threshold > 0.0 && std::isfinite(threshold),
          fmt::format("profile_range: the misfit bound {} must be finite and > 0", threshold));
  ProfileInterval out;
  out.threshold = threshold;
  out.value = f(x_best);
  const unsigned d = static_cast<unsigned>(x_best.size());
  const std::vector<double> step =
      initial_step.size() == d ? initial_step : std::vector<double>(d, 0.05);
  double f_scale = 0.0;
  for (unsigned k = 0; k < d; ++k) {
    std::vector<double> x = x_best;
    x[k] = x[k] + step[k] <= 1.0 ? x[k] + step[k] : x[k] - step[k];
    f_scale = std::max(f_scale, std::abs(f(x) - out.value));
  }
  if (!(f_scale > 0.0) || !std::isfinite(f_scale)) f_scale = 1.0;
  const double misfit_scale = std::max(threshold - misfit(x_best), 1e-12 * threshold);
  out.evaluations = 1;
  for (double sign : {1.0, -1.0}) {
    Search s;
    s.misfit = &misfit;
    s.f = &f;
    s.sign = sign;
    s.threshold = threshold;
    s.f_scale = f_scale;
    s.misfit_scale = misfit_scale;
    s.best = sign * out.value;
    s.best_x = x_best;
    nlopt::opt opt(nlopt::LN_COBYLA, d);
    opt.set_lower_bounds(std::vector<double>(d, 0.0));
    opt.set_upper_bounds(std::vector<double>(d, 1.0));
    opt.set_min_objective(objective, &s);
    opt.add_inequality_constraint(constraint, &s, 1e-9);
    opt.set_xtol_rel(1e-6);
    opt.set_maxeval(std::max(1, max_evaluations / 2));
    opt.set_initial_step(step);
    std::vector<double> x = x_best;
    double value = 0.0;
    try {
      opt.optimize(x, value);
    } catch (const nlopt::roundoff_limited&) {
      // the feasible extremes found so far stand
    } catch (const std::runtime_error&) {
      // NLopt gave up: the same
    }
    out.evaluations += s.evaluations;
    (sign > 0 ? out.lower : out.upper) = sign * s.best;
    (sign > 0 ? out.lower_at : out.upper_at) = s.best_x;
  }
  return out;
}

double chi2_quantile_1(double level) {
  require(level > 0.0 && level < 1.0,
          fmt::format("the confidence level {} must be in (0, 1)", level));
  double lo = 0.0, hi = 40.0;  // erf(40/√2) = 1 in double
  for (int k = 0; k < 200 && hi - lo > 1e-15 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (std::erf(mid / std::sqrt(2.0)) < level ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi);
  return z * z;
}

ProfileInterval profile_interval(const FitSpec& spec, const std::vector<DemRun>& fit_runs,
                                 const FitResult& result,
                                 const std::function<double(const std::vector<double>&)>& f,
                                 double level, int max_evaluations) {
  using namespace detail;
  const std::vector<int> fitted = fitted_indices(spec);
  require(!fitted.empty(), fmt::format("{}: no parameter is fitted", spec.source));
  require(result.parameters.size() == parameter_names().size(),
          fmt::format("{}: the fit result has no best point", spec.source));
  const Prepared prepared = prepare(spec, fit_runs);
  auto misfit_at = [&](const std::vector<double>& parameters, std::vector<double>* r) {
    try {
      return evaluate(spec, prepared, model_from_parameters(spec, parameters), true, false, nullptr,
                      r, nullptr)
          .misfit;
    } catch (const Error&) {
      return spec.infeasible_misfit;
    }
  };
  std::vector<double> residuals;
  const double best = misfit_at(result.parameters, &residuals);
  const long m = static_cast<long>(residuals.size());
  const long p = static_cast<long>(fitted.size());
  if (!(best < spec.infeasible_misfit) || m <= p)
    throw Error(fmt::format(
        "{}: profile interval: the best point is infeasible or has {} residuals for {} fitted "
        "parameters",
        spec.source, m, p));
  const double delta = chi2_quantile_1(level);
  // A perfect fit (misfit 0) has no noise estimate: the region is the best point itself.
  const double threshold = std::max(best * (1.0 + delta / static_cast<double>(m - p)),
                                    std::numeric_limits<double>::min());
  auto misfit_unit = [&](const std::vector<double>& x) {
    return misfit_at(parameters_from_unit(spec, x), nullptr);
  };
  auto f_unit = [&](const std::vector<double>& x) { return f(parameters_from_unit(spec, x)); };
  std::vector<double> step(fitted.size(), 0.01);
  const Eigen::MatrixXd& C = result.identifiability.covariance;
  if (C.rows() == static_cast<Eigen::Index>(fitted.size()))
    for (std::size_t k = 0; k < fitted.size(); ++k)
      step[k] = std::clamp(0.3 * std::sqrt(std::max(0.0, C(k, k))), 1e-6, 0.05);
  ProfileInterval out =
      profile_range(misfit_unit, f_unit, unit_from_parameters(spec, result.parameters), threshold,
                    max_evaluations, step);
  out.delta_chi2 = delta;
  out.value = f(result.parameters);
  out.lower_at = parameters_from_unit(spec, out.lower_at);
  out.upper_at = parameters_from_unit(spec, out.upper_at);
  return out;
}

}  // namespace shakedown::calibration
