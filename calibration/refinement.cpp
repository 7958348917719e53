#include "calibration/refinement.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <optional>

#include <fmt/format.h>

#include "common/dem_run_file.hpp"
#include "common/error.hpp"

namespace shakedown::calibration {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// The largest Δσ a DEM sweep accepts (`dem sweep --amplitudes`).
constexpr double kLargestAmplitude = 100.0;

/// The runs at one amplitude of the design, on one side of a boundary or the other.
struct AmplitudeSides {
  double amplitude = 0.0;
  int runs = 0;
  int beyond = 0;
  [[nodiscard]] bool all_short() const { return beyond == 0; }
  [[nodiscard]] bool all_beyond() const { return beyond == runs; }
  [[nodiscard]] bool split() const { return beyond > 0 && beyond < runs; }
};

std::vector<AmplitudeSides> sides_of(const DemLimits& limits, Onset onset) {
  std::vector<AmplitudeSides> out;  // limits.runs are sorted by amplitude
  for (const DemClassification& c : limits.runs) {
    if (!(c.amplitude > 0.0)) continue;  // the onsets live on a log scale
    if (out.empty() || !run_file::same_loading_value(out.back().amplitude, c.amplitude))
      out.push_back({c.amplitude, 0, 0});
    ++out.back().runs;
    out.back().beyond += static_cast<int>(c.regime) >= static_cast<int>(onset);
  }
  return out;
}

/// x to 3 significant digits: new amplitudes get short names (dem_amp_0.387.h5).
double three_digits(double x) {
  return std::stod(fmt::format("{:.3g}", x));
}

bool same_amplitude(double a, double b) {
  return fmt::format("{:.6g}", a) == fmt::format("{:.6g}", b);  // the run file's name
}

/// One unit of a round: every run at one new amplitude, or one new sample at its amplitudes.
struct Unit {
  std::vector<PlannedRun> runs;
  std::uint64_t new_seed = 0;
  bool is_sample = false;
};

}  // namespace

void validate(const RefineOptions& o, const std::string& where) {
  require(std::isfinite(o.ratio) && o.ratio > 1.0 && o.ratio <= 100.0,
          fmt::format("{}: the ratio {} is out of range: allowed > 1 … 100 (the interval's high "
                      "/ low to reach, e.g. 1.5)",
                      where, o.ratio));
  require(!o.onsets.empty(), where + ": no onset to refine");
  require(o.max_runs >= 0 && o.max_runs <= 1'000'000,
          fmt::format("{}: the run budget {} is out of range: allowed 0 (none) … 1000000", where,
                      o.max_runs));
  require(std::isfinite(o.max_core_seconds) && o.max_core_seconds >= 0.0,
          fmt::format("{}: the core-second budget {} is out of range: allowed ≥ 0 (0: none)", where,
                      o.max_core_seconds));
  require(o.max_rounds >= 1 && o.max_rounds <= 100,
          fmt::format("{}: the rounds {} are out of range: allowed 1 … 100", where, o.max_rounds));
  require(o.samples_per_round >= 1 && o.samples_per_round <= 1000,
          fmt::format("{}: the samples per round {} are out of range: allowed 1 … 1000", where,
                      o.samples_per_round));
  require(std::isfinite(o.extend_factor) && o.extend_factor > 1.0 && o.extend_factor <= 100.0,
          fmt::format("{}: the extend factor {} is out of range: allowed > 1 … 100", where,
                      o.extend_factor));
}

std::string to_string(RefineStop stop) {
  switch (stop) {
    case RefineStop::none:
      return "going on";
    case RefineStop::narrow:
      return "narrow";
    case RefineStop::runs:
      return "run budget";
    case RefineStop::time:
      return "core-second budget";
    case RefineStop::rounds:
      return "rounds";
    case RefineStop::nothing:
      return "nothing to add";
  }
  return "?";
}

double onset_width(const OnsetEstimate& e) {
  const bool interval =
      e.placement == OnsetPlacement::estimated || e.placement == OnsetPlacement::between;
  return interval && e.low > 0.0 && std::isfinite(e.high) ? e.high / e.low : kInf;
}

RefinePlan plan_refinement(const DemLimits& limits, const RefineState& state,
                           const RefineOptions& options) {
  validate(options, "refinement");
  require(!state.seeds.empty(), "refinement: the design has no sample");
  RefinePlan plan;
  for (const AmplitudeInterval& iv : limits.limits) {
    if (std::find(options.onsets.begin(), options.onsets.end(), iv.onset) == options.onsets.end())
      continue;
    OnsetStatus s{iv.onset, iv.estimate, onset_width(iv.estimate), false};
    s.narrow = s.width <= options.ratio;
    plan.onsets.push_back(s);
  }
  const bool all_narrow = std::all_of(plan.onsets.begin(), plan.onsets.end(),
                                      [](const OnsetStatus& s) { return s.narrow; });
  if (all_narrow) {
    plan.stop = RefineStop::narrow;
    plan.reason = fmt::format("every onset asked for is within a factor {:g}", options.ratio);
    return plan;
  }
  if (state.round >= options.max_rounds) {
    plan.stop = RefineStop::rounds;
    plan.reason = fmt::format("{} rounds of refinement were made (the limit)", state.round);
    return plan;
  }

  // The new amplitudes (each on every sample) and the amplitudes new samples run at.
  std::map<double, std::string> new_amplitudes;  // ascending; the first reason given
  std::vector<double> sample_amplitudes;
  std::string sample_reason;
  for (const OnsetStatus& s : plan.onsets) {
    if (s.narrow) continue;
    const std::string name = to_string(s.onset);
    const std::vector<AmplitudeSides> sides = sides_of(limits, s.onset);
    if (sides.empty()) continue;
    const OnsetEstimate& e = s.estimate;
    const double a_min = sides.front().amplitude, a_max = sides.back().amplitude;
    const int beyond = std::accumulate(sides.begin(), sides.end(), 0,
                                       [](int n, const AmplitudeSides& a) { return n + a.beyond; });
    const int runs = std::accumulate(sides.begin(), sides.end(), 0,
                                     [](int n, const AmplitudeSides& a) { return n + a.runs; });
    if (beyond == 0) {  // nothing reaches it: look further up
      const double a = three_digits(std::min(kLargestAmplitude, a_max * options.extend_factor));
      if (a > a_max && !same_amplitude(a, a_max))
        new_amplitudes.emplace(
            a, fmt::format("beyond the sampled range: no run reaches {} up to {:g}", name, a_max));
      continue;
    }
    if (beyond == runs) {  // everything is past it: look further down
      const double a = three_digits(a_min / options.extend_factor);
      if (a < a_min && !same_amplitude(a, a_min))
        new_amplitudes.emplace(
            a,
            fmt::format("below the sampled range: every run is past {} down to {:g}", name, a_min));
      continue;
    }
    double low = a_min, high = a_max;  // the region where the onset lies
    if (e.placement == OnsetPlacement::estimated || e.placement == OnsetPlacement::between) {
      low = e.low;
      high = e.high;
    } else if (e.placement == OnsetPlacement::above) {
      low = e.low;
    } else if (e.placement == OnsetPlacement::below) {
      high = e.high;
    }
    // A pair is split only when it is wider (in ln Δσ) than both √ratio and the samples'
    // spread: a sample's onset bracketed by a pair h wide is known to about h/√12, which
    // adds h²/12 to the spread's σ² in each sample's share of the interval, so below h = σ a
    // finer pair narrows the estimate by a few per cent where another sample narrows it by
    // √(m/(m+1)).
    const double finest =
        std::max(0.5 * std::log(options.ratio), std::isfinite(e.spread) ? e.spread : 0.0);
    bool added = false;
    for (std::size_t i = 0; i + 1 < sides.size(); ++i) {
      const AmplitudeSides &a = sides[i], &b = sides[i + 1];
      if (b.amplitude < low || a.amplitude > high) continue;  // outside
      if ((a.all_short() && b.all_short()) || (a.all_beyond() && b.all_beyond())) continue;
      if (std::log(b.amplitude / a.amplitude) <= finest) continue;  // fine enough
      const double m = three_digits(std::sqrt(a.amplitude * b.amplitude));
      if (!(m > a.amplitude && m < b.amplitude) || same_amplitude(m, a.amplitude) ||
          same_amplitude(m, b.amplitude))
        continue;
      new_amplitudes.emplace(m, fmt::format("between {:g} and {:g}, whose runs disagree on {}",
                                            a.amplitude, b.amplitude, name));
      added = true;
    }
    const auto split = std::find_if(sides.begin(), sides.end(), [&](const AmplitudeSides& a) {
      return a.split() && a.amplitude >= low * (1 - 1e-9) && a.amplitude <= high * (1 + 1e-9);
    });
    if (split == sides.end() && added) continue;
    // New samples bracket their own onsets: from the last amplitude at or below the region
    // with every run short of the boundary to the first at or above it with every run past.
    std::optional<std::size_t> first, last;
    for (std::size_t i = 0; i < sides.size(); ++i)
      if (sides[i].amplitude <= low && sides[i].all_short()) first = i;
    for (std::size_t i = sides.size(); i-- > 0;)
      if (sides[i].amplitude >= high && sides[i].all_beyond()) last = i;
    // No such amplitude: one step beyond the sampled range on that side.
    if (!first) {
      const double a = three_digits(a_min / options.extend_factor);
      if (a < a_min && !same_amplitude(a, a_min)) sample_amplitudes.push_back(a);
    }
    if (!last) {
      const double a = three_digits(std::min(kLargestAmplitude, a_max * options.extend_factor));
      if (a > a_max && !same_amplitude(a, a_max)) sample_amplitudes.push_back(a);
    }
    std::size_t from = first.value_or(0), to = last.value_or(sides.size() - 1);
    if (to < from) std::swap(from, to);
    for (std::size_t i = from; i <= to; ++i) sample_amplitudes.push_back(sides[i].amplitude);
    for (const auto& [a, why] : new_amplitudes)
      if (a > sides[from].amplitude && a < sides[to].amplitude) sample_amplitudes.push_back(a);
    if (sample_reason.empty())
      sample_reason =
          split != sides.end()
              ? fmt::format("a new sample: the ensemble splits on {} at {:g}", name,
                            split->amplitude)
              : fmt::format("a new sample: the samples' spread sets the width of {}", name);
  }

  // The design so far, so that no run is planned twice.
  const auto made = [&](std::uint64_t seed, double amplitude) {
    return std::any_of(state.design.begin(), state.design.end(), [&](const PlannedRun& r) {
      return r.seed == seed && same_amplitude(r.amplitude, amplitude);
    });
  };
  std::vector<Unit> units;
  for (const auto& [a, why] : new_amplitudes) {
    Unit u;
    for (std::uint64_t seed : state.seeds)
      if (!made(seed, a)) u.runs.push_back({seed, a, why});
    if (!u.runs.empty()) units.push_back(std::move(u));
  }
  std::sort(sample_amplitudes.begin(), sample_amplitudes.end());
  sample_amplitudes.erase(std::unique(sample_amplitudes.begin(), sample_amplitudes.end(),
                                      [](double a, double b) { return same_amplitude(a, b); }),
                          sample_amplitudes.end());
  if (!sample_amplitudes.empty()) {
    std::uint64_t next = *std::max_element(state.seeds.begin(), state.seeds.end());
    // grains.seed's largest value: a sweep that started there gets no new samples.
    constexpr std::uint64_t kLargestSeed = 9223372036854775807ULL;
    for (int k = 0; k < options.samples_per_round && next < kLargestSeed; ++k) {
      Unit u;
      u.is_sample = true;
      u.new_seed = ++next;
      for (double a : sample_amplitudes) u.runs.push_back({u.new_seed, a, sample_reason});
      units.push_back(std::move(u));
    }
  }
  if (units.empty()) {
    plan.stop = RefineStop::nothing;
    plan.reason =
        "no run can narrow what is left: the amplitudes are as fine as the ratio needs and no "
        "ensemble splits (raise the ratio, or add samples by hand with --seeds)";
    return plan;
  }

  // The budget, in whole units.
  const double per_run = state.longest_run_seconds > 0.0 ? state.longest_run_seconds
                         : state.runs > 0                ? state.core_seconds / state.runs
                                                         : 0.0;
  int runs = state.runs;
  double seconds = state.core_seconds;
  RefineStop cut = RefineStop::none;
  int amplitudes_taken = 0;
  for (Unit& u : units) {
    const int n = static_cast<int>(u.runs.size());
    if (options.max_runs > 0 && runs + n > options.max_runs) {
      cut = cut == RefineStop::none ? RefineStop::runs : cut;
      continue;
    }
    if (options.max_core_seconds > 0.0 && seconds + per_run * n > options.max_core_seconds) {
      cut = cut == RefineStop::none ? RefineStop::time : cut;
      continue;
    }
    runs += n;
    seconds += per_run * n;
    if (u.is_sample)
      plan.seeds.push_back(u.new_seed);
    else
      ++amplitudes_taken;
    plan.runs.insert(plan.runs.end(), u.runs.begin(), u.runs.end());
  }
  if (plan.runs.empty()) {
    plan.stop = cut;
    plan.reason = cut == RefineStop::runs
                      ? fmt::format(
                            "the run budget is spent: {} runs made of at most {}, and the next "
                            "round's smallest step needs more",
                            state.runs, options.max_runs)
                      : fmt::format(
                            "the core-second budget would be exceeded: {:.0f} s spent of {:.0f} s "
                            "at {:.1f} s per run",
                            state.core_seconds, options.max_core_seconds, per_run);
    return plan;
  }
  plan.reason = fmt::format("round {}: {} runs ({} new amplitudes, {} new samples)",
                            state.round + 1, plan.runs.size(), amplitudes_taken, plan.seeds.size());
  return plan;
}

}  // namespace shakedown::calibration
