#include "plasticity/limits.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <chrono>
#include <map>
#include "common/error.hpp"

namespace shakedown::plasticity {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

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
  ClassifiedRunOptions run = options.run;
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
  limits.melan_ratcheting.name = "melan ratcheting";
  if (model.recall_threshold.on()) {
    // Ratchet-free loops (rank 0) give way to ratcheting (rank 1) once surface 1's settled
    // excursion passes its threshold.
    std::map<double, int> closed;
    auto ratchet_rank = [&](double amplitude) {
      return melan_check(model, cyclic_biaxial_path(p0, amplitude, period, 1), options.melan)
                     .ratchet_free
                 ? 0
                 : 1;
    };
    closed[a_min] = ratchet_rank(a_min);
    closed[a_max] = ratchet_rank(a_max);
    limits.melan_ratcheting = bisect("melan ratcheting", closed, 0, rtol, ratchet_rank);
    limits.melan_ratcheting.below = Regime::plastic_shakedown;
    limits.melan_ratcheting.above = Regime::ratcheting;
  }
  limits.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return limits;
}

}  // namespace shakedown::plasticity
