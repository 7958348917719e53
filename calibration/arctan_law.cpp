#include "calibration/arctan_law.hpp"

#include <fmt/format.h>
#include <nlopt.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "common/error.hpp"

namespace shakedown::calibration {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// --- arctan law in normalised coordinates: g(t) = A atan(B t + C) + D, t ∈ [0, 1] ---------

double sse_of(const Eigen::VectorXd& t, const Eigen::VectorXd& g, const Eigen::Vector4d& p) {
  double s = 0;
  for (Eigen::Index i = 0; i < t.size(); ++i) {
    const double r = p[0] * std::atan(p[1] * t[i] + p[2]) + p[3] - g[i];
    s += r * r;
  }
  return s;
}

/// A and D by linear least squares for fixed B, C; returns the SSE.
double project(const Eigen::VectorXd& t, const Eigen::VectorXd& g, double B, double C, double& A,
               double& D) {
  const Eigen::Index n = t.size();
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = std::atan(B * t[i] + C);
  const double mx = x.mean(), mg = g.mean();
  const double sxx = (x.array() - mx).square().sum();
  A = sxx > 0 ? ((x.array() - mx) * (g.array() - mg)).sum() / sxx : 0.0;
  D = mg - A * mx;
  return ((A * x.array() + D) - g.array()).square().sum();
}

/// The least-squares polish: BOBYQA on the sum of squares from `p` (NLopt; the four
/// parameters are of order 1 in the window's scaled coordinates, so one initial step of
/// 0.1 fits all). Keeps `p` if NLopt fails.
Eigen::Vector4d polish(const Eigen::VectorXd& t, const Eigen::VectorXd& g, Eigen::Vector4d p,
                       double& sse) {
  sse = sse_of(t, g, p);
  nlopt::opt opt(nlopt::LN_BOBYQA, 4);
  std::pair<const Eigen::VectorXd*, const Eigen::VectorXd*> tg{&t, &g};
  opt.set_min_objective(
      [](unsigned, const double* x, double*, void* data) {
        const auto* d =
            static_cast<std::pair<const Eigen::VectorXd*, const Eigen::VectorXd*>*>(data);
        return sse_of(*d->first, *d->second, Eigen::Vector4d(x[0], x[1], x[2], x[3]));
      },
      &tg);
  opt.set_ftol_rel(1e-15);
  opt.set_xtol_rel(1e-15);
  opt.set_stopval(1e-28);
  opt.set_maxeval(20000);
  opt.set_initial_step(0.1);
  std::vector<double> x(p.data(), p.data() + 4);
  double value = sse;
  try {
    opt.optimize(x, value);
  } catch (const std::exception&) {
    // nlopt::roundoff_limited and friends: x holds the best point NLopt saw.
  }
  Eigen::Vector4d trial(x[0], x[1], x[2], x[3]);
  const double s = sse_of(t, g, trial);
  if (std::isfinite(s) && s <= sse) {
    sse = s;
    return trial;
  }
  return p;
}

}  // namespace

ArctanFit fit_arctan_law(const std::vector<double>& cycle, const std::vector<double>& gamma) {
  ArctanFit fit;
  require(cycle.size() == gamma.size(), "fit_arctan_law: cycle and gamma differ in length");
  const auto n = static_cast<Eigen::Index>(cycle.size());
  if (n < 4) {
    fit.note = fmt::format("{} cycles: the arctan law has 4 parameters", n);
    return fit;
  }
  fit.first = static_cast<int>(std::lround(cycle.front()));
  fit.last = static_cast<int>(std::lround(cycle.back()));
  // Normalise both axes so that one grid and one tolerance fit any run.
  const double n0 = cycle.front(), length = std::max(cycle.back() - cycle.front(), 1.0);
  double g_mean = 0;
  for (double v : gamma) g_mean += v;
  g_mean /= static_cast<double>(n);
  double g_scale = 0;
  for (double v : gamma) g_scale = std::max(g_scale, std::abs(v - g_mean));
  if (!(g_scale > 0) || !std::isfinite(g_scale)) {
    fit.note = "γ_N is constant over the window: no arctan transient to fit";
    return fit;
  }
  Eigen::VectorXd t(n), g(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    t[i] = (cycle[i] - n0) / length;
    g[i] = (gamma[i] - g_mean) / g_scale;
  }
  // Variable projection on a (B, C) grid, then a local polish from the three best grid points.
  struct Start {
    double sse;
    Eigen::Vector4d p;
  };
  std::vector<Start> starts;
  for (int k = 0; k < 31; ++k) {
    const double B = 0.1 * std::pow(1000.0, k / 30.0);
    for (int j = 0; j <= 40; ++j) {
      const double C = -10.0 + 0.5 * j;
      double A = 0, D = 0;
      const double s = project(t, g, B, C, A, D);
      if (std::isfinite(s)) starts.push_back({s, Eigen::Vector4d(A, B, C, D)});
    }
  }
  std::partial_sort(starts.begin(), starts.begin() + std::min<std::size_t>(3, starts.size()),
                    starts.end(), [](const Start& x, const Start& y) { return x.sse < y.sse; });
  double best_sse = kInf;
  Eigen::Vector4d best = starts.front().p;
  for (std::size_t k = 0; k < std::min<std::size_t>(3, starts.size()); ++k) {
    double s = 0;
    const Eigen::Vector4d p = polish(t, g, starts[k].p, s);
    if (s < best_sse) best_sse = s, best = p;
  }
  if (best[1] < 0) best.head<3>() = -best.head<3>();  // a atan(−u) = −a atan(u)
  // Back to cycles and strains: B t + C = (B/L) N + C − B N_0 / L.
  fit.a = best[0] * g_scale;
  fit.b = best[1] / length;
  fit.c = best[2] - best[1] * n0 / length;
  fit.d = best[3] * g_scale + g_mean;
  fit.rms = std::sqrt(best_sse / static_cast<double>(n)) * g_scale;
  const double range = std::abs(gamma.back() - gamma.front());
  fit.rms_relative = range > 0 ? fit.rms / range : kInf;
  fit.fitted =
      std::isfinite(fit.a) && std::isfinite(fit.b) && std::isfinite(fit.c) && std::isfinite(fit.d);
  if (!fit.fitted) fit.note = "the least-squares fit did not converge to finite values";
  return fit;
}

}  // namespace shakedown::calibration
