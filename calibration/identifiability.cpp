// Parameter uncertainty and identifiability from the residual Jacobian at the optimum
// (calibration/fit.hpp, identifiability).
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>

#include "calibration/detail/fit_misfit.hpp"
#include "common/error.hpp"

namespace shakedown::calibration {

using namespace detail;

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
  const std::vector<double>& full = parameters;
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
  const Eigen::VectorXd& s = svd.singularValues();
  const Eigen::MatrixXd& V = svd.matrixV();
  const double smax = s.size() > 0 ? s(0) : 0.0;
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(d, d);
  Eigen::MatrixXd shape = Eigen::MatrixXd::Zero(d, d);  // (JᵀJ)⁻¹ on the determined directions
  std::vector<bool> undetermined(d, false);
  for (int j = 0; j < d; ++j) {
    id.singular_values.push_back(j < s.size() ? s(j) : 0.0);
    const Eigen::VectorXd v = V.col(j);
    const bool null = !(j < s.size() && s(j) > 1e-6 * smax && smax > 0.0);
    // An undetermined direction may move anywhere within the bounds: the variance of a
    // uniform distribution on [0, 1].
    const double variance = null ? 1.0 / 12.0 : sigma2 / (s(j) * s(j));
    C += variance * v * v.transpose();
    if (!null) shape += v * v.transpose() / (s(j) * s(j));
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
  for (int i = 0; i < d; ++i)
    for (int j = i + 1; j < d; ++j)
      if (shape(i, i) > 0.0 && shape(j, j) > 0.0 &&
          std::abs(shape(i, j)) >= kConfoundedCorrelation * std::sqrt(shape(i, i) * shape(j, j)))
        id.confounded.emplace_back(id.names[i], id.names[j]);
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

}  // namespace shakedown::calibration
