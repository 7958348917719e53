#include "calibration/onset_estimate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "common/error.hpp"

namespace shakedown::calibration {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The runs at one amplitude: n trials, k of them beyond, at x = ln Δσ.
struct Group {
  double x = 0.0;
  int n = 0, k = 0;
};

/// ln Φ(η) and the inverse Mills ratio λ(η) = φ(η)/Φ(η).
struct NormalTail {
  double log_cdf, mills;
};
NormalTail normal_tail(double eta) {
  if (eta > -30.0) {
    const double cdf = 0.5 * std::erfc(-eta / std::numbers::sqrt2);
    const double pdf = std::exp(-0.5 * eta * eta) / std::sqrt(2.0 * std::numbers::pi);
    return {std::log(cdf), pdf / cdf};
  }
  // Far in the lower tail erfc underflows: Φ(η) = φ(η)/(−η) · (1 − η⁻² + 3η⁻⁴ − 15η⁻⁶ + …),
  // whose next term is below 2e-10 here.
  const double z2 = 1.0 / (eta * eta);
  const double series = 1.0 - z2 + 3.0 * z2 * z2 - 15.0 * z2 * z2 * z2;
  return {
      -0.5 * eta * eta - std::log(-eta) - 0.5 * std::log(2.0 * std::numbers::pi) + std::log(series),
      -eta / series};
}

/// A group's log-likelihood at linear predictor η and its first two derivatives in η. The
/// second is negative for every η: the probit likelihood is concave in (α, β).
struct Terms {
  double value = 0.0, first = 0.0, second = 0.0;
};
Terms group_terms(const Group& g, double eta) {
  Terms t;
  if (g.k > 0) {
    const NormalTail up = normal_tail(eta);
    t.value += g.k * up.log_cdf;
    t.first += g.k * up.mills;
    t.second -= g.k * up.mills * (eta + up.mills);
  }
  if (g.n > g.k) {
    const NormalTail down = normal_tail(-eta);
    t.value += (g.n - g.k) * down.log_cdf;
    t.first -= (g.n - g.k) * down.mills;
    t.second -= (g.n - g.k) * down.mills * (down.mills - eta);
  }
  return t;
}

double log_likelihood(const std::vector<Group>& groups, double a, double b, double x0) {
  double sum = 0.0;
  for (const Group& g : groups) sum += group_terms(g, a + b * (g.x - x0)).value;
  return sum;
}

/// The maximum-likelihood fit η = a + b (x − x0), by Newton's method with step halving (every
/// accepted step raises the likelihood); where the Hessian is not negative definite to
/// rounding, a gradient step instead.
struct Fit {
  double a = 0.0, b = 0.0, log_likelihood = -kInf;
  int iterations = 0;
  bool converged = false;
};
Fit fit_probit(const std::vector<Group>& groups, double x0) {
  Fit f;
  f.log_likelihood = log_likelihood(groups, f.a, f.b, x0);
  for (f.iterations = 1; f.iterations <= 200; ++f.iterations) {
    double g0 = 0, g1 = 0, h00 = 0, h01 = 0, h11 = 0;
    for (const Group& g : groups) {
      const double u = g.x - x0;
      const Terms t = group_terms(g, f.a + f.b * u);
      g0 += t.first, g1 += t.first * u;
      h00 += t.second, h01 += t.second * u, h11 += t.second * u * u;
    }
    const double det = h00 * h11 - h01 * h01;
    double da, db;
    if (h00 < 0 && det > 1e-14 * h00 * h11) {
      da = -(h11 * g0 - h01 * g1) / det;
      db = -(h00 * g1 - h01 * g0) / det;
    } else {
      da = g0, db = g1;
    }
    double step = 1.0, next = -kInf;
    for (int halving = 0; halving < 60; ++halving, step *= 0.5) {
      next = log_likelihood(groups, f.a + step * da, f.b + step * db, x0);
      if (next >= f.log_likelihood) break;
    }
    if (!(next >= f.log_likelihood)) break;  // no step raises it: at the optimum to rounding
    f.a += step * da, f.b += step * db;
    const double change = next - f.log_likelihood;
    f.log_likelihood = next;
    if (std::abs(step * da) + std::abs(step * db) < 1e-10 * (1.0 + std::abs(f.a) + std::abs(f.b)) ||
        change < 1e-13 * (1.0 + std::abs(next))) {
      f.converged = true;
      break;
    }
  }
  return f;
}

/// The profile log-likelihood at x50 = ln Δσ₅₀: η = β (x − x50) maximised over β ≥ 0 (a
/// concave function of β), starting from `beta`.
double profile_log_likelihood(const std::vector<Group>& groups, double x50, double beta) {
  const auto value = [&](double b) {
    double sum = 0.0;
    for (const Group& g : groups) sum += group_terms(g, b * (g.x - x50)).value;
    return sum;
  };
  beta = std::max(beta, 0.0);
  double best = value(beta);
  for (int iteration = 0; iteration < 100; ++iteration) {
    double first = 0.0, second = 0.0;
    for (const Group& g : groups) {
      const double d = g.x - x50;
      const Terms t = group_terms(g, beta * d);
      first += t.first * d, second += t.second * d * d;
    }
    if (first == 0.0 || (beta == 0.0 && first < 0.0)) break;
    double step = second < 0.0 ? -first / second : first;
    double next = -kInf, candidate = beta;
    for (int halving = 0; halving < 60; ++halving, step *= 0.5) {
      candidate = std::max(0.0, beta + step);
      next = value(candidate);
      if (next >= best) break;
    }
    if (!(next >= best)) break;
    const double moved = std::abs(candidate - beta);
    const double change = next - best;
    beta = candidate, best = next;
    if (moved < 1e-12 * (1.0 + beta) || change < 1e-14 * (1.0 + std::abs(best))) break;
  }
  return best;
}

/// z with Φ(z) = p, by bisection (p in (0.5, 1)).
double normal_quantile(double p) {
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::numbers::sqrt2) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::string amplitude_text(double x, int digits) {
  return fmt::format("{:.{}g}", x, digits);
}

}  // namespace

std::string to_string(OnsetPlacement placement) {
  switch (placement) {
    case OnsetPlacement::estimated:
      return "estimated";
    case OnsetPlacement::above:
      return "above";
    case OnsetPlacement::below:
      return "below";
    case OnsetPlacement::between:
      return "between";
    case OnsetPlacement::unplaced:
      return "not placed";
  }
  return "unknown";
}

OnsetEstimate estimate_onset(const std::vector<OnsetObservation>& runs,
                             const OnsetEstimateOptions& options) {
  require(!runs.empty(), "onset estimate: no runs given");
  require(options.level > 0.0 && options.level < 1.0,
          fmt::format("onset estimate: level {} is not in (0, 1)", options.level));
  for (const OnsetObservation& r : runs)
    require(std::isfinite(r.amplitude) && r.amplitude > 0.0,
            fmt::format("onset estimate: amplitude {} is not finite and positive", r.amplitude));
  // Sorted and grouped first, so that nothing below depends on the order of the runs.
  std::vector<OnsetObservation> sorted = runs;
  std::sort(sorted.begin(), sorted.end(), [](const OnsetObservation& p, const OnsetObservation& q) {
    return p.amplitude != q.amplitude ? p.amplitude < q.amplitude : p.beyond < q.beyond;
  });
  std::vector<Group> groups;
  std::vector<double> amplitudes;  // of the groups
  for (const OnsetObservation& r : sorted) {
    if (groups.empty() || std::abs(r.amplitude - amplitudes.back()) > 1e-9 * amplitudes.back()) {
      groups.push_back({std::log(r.amplitude), 0, 0});
      amplitudes.push_back(r.amplitude);
    }
    ++groups.back().n;
    groups.back().k += r.beyond ? 1 : 0;
  }

  OnsetEstimate e;
  e.level = options.level;
  const double z = normal_quantile(0.5 * (1.0 + options.level));
  e.chi2_quantile = z * z;
  e.runs = static_cast<int>(runs.size());
  for (const Group& g : groups) e.beyond += g.k;
  e.amplitude_min = amplitudes.front();
  e.amplitude_max = amplitudes.back();
  e.median = kNaN;
  e.spread = kNaN;
  const auto bound = [&](OnsetPlacement p, double low, double high, std::string note) {
    e.placement = p;
    e.low = low;
    e.high = high;
    e.note = std::move(note);
    return e;
  };
  const auto range_text = fmt::format("Δσ = {} … {}", amplitude_text(e.amplitude_min, 4),
                                      amplitude_text(e.amplitude_max, 4));
  if (e.beyond == 0)
    return bound(OnsetPlacement::above, e.amplitude_max, kInf,
                 fmt::format("no run reaches it over {}", range_text));
  if (e.beyond == e.runs)
    return bound(OnsetPlacement::below, 0.0, e.amplitude_min,
                 fmt::format("every run reaches it over {}", range_text));

  // Separation: the largest amplitude with a run short of the boundary against the smallest
  // with a run beyond it.
  std::size_t short_last = 0, beyond_first = groups.size();
  for (std::size_t i = 0; i < groups.size(); ++i) {
    if (groups[i].k < groups[i].n) short_last = i;
    if (groups[i].k > 0 && beyond_first == groups.size()) beyond_first = i;
  }
  if (short_last < beyond_first)
    return bound(OnsetPlacement::between, amplitudes[short_last], amplitudes[beyond_first],
                 fmt::format("the runs are separated: every run short of it lies at Δσ ≤ {}, "
                             "every run beyond it at Δσ ≥ {}, so no slope can be fitted",
                             amplitude_text(amplitudes[short_last], 4),
                             amplitude_text(amplitudes[beyond_first], 4)));
  if (short_last == beyond_first) {
    const std::size_t c = short_last;
    const std::string why = fmt::format(
        "the runs are mixed only at Δσ = {} ({} of {} beyond), short below it and beyond "
        "above it, so the slope is not determined",
        amplitude_text(amplitudes[c], 4), groups[c].k, groups[c].n);
    if (c == 0 && c + 1 == groups.size())
      return bound(OnsetPlacement::unplaced, e.amplitude_min, e.amplitude_max, why);
    if (c == 0) return bound(OnsetPlacement::below, 0.0, amplitudes[c + 1], why);
    if (c + 1 == groups.size()) return bound(OnsetPlacement::above, amplitudes[c - 1], kInf, why);
    return bound(OnsetPlacement::between, amplitudes[c - 1], amplitudes[c + 1], why);
  }

  // Overlap: the likelihood has a finite maximum.
  double x0 = 0.0;
  for (const Group& g : groups) x0 += g.x;
  x0 /= static_cast<double>(groups.size());
  const Fit fit = fit_probit(groups, x0);
  e.iterations = fit.iterations;
  if (!fit.converged || !(fit.b > 0.0))
    return bound(OnsetPlacement::unplaced, e.amplitude_min, e.amplitude_max,
                 fit.converged ? fmt::format("the fitted probability does not rise with Δσ over {} "
                                             "(slope {:.3g} per unit ln Δσ)",
                                             range_text, fit.b)
                               : "the maximum-likelihood fit did not converge");
  const double x50 = x0 - fit.a / fit.b;
  e.spread = 1.0 / fit.b;
  const double q = e.chi2_quantile;
  const auto deviance = [&](double x) {
    return std::max(0.0, 2.0 * (fit.log_likelihood - profile_log_likelihood(groups, x, fit.b)));
  };
  const double x_min = groups.front().x, x_max = groups.back().x;
  // One end of the interval: the crossing of the deviance with q between x50 (clipped to the
  // range) and the range's end `edge`; NaN when the deviance stays below q up to the edge.
  const auto crossing = [&](double edge) {
    const double inner = std::clamp(x50, x_min, x_max);
    if (deviance(edge) <= q) return kNaN;
    if (inner == edge || deviance(inner) > q) return inner;  // all beyond the range's edge
    double in = inner, out = edge;
    for (int i = 0; i < 100 && std::abs(out - in) > 1e-12; ++i) {
      const double mid = 0.5 * (in + out);
      (deviance(mid) > q ? out : in) = mid;
    }
    return 0.5 * (in + out);
  };
  const double lower = x50 <= x_min ? kNaN : crossing(x_min);
  const double upper = x50 >= x_max ? kNaN : crossing(x_max);
  const std::string level = fmt::format("{:g} %", 100.0 * options.level);
  if (std::isnan(lower) && std::isnan(upper))
    return bound(OnsetPlacement::unplaced, e.amplitude_min, e.amplitude_max,
                 fmt::format("the fit is flat: the {} profile-likelihood interval covers "
                             "the whole sampled range {}",
                             level, range_text));
  if (std::isnan(upper))
    return bound(OnsetPlacement::above, std::exp(lower), kInf,
                 fmt::format("the {} profile-likelihood interval runs off the top of the "
                             "sampled range {}",
                             level, range_text));
  if (std::isnan(lower))
    return bound(OnsetPlacement::below, 0.0, std::exp(upper),
                 fmt::format("the {} profile-likelihood interval runs off the bottom of the "
                             "sampled range {}",
                             level, range_text));
  e.placement = OnsetPlacement::estimated;
  e.median = std::exp(x50);
  e.low = std::exp(lower);
  e.high = std::exp(upper);
  e.note = fmt::format(
      "probit in ln Δσ by binomial maximum likelihood over {} runs ({} beyond); {} interval "
      "where the profile deviance is below χ²₁ = {:.4g}; spread of ln(onset) 1/β = {:.3g}",
      e.runs, e.beyond, level, q, e.spread);
  return e;
}

std::string onset_text(const OnsetEstimate& e, int digits) {
  const auto n = [&](double x) { return amplitude_text(x, digits); };
  switch (e.placement) {
    case OnsetPlacement::estimated:
      return fmt::format("{} ({:g} %: {} … {})", n(e.median), 100.0 * e.level, n(e.low), n(e.high));
    case OnsetPlacement::above:
      return "> " + n(e.low);
    case OnsetPlacement::below:
      return "< " + n(e.high);
    case OnsetPlacement::between:
      return fmt::format("between {} and {}", n(e.low), n(e.high));
    case OnsetPlacement::unplaced:
      break;
  }
  return "not placed";
}

}  // namespace shakedown::calibration
