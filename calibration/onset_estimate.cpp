#include "calibration/onset_estimate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

#include "common/error.hpp"

namespace shakedown::calibration {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The samples whose ln(onset) lies in one censoring interval (x_lo, x_hi] of ln Δσ; x_lo
/// is −∞ (has_lo false) for a sample beyond at its smallest amplitude, x_hi is +∞ (has_hi
/// false) for a sample never beyond. `lo` and `hi` index the sampled amplitudes.
struct Censored {
  int lo = -1, hi = -1;  // −1: the open end
  double x_lo = 0.0, x_hi = 0.0;
  int count = 0;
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

double log_normal_pdf(double eta) {
  return -0.5 * eta * eta - 0.5 * std::log(2.0 * std::numbers::pi);
}

/// ln(Φ(u) − Φ(v)) for u > v, without cancellation: in a common tail as a difference of
/// the tail's logarithms, across zero from erf (whose two terms then differ in sign).
double log_normal_interval(double u, double v) {
  const auto log_difference = [](double a, double b) { return a + std::log(-std::expm1(b - a)); };
  if (v >= 0.0) return log_difference(normal_tail(-v).log_cdf, normal_tail(-u).log_cdf);
  if (u <= 0.0) return log_difference(normal_tail(u).log_cdf, normal_tail(v).log_cdf);
  return std::log(0.5 * (std::erf(u / std::numbers::sqrt2) - std::erf(v / std::numbers::sqrt2)));
}

/// A group's log-likelihood at the linear predictors η_hi, η_lo of its interval's ends, with
/// the derivatives in them. A one-sided interval is a single probit term, valid for either
/// sign of the slope; a two-sided one needs η_hi > η_lo (a rising probability), else its
/// value is −∞. ln(Φ(u) − Φ(v)) is concave in (u, v) (Prékopa), so the likelihood is
/// concave in (a, b) of η = a + b (x − x0).
struct Terms {
  double value = 0.0;
  double hi = 0.0, lo = 0.0;                     // first derivatives
  double hi_hi = 0.0, hi_lo = 0.0, lo_lo = 0.0;  // second derivatives
};
Terms group_terms(const Censored& g, double eta_hi, double eta_lo) {
  Terms t;
  const double n = g.count;
  if (g.hi >= 0 && g.lo < 0) {
    const NormalTail up = normal_tail(eta_hi);
    t.value = n * up.log_cdf;
    t.hi = n * up.mills;
    t.hi_hi = -n * up.mills * (eta_hi + up.mills);
  } else if (g.hi < 0) {
    const NormalTail down = normal_tail(-eta_lo);
    t.value = n * down.log_cdf;
    t.lo = -n * down.mills;
    t.lo_lo = -n * down.mills * (down.mills - eta_lo);
  } else if (!(eta_hi > eta_lo)) {
    t.value = -kInf;
  } else {
    const double log_mass = log_normal_interval(eta_hi, eta_lo);
    const double r_hi = std::exp(log_normal_pdf(eta_hi) - log_mass);
    const double r_lo = std::exp(log_normal_pdf(eta_lo) - log_mass);
    t.value = n * log_mass;
    t.hi = n * r_hi;
    t.lo = -n * r_lo;
    t.hi_hi = -n * r_hi * (eta_hi + r_hi);
    t.lo_lo = n * r_lo * (eta_lo - r_lo);
    t.hi_lo = n * r_hi * r_lo;
  }
  return t;
}

/// The log-likelihood at η = a + b (x − x0), with its gradient and Hessian in (a, b) when
/// `derivatives`.
struct Likelihood {
  double value = 0.0, ga = 0.0, gb = 0.0, haa = 0.0, hab = 0.0, hbb = 0.0;
};
Likelihood likelihood(const std::vector<Censored>& groups, double a, double b, double x0,
                      bool derivatives) {
  Likelihood l;
  for (const Censored& g : groups) {
    const double u = g.x_hi - x0, v = g.x_lo - x0;
    const Terms t = group_terms(g, a + b * u, a + b * v);
    l.value += t.value;
    if (!derivatives) continue;
    // Only the ends an interval has carry derivatives, so u and v of an open end drop out.
    l.ga += t.hi + t.lo;
    l.gb += t.hi * u + t.lo * v;
    l.haa += t.hi_hi + 2.0 * t.hi_lo + t.lo_lo;
    l.hab += t.hi_hi * u + t.hi_lo * (u + v) + t.lo_lo * v;
    l.hbb += t.hi_hi * u * u + 2.0 * t.hi_lo * u * v + t.lo_lo * v * v;
  }
  return l;
}

/// The maximum-likelihood fit η = a + b (x − x0), by Newton's method with step halving (every
/// accepted step raises the likelihood) from (0, b_start); where the Hessian is not negative
/// definite to rounding, a gradient step instead.
struct Fit {
  double a = 0.0, b = 0.0, log_likelihood = -kInf;
  int iterations = 0;
  bool converged = false;
};
Fit fit_probit(const std::vector<Censored>& groups, double x0, double b_start) {
  Fit f;
  f.b = b_start;
  f.log_likelihood = likelihood(groups, f.a, f.b, x0, false).value;
  for (f.iterations = 1; f.iterations <= 200; ++f.iterations) {
    const Likelihood l = likelihood(groups, f.a, f.b, x0, true);
    const double det = l.haa * l.hbb - l.hab * l.hab;
    double da, db;
    if (l.haa < 0 && det > 1e-14 * l.haa * l.hbb) {
      da = -(l.hbb * l.ga - l.hab * l.gb) / det;
      db = -(l.haa * l.gb - l.hab * l.ga) / det;
    } else {
      da = l.ga, db = l.gb;
    }
    double step = 1.0, next = -kInf;
    for (int halving = 0; halving < 60; ++halving, step *= 0.5) {
      next = likelihood(groups, f.a + step * da, f.b + step * db, x0, false).value;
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
double profile_log_likelihood(const std::vector<Censored>& groups, double x50, double beta) {
  // η = β (x − x50) is a + b (x − x0) with x0 = x50, a = 0, b = β.
  const auto value = [&](double b) { return likelihood(groups, 0.0, b, x50, false).value; };
  beta = std::max(beta, 0.0);
  double best = value(beta);
  for (int iteration = 0; iteration < 100; ++iteration) {
    const Likelihood l = likelihood(groups, 0.0, beta, x50, true);
    const double first = l.gb, second = l.hbb;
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

/// P(|T| < t) for Student's T with ν ≥ 1 (integer) degrees of freedom, by the closed forms in
/// θ = atan(t/√ν) (Abramowitz & Stegun 26.7.3–4).
double student_central(double t, int nu) {
  const double theta = std::atan(t / std::sqrt(static_cast<double>(nu)));
  const double s = std::sin(theta), c2 = std::cos(theta) * std::cos(theta);
  double sum = 1.0, term = 1.0;
  if (nu % 2 == 0) {
    for (int k = 2; k <= nu - 2; k += 2) sum += (term *= c2 * (k - 1) / k);
    return s * sum;
  }
  if (nu == 1) return 2.0 * theta / std::numbers::pi;
  for (int k = 3; k <= nu - 2; k += 2) sum += (term *= c2 * (k - 1) / k);
  return 2.0 / std::numbers::pi * (theta + s * std::cos(theta) * sum);
}

/// The deviance threshold calibrated to m samples: for m exact normal ln(onset)s the profile
/// deviance of the median is m ln(1 + t²/(m − 1)) with t Student's with m − 1 degrees of
/// freedom, so this threshold gives the interval its level exactly there, where the χ²₁
/// quantile (its limit as m → ∞) under-covers (86 % instead of 90 % for m = 8).
double deviance_threshold(double level, int m) {
  const int nu = m - 1;
  double lo = 0.0, hi = 1.0;
  while (student_central(hi, nu) < level && hi < 1e12) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-14 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (student_central(mid, nu) < level ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  return m * std::log1p(t * t / nu);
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
  // The sampled amplitudes, merged within rounding; each run is then at one of them, by
  // index, and everything below is computed from sorted data, whatever the order of the runs.
  std::vector<double> amplitudes;
  {
    std::vector<double> all;
    for (const OnsetObservation& r : runs) all.push_back(r.amplitude);
    std::sort(all.begin(), all.end());
    for (const double a : all)
      if (amplitudes.empty() || std::abs(a - amplitudes.back()) > 1e-9 * amplitudes.back())
        amplitudes.push_back(a);
  }
  const int n_amplitudes = static_cast<int>(amplitudes.size());
  struct Run {
    std::int64_t sample;
    int amplitude;  // index into amplitudes
    bool beyond;
  };
  std::vector<Run> sorted;
  for (const OnsetObservation& r : runs) {
    const auto above = std::upper_bound(amplitudes.begin(), amplitudes.end(), r.amplitude);
    sorted.push_back({r.sample, static_cast<int>(above - amplitudes.begin()) - 1, r.beyond});
  }
  std::sort(sorted.begin(), sorted.end(), [](const Run& p, const Run& q) {
    if (p.sample != q.sample) return p.sample < q.sample;
    if (p.amplitude != q.amplitude) return p.amplitude < q.amplitude;
    return p.beyond < q.beyond;
  });
  // Each sample's censoring interval (lo, hi] from its first crossing: hi its smallest
  // amplitude beyond, lo its largest amplitude below hi (all of whose runs are short). A run
  // without a sample is a sample of its own.
  std::vector<Censored> intervals;
  int samples = 0, non_monotone = 0;
  for (std::size_t i = 0; i < sorted.size();) {
    std::size_t j = i + 1;
    if (sorted[i].sample >= 0)
      while (j < sorted.size() && sorted[j].sample == sorted[i].sample) ++j;
    Censored c;
    c.count = 1;
    for (std::size_t r = i; r < j; ++r)
      if (sorted[r].beyond) {
        c.hi = sorted[r].amplitude;
        break;
      }
    bool falls_back = false;
    for (std::size_t r = i; r < j; ++r) {
      if (c.hi < 0 || sorted[r].amplitude < c.hi)
        c.lo = sorted[r].amplitude;
      else if (!sorted[r].beyond)
        falls_back = true;
    }
    non_monotone += falls_back ? 1 : 0;
    if (c.lo >= 0) c.x_lo = std::log(amplitudes[static_cast<std::size_t>(c.lo)]);
    if (c.hi >= 0) c.x_hi = std::log(amplitudes[static_cast<std::size_t>(c.hi)]);
    intervals.push_back(c);
    ++samples;
    i = j;
  }
  // Samples with the same interval as one group with a count.
  std::sort(intervals.begin(), intervals.end(), [](const Censored& p, const Censored& q) {
    return p.lo != q.lo ? p.lo < q.lo : p.hi < q.hi;
  });
  std::vector<Censored> groups;
  for (const Censored& c : intervals) {
    if (!groups.empty() && groups.back().lo == c.lo && groups.back().hi == c.hi)
      ++groups.back().count;
    else
      groups.push_back(c);
  }

  OnsetEstimate e;
  e.level = options.level;
  const double z = normal_quantile(0.5 * (1.0 + options.level));
  e.chi2_quantile = z * z;
  e.runs = static_cast<int>(runs.size());
  e.samples = samples;
  for (const OnsetObservation& r : runs) e.beyond += r.beyond ? 1 : 0;
  e.amplitude_min = amplitudes.front();
  e.amplitude_max = amplitudes.back();
  e.median = kNaN;
  e.spread = kNaN;
  const std::string caveat =
      non_monotone == 0
          ? std::string()
          : fmt::format(
                "; {} of {} samples fall back short of it above their first crossing, "
                "which is used",
                non_monotone, samples);
  const auto bound = [&](OnsetPlacement p, double low, double high, std::string note) {
    e.placement = p;
    e.low = low;
    e.high = high;
    e.note = std::move(note) + caveat;
    return e;
  };
  const auto a_text = [&](int i) {
    return amplitude_text(amplitudes[static_cast<std::size_t>(i)], 4);
  };
  const auto range_text = fmt::format("Δσ = {} … {}", amplitude_text(e.amplitude_min, 4),
                                      amplitude_text(e.amplitude_max, 4));
  // Separation: the largest lower end of the samples' intervals against the smallest upper
  // end (−1 and n_amplitudes: none).
  int lo_last = -1, hi_first = n_amplitudes;
  for (const Censored& g : groups) {
    lo_last = std::max(lo_last, g.lo);
    if (g.hi >= 0) hi_first = std::min(hi_first, g.hi);
  }
  if (hi_first == n_amplitudes)
    return bound(OnsetPlacement::above, e.amplitude_max, kInf,
                 fmt::format("no run reaches it over {}", range_text));
  if (lo_last < 0)
    return bound(
        OnsetPlacement::below, 0.0, e.amplitude_min,
        fmt::format("every sample reaches it at its smallest amplitude, over {}", range_text));
  if (lo_last < hi_first)
    return bound(
        OnsetPlacement::between, amplitudes[static_cast<std::size_t>(lo_last)],
        amplitudes[static_cast<std::size_t>(hi_first)],
        fmt::format("the runs are separated: the interval of every sample's onset contains "
                    "Δσ = {} … {}, so one onset there fits every sample, with no spread "
                    "between samples, and no slope can be fitted",
                    a_text(lo_last), a_text(hi_first)));
  if (lo_last == hi_first) {
    const int c = lo_last;
    const std::string why = fmt::format(
        "the samples' intervals meet only at Δσ = {}: some are short of it there and beyond "
        "above it, the others beyond it there, so the slope is not determined",
        a_text(c));
    if (c == 0 && c + 1 == n_amplitudes)
      return bound(OnsetPlacement::unplaced, e.amplitude_min, e.amplitude_max, why);
    const auto at = [&](int i) { return amplitudes[static_cast<std::size_t>(i)]; };
    if (c == 0) return bound(OnsetPlacement::below, 0.0, at(c + 1), why);
    if (c + 1 == n_amplitudes) return bound(OnsetPlacement::above, at(c - 1), kInf, why);
    return bound(OnsetPlacement::between, at(c - 1), at(c + 1), why);
  }

  // Overlap: the likelihood has a finite maximum. A two-sided interval needs a rising
  // probability from the start; with one-sided ones only, the fit starts flat.
  const double x_min = std::log(e.amplitude_min), x_max = std::log(e.amplitude_max);
  double x0 = 0.0;
  for (const double a : amplitudes) x0 += std::log(a);
  x0 /= static_cast<double>(n_amplitudes);
  bool two_sided = false;
  for (const Censored& g : groups) two_sided = two_sided || (g.lo >= 0 && g.hi >= 0);
  const Fit fit = fit_probit(groups, x0, two_sided ? 4.0 / (x_max - x_min) : 0.0);
  e.iterations = fit.iterations;
  if (!fit.converged || !(fit.b > 0.0))
    return bound(OnsetPlacement::unplaced, e.amplitude_min, e.amplitude_max,
                 fit.converged ? fmt::format("the fitted probability does not rise with Δσ over {} "
                                             "(slope {:.3g} per unit ln Δσ)",
                                             range_text, fit.b)
                               : "the maximum-likelihood fit did not converge");
  const double x50 = x0 - fit.a / fit.b;
  e.spread = 1.0 / fit.b;
  const int m = e.samples;
  const double q =
      options.small_sample && m >= 2 ? deviance_threshold(options.level, m) : e.chi2_quantile;
  e.threshold = q;
  const auto deviance = [&](double x) {
    return std::max(0.0, 2.0 * (fit.log_likelihood - profile_log_likelihood(groups, x, fit.b)));
  };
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
      "interval-censored probit in ln Δσ by maximum likelihood over {} samples ({} runs, {} "
      "beyond); {} interval where the profile deviance is below {:.4g} ({}); spread of "
      "ln(onset) between samples 1/β = {:.3g}{}",
      e.samples, e.runs, e.beyond, level, q,
      q == e.chi2_quantile
          ? std::string("the χ²₁ quantile")
          : fmt::format("calibrated to {} samples; χ²₁: {:.4g}", m, e.chi2_quantile),
      e.spread, caveat);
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
