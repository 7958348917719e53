#include "plasticity/shakedown.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <list>
#include <map>
#include <numeric>
#include <random>

#include "common/error.hpp"

namespace shakedown::plasticity {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMaxDecades = 16.0;

// ---------------------------------------------------------------------------------------
// Welzl / Gärtner move-to-front. One ball is kept for all recursion levels: after a
// recursive call returns, the ball it left is the correct ball of the current level (the
// smallest ball through the support and the points scanned so far), as in Gärtner's
// Miniball. std::list keeps the outer levels' end iterators valid while points move.
class MebSolver {
 public:
  explicit MebSolver(const Eigen::MatrixXd& points)
      : points_(points), dim_(static_cast<int>(points.rows())) {
    // Welzl's expected O(N) needs the points in random order: sampled paths arrive sorted
    // along the curve, which makes the recursion quadratic. A fixed seed keeps it
    // deterministic.
    std::vector<int> order(static_cast<std::size_t>(points.cols()));
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937(20261214u));
    order_.assign(order.begin(), order.end());
    const Eigen::VectorXd extent = points.rowwise().maxCoeff() - points.rowwise().minCoeff();
    // Points within this squared distance of the boundary count as inside: rounding in the
    // circumcentre solve must not send the recursion after points already on the sphere.
    slack_ = 1e-13 * std::max(extent.squaredNorm(), std::numeric_limits<double>::min());
    centre_ = Eigen::VectorXd::Zero(dim_);
  }

  Ball solve() {
    move_to_front(order_.end());
    Ball b;
    b.centre = centre_;
    b.radius = std::sqrt(std::max(radius2_, 0.0));
    b.support = support_size_;
    return b;
  }

 private:
  void ball_through_support() {
    const std::size_t m = support_.size();
    support_size_ = static_cast<int>(m);
    if (m == 0) {
      radius2_ = -1.0;  // the empty ball: every point is outside
      return;
    }
    const Eigen::VectorXd p0 = points_.col(support_[0]);
    if (m == 1) {
      centre_ = p0;
      radius2_ = 0.0;
      return;
    }
    // Centre c = p0 + A λ in the affine hull of the support, equidistant from all of it:
    // 2 (p_i − p0)·(c − p0) = |p_i − p0|²  ⇔  (AᵀA) λ = diag(AᵀA) / 2.
    Eigen::MatrixXd a(dim_, static_cast<Eigen::Index>(m - 1));
    for (std::size_t i = 1; i < m; ++i)
      a.col(static_cast<Eigen::Index>(i - 1)) = points_.col(support_[i]) - p0;
    const Eigen::MatrixXd gram = a.transpose() * a;
    const Eigen::VectorXd rhs = 0.5 * gram.diagonal();
    // Complete orthogonal decomposition: a support that is affinely dependent up to rounding
    // still gives the minimum-norm (smallest) solution instead of a blow-up.
    const Eigen::VectorXd lambda = gram.completeOrthogonalDecomposition().solve(rhs);
    centre_ = p0 + a * lambda;
    radius2_ = 0.0;
    for (int s : support_) radius2_ = std::max(radius2_, (points_.col(s) - centre_).squaredNorm());
  }

  [[nodiscard]] bool outside(int i) const {
    if (radius2_ < 0.0) return true;
    return (points_.col(i) - centre_).squaredNorm() > radius2_ + slack_;
  }

  void move_to_front(std::list<int>::iterator end) {
    ball_through_support();
    if (static_cast<int>(support_.size()) == dim_ + 1) return;
    for (auto it = order_.begin(); it != end;) {
      auto next = std::next(it);
      if (outside(*it)) {
        support_.push_back(*it);
        move_to_front(it);
        support_.pop_back();
        order_.splice(order_.begin(), order_, it);
      }
      it = next;
    }
  }

  const Eigen::MatrixXd& points_;
  int dim_;
  std::list<int> order_;
  std::vector<int> support_;
  Eigen::VectorXd centre_;
  double radius2_ = -1.0;
  double slack_ = 0.0;
  int support_size_ = 0;
};

double decades(double value, double threshold) {
  if (!(value > 0.0)) return kMaxDecades;
  return std::min(kMaxDecades, std::abs(std::log10(value / threshold)));
}

void check_classify_options(const ClassifyOptions& o) {
  auto positive = [](double v, const char* name, const char* range) {
    if (!(std::isfinite(v) && v > 0.0))
      throw Error(fmt::format("classify option {} = {} must be finite and {}", name, v, range));
  };
  positive(o.elastic_tolerance, "elastic_tolerance", "> 0");
  positive(o.dissipation_threshold, "dissipation_threshold", "> 0");
  positive(o.ratchet_threshold, "ratchet_threshold", "> 0");
  positive(o.convergence_tolerance, "convergence_tolerance", "> 0");
  if (o.skip_cycles < 0)
    throw Error(fmt::format("classify option skip_cycles = {} must be >= 0", o.skip_cycles));
}

}  // namespace

// ---------------------------------------------------------------------------------------

Ball minimum_enclosing_ball(const Eigen::MatrixXd& points) {
  if (points.rows() < 1 || points.cols() < 1)
    throw Error(fmt::format(
        "minimum_enclosing_ball: points must be a d x N matrix with d >= 1 and N >= 1 (got {} x "
        "{})",
        points.rows(), points.cols()));
  if (!points.allFinite())
    throw Error("minimum_enclosing_ball: every coordinate of the points must be finite");
  return MebSolver(points).solve();
}

// ---------------------------------------------------------------------------------------

std::string to_string(MelanVerdict verdict) {
  switch (verdict) {
    case MelanVerdict::elastic_shakedown:
      return "elastic shakedown guaranteed";
    case MelanVerdict::not_guaranteed:
      return "elastic shakedown not guaranteed";
    case MelanVerdict::failure:
      return "failure surface reached";
  }
  return "unknown";
}

MelanResult melan_check(const ModelParameters& model, const LoadPath& path,
                        const MelanOptions& options) {
  validate(model);
  if (path.p.control != Control::stress || path.q.control != Control::stress)
    throw Error(
        "melan_check: both path components (p and q) must be stress-controlled; a "
        "strain-controlled path has no stress cycle known in advance");
  if (options.samples_per_cycle < 2)
    throw Error(
        fmt::format("melan_check: samples_per_cycle = {} must be >= 2", options.samples_per_cycle));
  if (options.cycle < 1 || options.cycle > path.cycles)
    throw Error(fmt::format("melan_check: cycle = {} must be in 1 .. {} (the path's cycles)",
                            options.cycle, path.cycles));
  if (!(std::isfinite(options.tolerance) && options.tolerance >= 0.0 && options.tolerance < 1e-3))
    throw Error(fmt::format("melan_check: tolerance = {} must be in [0, 1e-3)", options.tolerance));

  const Material material(model);
  const double period = path.period;
  const double t0 = (options.cycle - 1) * period, t1 = options.cycle * period;
  std::vector<double> times;
  const int n = options.samples_per_cycle;
  times.reserve(static_cast<std::size_t>(n) + 8);
  for (int i = 0; i <= n; ++i) times.push_back(t0 + period * static_cast<double>(i) / n);
  // Breakpoints hold the extremes of cosine channels (half periods) and of tables (knots).
  for (double t : path.breakpoints())
    if (t >= t0 && t <= t1) times.push_back(t);
  std::sort(times.begin(), times.end());

  Eigen::MatrixXd x(1, static_cast<Eigen::Index>(times.size()));
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double p = path.p.value(times[i]), q = path.q.value(times[i]);
    if (model.form == SurfaceForm::stress_ratio && !(p > 0.0))
      throw Error(fmt::format(
          "melan_check: p = {} at t = {} must be > 0 for the stress_ratio form (x = q/p)", p,
          times[i]));
    x(0, static_cast<Eigen::Index>(i)) = material.driving(p, q);
  }

  MelanResult r;
  r.samples = static_cast<int>(times.size());
  const Ball ball = minimum_enclosing_ball(x);
  r.radius = ball.radius;
  r.centre = ball.centre(0);
  r.x_min = x.minCoeff();
  r.x_max = x.maxCoeff();
  const double r1 = material.radius.front();
  r.margin = r1 - r.radius;

  // The outer structure: element j slides when |x − α_j| = R_j, so |α_1 − α_j| ≤ R_j − R_1;
  // a failure surface never moves (α_n = 0) and recall keeps |α_j| < 1/(ζ_j c_j).
  // Fading recall (docs/plasticity.md §6): a state that stays elastic stops accumulating κ,
  // so the recall of a shaken-down state is whatever it faded to; the check asks for the
  // state after the fading, ζ_j → r ζ_j⁰ (r = 0: no recall bound at all). Densification:
  // radii only grow, so the virgin radii used here give a guarantee that holds for ever.
  const double faded = model.recall_fading.on() ? model.recall_fading.floor : 1.0;
  r.backstress_bound = kInf;
  r.outer_limit = kInf;
  for (int j = 0; j < model.size(); ++j) {
    const double rj = material.radius[j], cj = material.compliance[j],
                 zj = faded * material.recall[j];
    if (std::isinf(cj)) {
      r.backstress_bound = std::min(r.backstress_bound, rj - r1);
      r.outer_limit = std::min(r.outer_limit, rj);
    } else if (zj > 0.0 && cj > 0.0) {
      const double saturation = 1.0 / (zj * cj);
      r.backstress_bound = std::min(r.backstress_bound, rj - r1 + saturation);
      r.outer_limit = std::min(r.outer_limit, rj + saturation);
    }
  }
  r.alpha_min = std::max(r.x_max - r1, -r.backstress_bound);
  r.alpha_max = std::min(r.x_min + r1, r.backstress_bound);
  const double slack = options.tolerance * r1;
  const bool admissible = r.alpha_min <= r.alpha_max + 2.0 * slack;
  r.backstress = admissible ? std::clamp(r.centre, std::min(r.alpha_min, r.alpha_max),
                                         std::max(r.alpha_min, r.alpha_max))
                            : kNaN;
  const double max_abs = std::max(std::abs(r.x_min), std::abs(r.x_max));
  r.elastic_from_virgin = max_abs <= r1 + slack;

  if (max_abs >= r.outer_limit * (1.0 - options.tolerance)) {
    r.verdict = MelanVerdict::failure;
    r.explanation = fmt::format(
        "max |x| = {:.6g} over cycle {} reaches the largest |x| the surfaces can carry, {:.6g} "
        "(failure surface or saturated recall): incremental collapse",
        max_abs, options.cycle, r.outer_limit);
  } else if (r.margin >= -slack && admissible) {
    r.verdict = MelanVerdict::elastic_shakedown;
    r.explanation = fmt::format(
        "x stays in [{:.6g}, {:.6g}] (half range {:.6g} <= R_1 = {:.6g}, margin {:.3g}); the "
        "fixed backstress alpha_1 = {:.6g} (admissible {:.6g} .. {:.6g}, |alpha_1| <= {:.6g}) "
        "keeps the cycle elastic: elastic shakedown guaranteed",
        r.x_min, r.x_max, r.radius, r1, r.margin, r.backstress, r.alpha_min, r.alpha_max,
        r.backstress_bound);
  } else {
    r.verdict = MelanVerdict::not_guaranteed;
    r.explanation =
        r.margin < -slack
            ? fmt::format(
                  "x spans [{:.6g}, {:.6g}], half range {:.6g} > R_1 = {:.6g} (margin {:.3g}): "
                  "no fixed backstress keeps the cycle elastic",
                  r.x_min, r.x_max, r.radius, r1, r.margin)
            : fmt::format(
                  "the backstresses that keep the cycle elastic, {:.6g} .. {:.6g}, all exceed "
                  "the admissible |alpha_1| <= {:.6g}",
                  std::max(r.x_max - r1, 0.0), r.x_min + r1, r.backstress_bound);
  }
  return r;
}

// ---------------------------------------------------------------------------------------

std::string to_string(Regime regime) {
  switch (regime) {
    case Regime::elastic:
      return "elastic";
    case Regime::elastic_shakedown:
      return "elastic shakedown";
    case Regime::plastic_shakedown:
      return "plastic shakedown";
    case Regime::ratcheting:
      return "ratcheting";
    case Regime::incremental_collapse:
      return "incremental collapse";
    case Regime::undetermined:
      return "undetermined";
  }
  return "unknown";
}

SeriesFit fit_series_limit(std::string name, std::string unit, std::vector<double> values,
                           int first_cycle, double resolution, double scale,
                           double convergence_tolerance) {
  SeriesFit f;
  f.name = std::move(name);
  f.unit = std::move(unit);
  f.values = std::move(values);
  f.first_cycle = first_cycle;
  const auto& v = f.values;
  const std::size_t n = v.size();
  auto converged = [&](double limit, double u) {
    return u <= convergence_tolerance * std::max(std::abs(limit), scale);
  };
  if (n == 0) {
    f.limit = kNaN;
    f.uncertainty = kInf;
    f.method = "none";
    return f;
  }
  const double last = v[n - 1];
  if (n == 1) {
    f.limit = last;
    f.uncertainty = std::abs(last);
    f.method = "last value";
    return f;
  }
  auto diff = [&](std::size_t k) { return v[k] - v[k - 1]; };  // Δ at index k ≥ 1
  const double d2 = diff(n - 1);
  if (n == 2) {
    f.limit = last;
    f.uncertainty = std::abs(d2);
    f.converged = std::abs(d2) <= resolution;
    f.method = f.converged ? "constant" : "last value";
    return f;
  }
  const double d1 = diff(n - 2);
  f.ratio = d1 == 0.0 ? kInf : d2 / d1;
  if (std::abs(d2) <= resolution && std::abs(d1) <= resolution) {
    f.limit = last;
    f.uncertainty = std::max(std::abs(d1), std::abs(d2));
    f.ratio = 0.0;
    f.method = "constant";
    f.converged = true;
    return f;
  }
  // Growth: the last four differences all push |s| up and do not shrink, by at least 0.1 %
  // of |s| per cycle, far above integration noise (which has no such order).
  if (n >= 5) {
    const double sign = last >= 0.0 ? 1.0 : -1.0;
    bool growing = sign * d2 >= 1e-3 * std::abs(last) && std::abs(d2) > resolution;
    for (std::size_t k = n - 1; growing && k > n - 4; --k)
      growing = sign * diff(k - 1) > 0.0 && sign * diff(k) >= sign * diff(k - 1);
    if (growing) {
      f.limit = last;
      f.uncertainty = kInf;
      f.method = "last value";
      f.diverging = true;
      return f;
    }
  }
  // Aitken Δ² on the triple ending at index k: s_∞ ≈ s_k + Δ_k ρ/(1 − ρ), ρ = Δ_k/Δ_{k−1}.
  auto rho_at = [&](std::size_t k) {
    const double a = diff(k - 1);
    return a == 0.0 ? kInf : diff(k) / a;
  };
  auto aitken = [&](std::size_t k) -> std::optional<double> {
    const double rho = rho_at(k);
    if (!(std::abs(rho) < 1.0 - 1e-12)) return std::nullopt;
    return v[k] + diff(k) * rho / (1.0 - rho);
  };
  // Geometric only if consecutive ratios agree (to 0.1): integration noise gives random
  // ratios, and Aitken with a ratio near 1 would amplify it a hundredfold.
  const bool geometric =
      std::abs(f.ratio) < 1.0 - 1e-12 && (n < 4 || std::abs(rho_at(n - 2) - f.ratio) <= 0.1);
  if (geometric) {
    const double a_last = *aitken(n - 1);
    f.limit = a_last;
    // Error of the extrapolation from how the Aitken estimates themselves settle: for a
    // geometric series they agree to rounding; for a slower (power-law) approach they drift
    // and the drift, summed as a geometric tail and doubled (a 1/N² approach leaves 1.5 × the
    // summed drift), bounds the remaining error. With too few estimates, or estimates that
    // do not settle, 10 % of the extrapolation distance.
    double u = 0.1 * std::abs(a_last - last);
    if (n >= 5) {
      const std::optional<double> a1 = aitken(n - 2), a2 = aitken(n - 3);
      if (a1 && a2) {
        const double e2 = a_last - *a1, e1 = *a1 - *a2;
        if (std::max(std::abs(e1), std::abs(e2)) <= resolution)
          u = std::abs(e2);
        else if (std::abs(e2) < std::abs(e1))
          u = 2.0 * std::abs(e2) / (1.0 - std::abs(e2 / e1));
      }
    }
    f.uncertainty = u;
    f.method = "aitken";
    f.converged = converged(f.limit, u);
    return f;
  }
  // Neither settled nor geometric nor growing: scatter about a level (integration noise,
  // DEM-like wandering). The mean of the last (up to) 8 values, ± their largest deviation.
  const std::size_t k = std::min<std::size_t>(n, 8);
  double mean = 0.0;
  for (std::size_t i = n - k; i < n; ++i) mean += v[i];
  mean /= static_cast<double>(k);
  double spread = 0.0;
  for (std::size_t i = n - k; i < n; ++i) spread = std::max(spread, std::abs(v[i] - mean));
  f.limit = mean;
  f.uncertainty = spread;
  f.method = "mean";
  f.converged = converged(mean, spread);
  return f;
}

ShakedownClassification classify_response(const Response& response,
                                          const ClassifyOptions& options) {
  check_classify_options(options);
  ShakedownClassification c;
  c.status = response.status;
  const Table& t = response.cycles;
  const std::size_t n = t.rows();
  c.cycles = static_cast<int>(n);

  // --- the per-cycle series -------------------------------------------------------------
  if (n > 0) {
    const auto& dissipation =
        t.has_column("dissipation") ? t.values("dissipation") : t.values("loop_dissipation_total");
    const auto& loading = t.values("loading_work");
    const auto& resilient = t.values("resilient_strain");
    const auto& modulus = t.values("resilient_modulus");
    const auto& dgamma = t.values("dgamma_dN");
    const auto& deps_v = t.values("deps_v_dN");

    std::vector<double> work(n), resil(n);
    double work_max = 0.0, resil_max = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = std::isfinite(resilient[i]) ? std::abs(resilient[i]) : 0.0;
      const double q_range = std::isfinite(modulus[i]) ? std::abs(modulus[i]) * r : 0.0;
      work[i] = std::max(std::isfinite(loading[i]) ? std::abs(loading[i]) : 0.0, 0.5 * q_range * r);
      resil[i] = r;
      work_max = std::max(work_max, work[i]);
      resil_max = std::max(resil_max, r);
    }
    // A cycle with no loading work or no resilient strain is normalised by the largest of
    // the run (and by 1 if the whole run has none).
    if (work_max == 0.0) work_max = 1.0;
    if (resil_max == 0.0) resil_max = 1.0;
    std::vector<double> ratio_d(n), ratio_r(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double w = work[i] > 0.0 ? work[i] : work_max;
      const double r = resil[i] > 0.0 ? resil[i] : resil_max;
      ratio_d[i] = dissipation[i] / w;
      ratio_r[i] = std::hypot(dgamma[i], deps_v[i]) / r;
      c.total_dissipation += dissipation[i];
      c.total_loading_work += work[i];
    }
    c.resilient_strain = resil[n - 1];

    const std::size_t skip =
        n >= static_cast<std::size_t>(options.skip_cycles) + 3 ? options.skip_cycles : 0;
    auto tail = [&](const std::vector<double>& s) {
      return std::vector<double>(s.begin() + static_cast<std::ptrdiff_t>(skip), s.end());
    };
    const int first = static_cast<int>(skip) + 1;
    const double td = options.dissipation_threshold, tr = options.ratchet_threshold;
    const double conv = options.convergence_tolerance;
    // Differences 1000 times below a threshold cannot change a decision: they count as 0.
    const double w_last = work[n - 1] > 0.0 ? work[n - 1] : work_max;
    const double r_last = resil[n - 1] > 0.0 ? resil[n - 1] : resil_max;
    c.dissipation = fit_series_limit(
        "dissipation",
        response.cycles
            .column(t.has_column("dissipation") ? "dissipation" : "loop_dissipation_total")
            .unit,
        tail(dissipation), first, 1e-3 * td * w_last, td * w_last, conv);
    c.dissipation_ratio =
        fit_series_limit("dissipation_ratio", "1", tail(ratio_d), first, 1e-3 * td, td, conv);
    c.gamma_rate = fit_series_limit("dgamma_dN", "1", tail(dgamma), first, 1e-3 * tr * r_last,
                                    tr * r_last, conv);
    c.eps_v_rate = fit_series_limit("deps_v_dN", "1", tail(deps_v), first, 1e-3 * tr * r_last,
                                    tr * r_last, conv);
    c.ratchet_ratio =
        fit_series_limit("ratchet_ratio", "1", tail(ratio_r), first, 1e-3 * tr, tr, conv);
  }

  // --- the verdict ----------------------------------------------------------------------
  // A run stopped by the strain cap at a steady, non-growing ratchet rate is ratcheting:
  // constant-rate accumulation reaches any cap given enough cycles, and calling it collapse
  // would make the collapse limit depend on the cycle count.
  if (response.status == RunStatus::collapse && response.strain_limit && n >= 4 &&
      !c.ratchet_ratio.diverging && std::isfinite(c.ratchet_ratio.limit) &&
      c.ratchet_ratio.limit > options.ratchet_threshold) {
    c.regime = Regime::ratcheting;
    c.clear = c.ratchet_ratio.converged;
    c.confidence =
        std::min(kMaxDecades, std::log10(c.ratchet_ratio.limit / options.ratchet_threshold));
    c.reason = fmt::format(
        "steady ratcheting, {:.4g} per cycle (ratchet ratio {:.4g}), until the strain reached "
        "the run's collapse_strain cap after {} cycles: {}",
        c.gamma_rate.limit, c.ratchet_ratio.limit, response.cycles_done, response.message);
    return c;
  }
  if (response.status == RunStatus::collapse) {
    c.regime = Regime::incremental_collapse;
    c.clear = true;
    c.confidence = kMaxDecades;
    c.reason = fmt::format("the run collapsed after {} cycles: {}", response.cycles_done,
                           response.message);
    return c;
  }
  if (response.status != RunStatus::complete || n == 0) {
    c.regime = Regime::undetermined;
    c.reason = n == 0 ? fmt::format("the run produced no complete cycle: {}", response.message)
                      : fmt::format("the run did not complete: {}", response.message);
    return c;
  }

  const double td = options.dissipation_threshold, tr = options.ratchet_threshold;
  const double elastic_ratio =
      c.total_loading_work > 0.0 ? std::abs(c.total_dissipation) / c.total_loading_work : 0.0;
  const State& s = response.final_state;
  const double plastic_strain = std::hypot(s.gamma_p, s.eps_v_p);
  const double strain_scale = c.resilient_strain > 0.0 ? c.resilient_strain : 1.0;
  if (elastic_ratio <= options.elastic_tolerance &&
      plastic_strain <= options.elastic_tolerance * strain_scale) {
    c.regime = Regime::elastic;
    c.clear = true;
    c.confidence = std::min(decades(elastic_ratio, options.elastic_tolerance),
                            decades(plastic_strain / strain_scale, options.elastic_tolerance));
    c.reason = fmt::format(
        "no plastic flow: total dissipation / loading work = {:.3g} <= {:.3g} over {} cycles",
        elastic_ratio, options.elastic_tolerance, n);
    return c;
  }

  const SeriesFit& r = c.ratchet_ratio;
  const SeriesFit& d = c.dissipation_ratio;
  if (r.diverging && r.limit > tr) {
    c.regime = Regime::incremental_collapse;
    c.clear = false;  // confirmed only by a longer run that collapses or keeps growing
    c.confidence = decades(r.limit, tr);
    c.reason = fmt::format(
        "the strain per cycle keeps growing (ratchet ratio {:.4g}, last ratio of differences "
        "{:.4g} >= 1) after {} cycles",
        r.limit, r.ratio, n);
    return c;
  }
  if (r.limit > tr) {
    c.regime = Regime::ratcheting;
    c.clear = r.limit - r.uncertainty > tr;
    c.confidence = decades(r.limit, tr);
    c.reason = fmt::format(
        "strain per cycle tends to dgamma = {:.6g} (+- {:.2g}), {:.4g} x the resilient strain > "
        "{:.3g}",
        c.gamma_rate.limit, c.gamma_rate.uncertainty, r.limit, tr);
    return c;
  }
  const bool ratchet_clear = r.limit + r.uncertainty <= tr;
  const bool dissipation_clear =
      !d.diverging && (d.limit > td ? d.limit - d.uncertainty > td : d.limit + d.uncertainty <= td);
  c.clear = ratchet_clear && dissipation_clear;
  c.confidence = std::min(decades(r.limit, tr), decades(d.limit, td));
  if (d.limit > td) {
    c.regime = Regime::plastic_shakedown;
    c.reason = fmt::format(
        "closed dissipating loops: dissipation per cycle tends to {:.6g} ({:.4g} x loading work "
        "> {:.3g}) while the strain per cycle tends to {:.3g} x the resilient strain",
        c.dissipation.limit, d.limit, td, r.limit);
  } else {
    c.regime = Regime::elastic_shakedown;
    c.reason = fmt::format(
        "dissipation per cycle dies out ({:.3g} x loading work <= {:.3g}) after a total of "
        "{:.6g}; strain per cycle tends to {:.3g} x the resilient strain",
        d.limit, td, c.total_dissipation, r.limit);
  }
  return c;
}

// ---------------------------------------------------------------------------------------

Integrator choose_integrator(const ModelParameters& model, const LoadPath& path,
                             const RunOptions& options) {
  if (options.integrator) return *options.integrator;
  std::string why;
  return exact_supports(model, path, &why) ? Integrator::exact : Integrator::cvode_bdf;
}

ClassifiedRun run_until_classified(const ModelParameters& model, const LoadPath& path_shape,
                                   const RunOptions& options) {
  if (options.first_cycles < 3)
    throw Error(fmt::format("run option first_cycles = {} must be >= 3", options.first_cycles));
  if (options.max_cycles < options.first_cycles)
    throw Error(fmt::format("run option max_cycles = {} must be >= first_cycles = {}",
                            options.max_cycles, options.first_cycles));
  if (!(std::isfinite(options.noise_factor) && options.noise_factor >= 0.0))
    throw Error(
        fmt::format("run option noise_factor = {} must be finite and >= 0", options.noise_factor));
  check_classify_options(options.classify);

  ClassifiedRun out;
  out.integrator = choose_integrator(model, path_shape, options);
  IntegrationOptions integration = options.integration;
  integration.integrator = out.integrator;
  ClassifyOptions classify = options.classify;
  if (out.integrator != Integrator::exact) {
    const double floor = options.noise_factor * integration.relative_tolerance;
    classify.dissipation_threshold = std::max(classify.dissipation_threshold, floor);
    classify.ratchet_threshold = std::max(classify.ratchet_threshold, floor);
  }
  int cycles = options.first_cycles;
  for (;;) {
    LoadPath path = path_shape;
    path.cycles = cycles;
    out.response = simulate(model, path, integration);
    ++out.runs;
    out.cycles_simulated += out.response.cycles_done;
    out.wall_seconds += out.response.wall_seconds;
    out.classification = classify_response(out.response, classify);
    if (out.classification.clear || !out.response.complete() || cycles >= options.max_cycles) break;
    cycles = static_cast<int>(std::min<long>(2L * cycles, options.max_cycles));
  }
  return out;
}

// ---------------------------------------------------------------------------------------

std::string to_string(LimitLocation location) {
  switch (location) {
    case LimitLocation::inside:
      return "inside the range";
    case LimitLocation::below_range:
      return "below the range";
    case LimitLocation::above_range:
      return "above the range";
  }
  return "unknown";
}

namespace {

// Bisection of log Δσ on a monotone predicate "rank(Δσ) > k", over evaluations cached by
// amplitude so that every bracket reuses all earlier ones.
template <typename Rank>
LimitBracket bisect(const std::string& name, std::map<double, int>& ranks, int k,
                    double relative_tolerance, const Rank& evaluate) {
  LimitBracket b;
  b.name = name;
  for (;;) {
    auto hi = std::find_if(ranks.begin(), ranks.end(), [&](const auto& e) { return e.second > k; });
    if (hi == ranks.end()) {
      b.location = LimitLocation::above_range;
      b.low = ranks.rbegin()->first;
      b.high = kInf;
      b.estimate = b.low;
      return b;
    }
    if (hi == ranks.begin()) {
      b.location = LimitLocation::below_range;
      b.low = 0.0;
      b.high = hi->first;
      b.estimate = b.high;
      return b;
    }
    // The largest amplitude below `hi` whose rank is ≤ k (the one just before, if the
    // ranks are monotone).
    auto lo = std::prev(hi);
    while (lo != ranks.begin() && lo->second > k) --lo;
    if (hi->first / lo->first - 1.0 <= relative_tolerance) {
      b.location = LimitLocation::inside;
      b.low = lo->first;
      b.high = hi->first;
      b.estimate = std::sqrt(b.low * b.high);
      return b;
    }
    const double mid = std::sqrt(lo->first * hi->first);
    ranks[mid] = evaluate(mid);
    ++b.runs;
  }
}

}  // namespace

ShakedownLimits find_limits(const ModelParameters& model, double p0, double period,
                            const LimitOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  validate(model);
  if (!(std::isfinite(p0) && p0 > 0.0))
    throw Error(fmt::format("find_limits: p0 = {} must be finite and > 0", p0));
  if (!(std::isfinite(period) && period > 0.0))
    throw Error(fmt::format("find_limits: period = {} must be finite and > 0", period));
  const double a_min = options.amplitude_min, a_max = options.amplitude_max;
  if (!(std::isfinite(a_min) && std::isfinite(a_max) && a_min > 0.0 && a_max > a_min))
    throw Error(
        fmt::format("find_limits: the amplitude range [{}, {}] must satisfy 0 < amplitude_min < "
                    "amplitude_max < inf",
                    a_min, a_max));
  // Below ~1e-12 the geometric midpoint can round onto an end of the bracket.
  if (!(options.relative_tolerance >= 1e-12 && options.relative_tolerance < 1.0))
    throw Error(fmt::format("find_limits: relative_tolerance = {} must be in [1e-12, 1)",
                            options.relative_tolerance));
  if (options.scan_per_decade < 1)
    throw Error(
        fmt::format("find_limits: scan_per_decade = {} must be >= 1", options.scan_per_decade));

  ShakedownLimits limits;
  RunOptions run = options.run;
  // One integrator for the whole search, so that the regimes are comparable.
  run.integrator = choose_integrator(model, cyclic_biaxial_path(p0, a_max, period, 1), run);
  limits.integrator = *run.integrator;

  std::map<double, int> ranks;
  auto evaluate = [&](double amplitude) {
    const ClassifiedRun cr =
        run_until_classified(model, cyclic_biaxial_path(p0, amplitude, period, 1), run);
    const ShakedownClassification& c = cr.classification;
    if (c.regime == Regime::undetermined)
      throw Error(fmt::format("find_limits: the run at amplitude {:.17g} gave no verdict: {}",
                              amplitude, c.reason));
    LimitSample s{amplitude, c.regime, c.clear, c.confidence, cr.runs};
    limits.samples.push_back(s);
    ++limits.evaluations;
    limits.runs += cr.runs;
    if (!c.clear) ++limits.unclear;
    limits.present[static_cast<int>(c.regime)] = true;
    if (options.progress) options.progress(s, limits.evaluations);
    return static_cast<int>(c.regime);
  };

  const double span = std::log10(a_max / a_min);
  const int points = std::max(2, static_cast<int>(std::ceil(span * options.scan_per_decade)) + 1);
  for (int i = 0; i < points; ++i) {
    const double a = i == points - 1 ? a_max : a_min * std::pow(10.0, span * i / (points - 1));
    ranks[a] = evaluate(a);
  }

  const double rtol = options.relative_tolerance;
  limits.elastic = bisect("elastic", ranks, static_cast<int>(Regime::elastic), rtol, evaluate);
  limits.shakedown =
      bisect("shakedown", ranks, static_cast<int>(Regime::elastic_shakedown), rtol, evaluate);
  limits.ratcheting =
      bisect("ratcheting", ranks, static_cast<int>(Regime::plastic_shakedown), rtol, evaluate);
  limits.collapse = bisect("collapse", ranks, static_cast<int>(Regime::ratcheting), rtol, evaluate);
  auto regime_at = [&](double a) {
    auto it = ranks.find(a);
    return it == ranks.end() ? Regime::undetermined : static_cast<Regime>(it->second);
  };
  for (LimitBracket* b :
       {&limits.elastic, &limits.shakedown, &limits.ratcheting, &limits.collapse}) {
    b->below = regime_at(b->low);
    b->above = regime_at(b->high);
  }
  int previous = -1;
  for (const auto& [a, rank] : ranks) {
    if (rank < previous) limits.monotone = false;
    previous = std::max(previous, rank);
  }

  // Melan's limits: melan_check is cheap (no run), bisected the same way on its verdict.
  std::map<double, int> melan;
  auto melan_rank = [&](double amplitude) {
    return static_cast<int>(
        melan_check(model, cyclic_biaxial_path(p0, amplitude, period, 1), options.melan).verdict);
  };
  melan[a_min] = melan_rank(a_min);
  melan[a_max] = melan_rank(a_max);
  limits.melan_shakedown =
      bisect("melan shakedown", melan, static_cast<int>(MelanVerdict::elastic_shakedown), rtol,
             melan_rank);
  limits.melan_failure = bisect("melan failure", melan,
                                static_cast<int>(MelanVerdict::not_guaranteed), rtol, melan_rank);
  auto melan_regime = [&](double a) {
    auto it = melan.find(a);
    if (it == melan.end()) return Regime::undetermined;
    switch (static_cast<MelanVerdict>(it->second)) {
      case MelanVerdict::elastic_shakedown:
        return Regime::elastic_shakedown;
      case MelanVerdict::not_guaranteed:
        return Regime::plastic_shakedown;  // "or worse": Melan cannot tell them apart
      case MelanVerdict::failure:
        return Regime::incremental_collapse;
    }
    return Regime::undetermined;
  };
  for (LimitBracket* b : {&limits.melan_shakedown, &limits.melan_failure}) {
    b->below = melan_regime(b->low);
    b->above = melan_regime(b->high);
  }
  limits.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return limits;
}

}  // namespace shakedown::plasticity
