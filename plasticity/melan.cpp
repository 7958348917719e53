#include "plasticity/melan.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <vector>
#include "common/error.hpp"

namespace shakedown::plasticity {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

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

  // The driving variable x = q (or q/p) is one-dimensional, so the smallest ball holding
  // the cycle's samples is the interval [x_min, x_max].
  std::vector<double> x(times.size());
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double p = path.p.value(times[i]), q = path.q.value(times[i]);
    if (model.form == SurfaceForm::stress_ratio && !(p > 0.0))
      throw Error(fmt::format(
          "melan_check: p = {} at t = {} must be > 0 for the stress_ratio form (x = q/p)", p,
          times[i]));
    x[i] = material.driving(p, q);
    if (!std::isfinite(x[i]))
      throw Error(fmt::format("melan_check: the driving variable at t = {} is {} (not finite)",
                              times[i], x[i]));
  }

  MelanResult r;
  r.samples = static_cast<int>(times.size());
  const auto [lowest, highest] = std::minmax_element(x.begin(), x.end());
  r.x_min = *lowest;
  r.x_max = *highest;
  r.radius = 0.5 * (r.x_max - r.x_min);
  r.centre = 0.5 * (r.x_max + r.x_min);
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
      const double threshold = material.threshold.empty() ? 0.0 : material.threshold[j];
      const double saturation = threshold + 1.0 / (zj * cj);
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

  // The settled loops: element j slides both ways when the half range exceeds R_j, its centre
  // then between x_min + R_j and x_max − R_j, and the recall's share of each half cycle
  // cancels only where φ_j at those ends does.
  r.ratchet_free = true;
  r.threshold_margin = kInf;
  const double outer_scale = material.radius.back();
  for (int j = 0; j < model.size(); ++j) {
    const double rj = material.radius[j], cj = material.compliance[j],
                 zj = faded * material.recall[j];
    if (!(zj > 0.0 && cj > 0.0 && std::isfinite(cj)) || !(r.radius > rj)) continue;
    const double a = material.threshold.empty() ? 0.0 : material.threshold[j];
    const double low = r.x_min + rj, high = r.x_max - rj;
    r.threshold_margin = std::min(r.threshold_margin, a - std::max(std::abs(low), std::abs(high)));
    if (std::abs(Material::recalled(low, a) + Material::recalled(high, a)) >
        options.tolerance * outer_scale)
      r.ratchet_free = false;
  }

  if (max_abs >= r.outer_limit * (1.0 - options.tolerance)) {
    r.ratchet_free = false;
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

}  // namespace shakedown::plasticity
