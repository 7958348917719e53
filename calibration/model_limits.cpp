#include "calibration/model_limits.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>

#include "common/error.hpp"

namespace shakedown::calibration {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Hyndman–Fan type 7 percentile of sorted values.
double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return kNaN;
  const double h = (static_cast<double>(sorted.size()) - 1.0) * q;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

std::array<const plasticity::LimitBracket*, 6> brackets(const plasticity::ShakedownLimits& l) {
  return {&l.elastic,  &l.shakedown,       &l.ratcheting,
          &l.collapse, &l.melan_shakedown, &l.melan_failure};
}

}  // namespace

ModelLimits model_limits(const FitSpec& spec, const FitResult& fit, int samples,
                         const plasticity::LimitOptions& options) {
  double p0 = 0, period = 0;
  if (!fit.fitting.empty()) {
    const plasticity::Response& r = fit.fitting.front().model;
    if (r.history.has_column("sigma1") && r.history.rows() > 0)
      p0 = r.history.values("sigma1").front();
    if (r.cycles.has_column("t_end") && r.cycles.rows() > 0)
      period = r.cycles.values("t_end").front();
  }
  if (!(p0 > 0 && period > 0) && !spec.fit_runs.empty()) {
    const DemRun run = load_dem_run(spec.fit_runs.front());
    p0 = run.p0;
    period = run.period;
  }
  require(p0 > 0 && period > 0,
          fmt::format("{}: model limits need the DEM path's P0 and period, and neither the fit "
                      "result nor the fitting runs give them",
                      spec.source));
  return model_limits(spec, fit, p0, period, samples, options);
}

ModelLimits model_limits(const FitSpec& spec, const FitResult& fit, double p0, double period,
                         int samples, const plasticity::LimitOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::size_t np = parameter_names().size();
  require(spec.parameters.size() == np && fit.parameters.size() == np,
          fmt::format("{}: model limits need all {} parameters in the spec and the fit result "
                      "(have {} and {})",
                      spec.source, np, spec.parameters.size(), fit.parameters.size()));
  require(samples >= 0, "model limits: samples must be ≥ 0");
  std::vector<std::size_t> fitted;
  for (std::size_t i = 0; i < np; ++i)
    if (spec.parameters[i].fitted) fitted.push_back(i);
  const auto m = static_cast<Eigen::Index>(fitted.size());

  ModelLimits out;
  out.p0 = p0;
  out.period = period;
  out.names = {"elastic",  "shakedown",       "ratcheting",
               "collapse", "melan_shakedown", "melan_failure"};
  out.best =
      plasticity::find_limits(model_from_parameters(spec, fit.parameters), p0, period, options);
  const auto best = brackets(out.best);

  std::vector<std::vector<double>> estimates(6);
  std::vector<int> found(6, 0);
  int evaluated = 0;
  if (samples > 0 && m > 0) {
    const Eigen::MatrixXd& cov = fit.identifiability.covariance;
    require(cov.rows() == m && cov.cols() == m && cov.allFinite(),
            fmt::format("{}: the covariance is {}×{} (finite: {}), the fit has {} fitted "
                        "parameters",
                        spec.source, cov.rows(), cov.cols(), cov.allFinite(), m));
    const auto& names = fit.identifiability.names;
    for (Eigen::Index k = 0; k < m && static_cast<Eigen::Index>(names.size()) == m; ++k)
      require(names[k] == parameter_names()[fitted[k]],
              fmt::format("{}: covariance row {} is {}, the spec's fitted parameter {}",
                          spec.source, k, names[k], parameter_names()[fitted[k]]));
    // L Lᵀ = covariance: Cholesky, or the eigen-decomposition when it is only semidefinite.
    Eigen::MatrixXd L;
    const Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (cov + cov.transpose()));
    if (llt.info() == Eigen::Success) {
      L = llt.matrixL();
    } else {
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (cov + cov.transpose()));
      L = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
    }
    const std::vector<double> best_unit = unit_from_parameters(spec, fit.parameters);
    const Eigen::VectorXd u0 = Eigen::Map<const Eigen::VectorXd>(best_unit.data(), m);
    std::mt19937 rng(spec.seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    plasticity::LimitOptions quiet = options;
    quiet.progress = nullptr;  // the caller's progress reports the best-fit search only
    for (int s = 0; s < samples; ++s) {
      Eigen::VectorXd z(m);
      for (Eigen::Index k = 0; k < m; ++k) z[k] = normal(rng);
      const Eigen::VectorXd u = (u0 + L * z).cwiseMax(0.0).cwiseMin(1.0);
      const std::vector<double> values =
          parameters_from_unit(spec, std::vector<double>(u.data(), u.data() + m));
      plasticity::ShakedownLimits limits;
      try {
        limits = plasticity::find_limits(model_from_parameters(spec, values), p0, period, quiet);
      } catch (const Error&) {
        ++out.failed;
        continue;
      }
      ++evaluated;
      const auto b = brackets(limits);
      for (int k = 0; k < 6; ++k) {
        estimates[k].push_back(b[k]->estimate);
        found[k] += b[k]->found() ? 1 : 0;
      }
    }
  }
  out.samples = evaluated;
  for (int k = 0; k < 6; ++k) {
    if (estimates[k].empty()) {
      // No sample gave an estimate: there is no spread to report (not a zero spread).
      out.percentiles.push_back({kNaN, kNaN, kNaN});
      out.found_fraction.push_back(best[k]->found() ? 1.0 : 0.0);
      continue;
    }
    std::sort(estimates[k].begin(), estimates[k].end());
    out.percentiles.push_back({percentile(estimates[k], 0.16), percentile(estimates[k], 0.50),
                               percentile(estimates[k], 0.84)});
    out.found_fraction.push_back(static_cast<double>(found[k]) / evaluated);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace shakedown::calibration
