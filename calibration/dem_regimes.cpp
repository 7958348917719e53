#include "calibration/dem_regimes.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "calibration/detail/tail_rate.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/number_format.hpp"

namespace shakedown::calibration {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<double>& required_column(const DemRun& run, const std::string& name) {
  if (!run.cycle_table.has_column(name))
    throw Error(
        fmt::format("{}: /cycles has no column {}: the DEM classification needs "
                    "gamma, resilient_strain and sliding_fraction_max",
                    run.file.empty() ? std::string("DEM run") : run.file, name));
  return run.cycle_table.values(name);
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
}

/// The rate of γ_N over cycles [i0, i1) with its intermittent bursts told apart.
struct SteadyRate {
  double rate = 0.0;          ///< least-squares slope with the bursts' excess taken out
  int burst_cycles = 0;       ///< cycles taken out as bursts
  double burst_strain = 0.0;  ///< their increments in excess of the median increment
};
/// The rules are DemClassifyOptions' (burst_factor …); `floor` is the rules' own resolution,
/// ratchet_threshold × ε_r: an excess below it is no burst. The bursts' excess over the
/// median increment is taken out of γ_N before the least-squares slope, so a burst does not
/// read as a rate, while a series without bursts gets exactly the plain least-squares slope.
SteadyRate steady_rate(const std::vector<double>& cycle, const std::vector<double>& gamma,
                       std::size_t i0, std::size_t i1, double floor,
                       const DemClassifyOptions& options) {
  SteadyRate out;
  if (i1 < i0 + 2) {
    out.rate = detail::least_squares_slope(cycle, gamma, i0, i1);
    return out;
  }
  std::vector<double> increments;  // per cycle, of rows i0 + 1 … i1 − 1
  for (std::size_t i = i0 + 1; i < i1; ++i) {
    const double dn = cycle[i] - cycle[i - 1];
    increments.push_back(dn > 0 ? (gamma[i] - gamma[i - 1]) / dn : 0.0);
  }
  const double median = median_of(increments);
  std::vector<double> deviation;
  for (const double d : increments) deviation.push_back(std::abs(d - median));
  const double scale = std::max(1.4826 * median_of(deviation), floor);
  std::vector<bool> burst(increments.size(), false);
  for (std::size_t j = 0; j < increments.size(); ++j)
    burst[j] = std::isfinite(increments[j]) && deviation[j] > options.burst_factor * scale;
  // A burst is an excursion: a run of such cycles with ordinary cycles before it (else it is
  // the end of a transient that began before the segment) and after it (else it has not
  // settled, and the run's latest behaviour is not intermittent).
  const std::size_t settle = static_cast<std::size_t>(std::max(options.burst_settle_cycles, 1));
  const std::vector<bool> flagged = burst;
  for (std::size_t j = 0; j < flagged.size();) {
    if (!flagged[j]) {
      ++j;
      continue;
    }
    std::size_t end = j;
    while (end < flagged.size() && flagged[end]) ++end;
    std::size_t before = 0, after = 0;
    for (std::size_t b = j; b-- > 0 && !flagged[b];) ++before;
    for (std::size_t a = end; a < flagged.size() && !flagged[a]; ++a) ++after;
    if (before < settle || after < settle)
      for (std::size_t k = j; k < end; ++k) burst[k] = false;
    j = end;
  }
  std::size_t last = 0;
  for (std::size_t j = 0; j < burst.size(); ++j)
    if (burst[j]) ++out.burst_cycles, last = j;
  // Intermittent means "then settling": bursts that keep coming into the second half of the
  // segment are how the strain accumulates (a stick-slip ratchet), however far apart.
  const bool recurring = out.burst_cycles > 0 && 2 * (last + 1) > increments.size();
  if (out.burst_cycles == 0 || recurring ||
      out.burst_cycles > options.burst_fraction_max * static_cast<double>(increments.size())) {
    // None, recurring, or so frequent that they are the way the strain accumulates: the
    // plain rate.
    out.burst_cycles = 0;
    out.rate = detail::least_squares_slope(cycle, gamma, i0, i1);
    return out;
  }
  std::vector<double> steady(gamma.begin(), gamma.end());
  double removed = 0.0;
  for (std::size_t j = 0; j < increments.size(); ++j) {
    const std::size_t i = i0 + 1 + j;
    if (burst[j]) {
      const double excess = (increments[j] - median) * (cycle[i] - cycle[i - 1]);
      removed += excess;
      out.burst_strain += excess;
    }
    steady[i] = gamma[i] - removed;
  }
  out.rate = detail::least_squares_slope(cycle, steady, i0, i1);
  return out;
}

/// Mean of the finite values over [i0, i1); NaN if there are none.
double finite_mean(const std::vector<double>& v, std::size_t i0, std::size_t i1) {
  double sum = 0;
  int count = 0;
  for (std::size_t i = i0; i < i1 && i < v.size(); ++i)
    if (std::isfinite(v[i])) sum += v[i], ++count;
  return count > 0 ? sum / count : kNaN;
}

}  // namespace

std::string to_string(Onset onset) {
  return to_string(first_regime(onset));
}

const plasticity::LimitBracket& model_limit(const plasticity::ShakedownLimits& limits,
                                            Onset onset) {
  switch (onset) {
    case Onset::plastic_shakedown:
      return limits.shakedown;  // sup{Δσ: at most elastic shakedown}
    case Onset::ratcheting:
      return limits.ratcheting;
    case Onset::incremental_collapse:
      break;
  }
  return limits.collapse;
}

std::string model_limit_name(Onset onset) {
  switch (onset) {
    case Onset::plastic_shakedown:
      return "shakedown";
    case Onset::ratcheting:
      return "ratcheting";
    case Onset::incremental_collapse:
      break;
  }
  return "collapse";
}

std::string to_string(DemRegime regime) {
  switch (regime) {
    case DemRegime::viscous_shakedown:
      return "viscous shakedown";
    case DemRegime::plastic_shakedown:
      return "plastic shakedown";
    case DemRegime::ratcheting:
      return "ratcheting";
    case DemRegime::incremental_collapse:
      return "incremental collapse";
  }
  return "unknown";
}

DemClassification classify_dem_run(const DemRun& run, const DemClassifyOptions& options) {
  require(options.arctan_rate_factor > 1.0, "DEM classification: arctan_rate_factor must be > 1");
  DemClassification out;
  out.file = run.file;
  out.amplitude = run.amplitude;
  out.sample_seed = run.sample_seed;
  out.collapsed = run.collapsed;
  const std::size_t n = run.cycle_table.rows();
  out.cycles = static_cast<int>(n);
  if (n == 0) {
    if (!run.collapsed)
      throw Error(
          fmt::format("{}: no complete cycle in /cycles and the run did not collapse: "
                      "nothing to classify",
                      run.file.empty() ? std::string("DEM run") : run.file));
    out.regime = DemRegime::incremental_collapse;
    out.lambda = kNaN;
    out.decay = kNaN;
    out.reason = "the run collapsed before completing its first cycle";
    return out;
  }
  const std::vector<double>& gamma = required_column(run, "gamma");
  const std::vector<double>& resilient = required_column(run, "resilient_strain");
  const std::vector<double>& sliding = required_column(run, "sliding_fraction_max");
  std::vector<double> cycle(n);
  if (run.cycle_table.has_column("cycle"))
    cycle = run.cycle_table.values("cycle");
  else
    std::iota(cycle.begin(), cycle.end(), 1.0);
  std::vector<double> rate_per_cycle(n);
  if (run.cycle_table.has_column("dgamma_dN"))
    rate_per_cycle = run.cycle_table.values("dgamma_dN");
  else
    for (std::size_t i = 0; i < n; ++i) rate_per_cycle[i] = gamma[i] - (i ? gamma[i - 1] : 0.0);

  // The tail: the last third (at least 3 cycles when the run has them), or tail_cycles.
  const std::size_t tail = detail::tail_length(n, options.tail_cycles);
  const std::size_t t0 = n - tail;
  out.tail_first = static_cast<int>(std::lround(cycle[t0]));
  out.sliding_fraction = finite_mean(sliding, t0, n);
  if (!std::isfinite(out.sliding_fraction)) out.sliding_fraction = 0.0;
  out.lambda = run.cycle_table.has_column("Lambda")
                   ? finite_mean(run.cycle_table.values("Lambda"), t0, n)
                   : kNaN;
  out.resilient_strain = finite_mean(resilient, t0, n);
  out.rate = tail >= 2 ? detail::least_squares_slope(cycle, gamma, t0, n) : rate_per_cycle.back();
  const double er = std::isfinite(out.resilient_strain) ? out.resilient_strain : 0.0;
  const double floor = options.ratchet_threshold * er;
  if (tail >= 2) {
    const SteadyRate steady = steady_rate(cycle, gamma, t0, n, floor, options);
    out.steady_rate = steady.rate;
    out.burst_cycles = steady.burst_cycles;
    out.burst_strain = steady.burst_strain;
  } else {
    out.steady_rate = out.rate;
  }
  out.rate_ratio = er > 0 ? std::abs(out.steady_rate) / er : (out.steady_rate == 0 ? 0.0 : kInf);
  // Trend: signed ratio of the steady rates of the last and the middle third (NaN below 6
  // cycles); a burst in either third would otherwise read as a decay or a growth.
  if (n >= 6) {
    const double s_mid = steady_rate(cycle, gamma, n / 3, (2 * n) / 3, floor, options).rate;
    const double s_last = steady_rate(cycle, gamma, (2 * n) / 3, n, floor, options).rate;
    out.decay = s_mid != 0 ? s_last / s_mid : (s_last == 0 ? 1.0 : std::copysign(kInf, s_last));
  } else {
    out.decay = kNaN;
  }

  const auto cycles_text = fmt::format("cycles {}–{}", out.tail_first, std::lround(cycle.back()));
  const auto bursts =
      out.burst_cycles > 0
          ? fmt::format(
                "; {} burst cycle{} add {:.3g} ({:.3g} ε_r) beside the steady rate, "
                "mean dγ/dN {:.3g}",
                out.burst_cycles, out.burst_cycles > 1 ? "s" : "", out.burst_strain,
                er > 0 ? out.burst_strain / er : kNaN, out.rate)
          : std::string();
  const auto evidence = fmt::format(
      "n_s = {:.3g}, |dγ/dN| / ε_r = {:.3g} (dγ/dN = {:.3g}, ε_r = {:.3g}), decay {:.3g}, Λ = "
      "{:.3g} over {}{}",
      out.sliding_fraction, out.rate_ratio, out.steady_rate, out.resilient_strain, out.decay,
      out.lambda, cycles_text, bursts);
  const bool trend = std::isfinite(out.decay) || std::isinf(out.decay);
  if (run.collapsed) {
    out.regime = DemRegime::incremental_collapse;
    out.reason = fmt::format(
        "the run ended in incremental collapse (/meta collapsed) after {} "
        "complete cycles; {}",
        n, evidence);
  } else if (out.sliding_fraction < options.sliding_threshold) {
    out.regime = DemRegime::viscous_shakedown;
    out.reason = fmt::format(
        "n_s = {:.3g} < {:.3g} over {}: no contact slides, the "
        "dissipation is viscous (Λ = {:.3g}) and γ_N only wanders "
        "({:.3g} per cycle, {:.3g} of ε_r = {:.3g})",
        out.sliding_fraction, options.sliding_threshold, cycles_text, out.lambda, out.steady_rate,
        out.rate_ratio, out.resilient_strain);
  } else if (out.rate_ratio <= options.ratchet_threshold) {
    out.regime = DemRegime::plastic_shakedown;
    out.reason = fmt::format(
        "contacts slide but the strain stops accumulating: |dγ/dN| / ε_r "
        "= {:.3g} ≤ {:.3g}; {}",
        out.rate_ratio, options.ratchet_threshold, evidence);
  } else if (trend && out.decay < options.decay_threshold) {
    out.regime = DemRegime::plastic_shakedown;
    out.reason = fmt::format(
        "contacts slide and the rate still decays (last / middle third "
        "{:.3g} < {:.3g}): post-compaction with no steady accumulation "
        "yet in {} cycles; {}",
        out.decay, options.decay_threshold, n, evidence);
  } else if (out.rate_ratio >= options.collapse_rate ||
             (trend && out.decay >= options.growth_threshold) ||
             (std::isfinite(out.lambda) && out.lambda >= options.lambda_collapse)) {
    out.regime = DemRegime::incremental_collapse;
    const char* why = out.rate_ratio >= options.collapse_rate ? "fast and not decaying"
                      : (trend && out.decay >= options.growth_threshold)
                          ? "accelerating"
                          : "dissipating more than the loading work";
    out.reason = fmt::format(
        "the strain accumulates {} (collapse rate {:.3g}, growth {:.3g}, "
        "Λ limit {:.3g}); {}",
        why, options.collapse_rate, options.growth_threshold, options.lambda_collapse, evidence);
  } else {
    out.regime = DemRegime::ratcheting;
    out.reason = fmt::format(
        "contacts slide and γ_N grows at a nearly constant rate: "
        "|dγ/dN| / ε_r = {:.3g} > {:.3g}, decay {:.3g} ≥ {:.3g}; {}",
        out.rate_ratio, options.ratchet_threshold, out.decay, options.decay_threshold, evidence);
  }

  // The post-compaction arctan law, where a decaying transient is expected.
  if (out.regime == DemRegime::plastic_shakedown || out.regime == DemRegime::ratcheting) {
    std::size_t i0 = 0;
    while (i0 < n && cycle[i0] < options.arctan_first_cycle) ++i0;
    const double direction = (gamma.back() - (i0 < n ? gamma[i0] : 0.0)) >= 0 ? 1.0 : -1.0;
    // 3-cycle running mean of the rate against single-cycle scatter.
    std::vector<double> smooth(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t a = i > 0 ? i - 1 : 0, b = std::min(i + 2, n);
      smooth[i] = direction * finite_mean(rate_per_cycle, a, b);
    }
    const double r_end = options.arctan_rate_factor * std::max(std::abs(out.steady_rate), floor);
    std::size_t peak = i0;
    for (std::size_t i = i0; i < n; ++i)
      if (smooth[i] > smooth[peak]) peak = i;
    std::size_t end = peak;
    while (end < n && smooth[end] >= r_end) ++end;
    if (i0 >= n || end < i0 + static_cast<std::size_t>(std::max(options.arctan_min_cycles, 4))) {
      out.arctan.note = fmt::format(
          "the transient (rate above {:.3g} per cycle) spans {} "
          "cycles, fewer than {}",
          r_end, end > i0 ? end - i0 : 0, options.arctan_min_cycles);
    } else {
      std::vector<double> x(cycle.begin() + static_cast<std::ptrdiff_t>(i0),
                            cycle.begin() + static_cast<std::ptrdiff_t>(end));
      std::vector<double> y(gamma.begin() + static_cast<std::ptrdiff_t>(i0),
                            gamma.begin() + static_cast<std::ptrdiff_t>(end));
      out.arctan = fit_arctan_law(x, y);
    }
    if (out.arctan.fitted)
      out.reason += fmt::format(
          "; post-compaction γ_N = {:.4g} arctan({:.4g} N{}){} over cycles {}–{} (RMS {:.2g})",
          out.arctan.a, out.arctan.b, signed_term(out.arctan.c), signed_term(out.arctan.d),
          out.arctan.first, out.arctan.last, out.arctan.rms);
  } else {
    out.arctan.note = "no post-compaction transient in this regime";
  }
  return out;
}

DemLimits dem_limits(const std::vector<DemRun>& runs, const DemClassifyOptions& options) {
  require(!runs.empty(), "DEM limits: no runs given");
  std::vector<const DemRun*> sorted;
  for (const DemRun& r : runs) sorted.push_back(&r);
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const DemRun* a, const DemRun* b) { return a->amplitude < b->amplitude; });
  std::vector<DemClassification> classified;
  std::vector<std::string> excluded;
  for (const DemRun* r : sorted) {
    if (!r->complete && !r->collapsed) {
      excluded.push_back(fmt::format(
          "{} (Δσ = {:.4g}) is left out of the DEM limits: it stopped after {} cycles without "
          "collapsing ({})",
          r->file, r->amplitude, r->cycles, r->status));
      continue;
    }
    classified.push_back(classify_dem_run(*r, options));
  }
  if (classified.empty())
    throw Error("DEM limits: every run stopped early without collapsing; nothing to classify");
  DemLimits out = dem_limits(std::move(classified));
  out.excluded = std::move(excluded);
  return out;
}

DemLimits dem_limits(std::vector<DemClassification> classified) {
  require(!classified.empty(), "DEM limits: no classified run given");
  std::stable_sort(classified.begin(), classified.end(),
                   [](const DemClassification& a, const DemClassification& b) {
                     return a.amplitude < b.amplitude;
                   });
  DemLimits out;
  out.runs = std::move(classified);
  std::vector<std::int64_t> seeds;  // of out.runs, in their order
  for (const DemClassification& c : out.runs) seeds.push_back(c.sample_seed);

  // One verdict per amplitude: the majority regime, ties to the more severe.
  const auto same = run_file::same_loading_value;
  std::vector<std::size_t> amplitude_of;  // of out.runs: the index of its verdict
  for (std::size_t i = 0; i < out.runs.size();) {
    std::size_t j = i;
    AmplitudeVerdict v;
    v.amplitude = out.runs[i].amplitude;
    std::vector<double> rates;
    for (; j < out.runs.size() && same(out.runs[j].amplitude, v.amplitude); ++j) {
      ++v.counts[static_cast<std::size_t>(out.runs[j].regime)];
      rates.push_back(out.runs[j].rate);
      amplitude_of.push_back(out.amplitudes.size());
    }
    v.samples = static_cast<int>(j - i);
    for (int k = 0; k < 4; ++k)
      if (v.counts[k] >= v.agreeing) {
        v.agreeing = v.counts[k];
        v.regime = static_cast<DemRegime>(k);
      }
    double sum = 0.0, sum2 = 0.0;
    for (double r : rates) sum += r;
    v.rate_mean = sum / v.samples;
    for (double r : rates) sum2 += (r - v.rate_mean) * (r - v.rate_mean);
    v.rate_std = v.samples > 1 ? std::sqrt(sum2 / (v.samples - 1)) : kNaN;
    v.rate_min = *std::min_element(rates.begin(), rates.end());
    v.rate_max = *std::max_element(rates.begin(), rates.end());
    out.samples_max = std::max(out.samples_max, v.samples);
    out.amplitudes.push_back(v);
    i = j;
  }

  const auto& amps = out.amplitudes;
  const auto level = [&](std::size_t i) { return static_cast<int>(amps[i].regime); };
  for (std::size_t i = 1; i < amps.size(); ++i)
    if (level(i) < level(i - 1)) {
      out.monotone = false;
      out.inversions.push_back(fmt::format("Δσ = {:.4g} ({}) is followed by Δσ = {:.4g} ({})",
                                           amps[i - 1].amplitude, to_string(amps[i - 1].regime),
                                           amps[i].amplitude, to_string(amps[i].regime)));
    }
  // The fraction of the samples at amplitude i on the side of onset k its verdict is on.
  const auto share = [&](std::size_t i, int k, bool above) {
    int n = 0;
    for (int r = 0; r < 4; ++r)
      if ((r >= k) == above) n += amps[i].counts[r];
    return static_cast<double>(n) / amps[i].samples;
  };
  for (const Onset onset : kOnsets) {
    const int k = static_cast<int>(onset);
    AmplitudeInterval limit;
    limit.onset = onset;
    limit.name = to_string(onset);
    std::size_t h = 0;
    while (h < amps.size() && level(h) < k) ++h;
    if (h == amps.size()) {
      limit.low = amps.back().amplitude;
      limit.high = kInf;
    } else {
      limit.low = h > 0 ? amps[h - 1].amplitude : 0.0;
      limit.high = amps[h].amplitude;
      limit.found = h > 0;
      for (std::size_t j = h + 1; j < amps.size(); ++j)
        if (level(j) < k) limit.monotone = false;
    }
    if (h > 0) {
      limit.confidence_low = share(h - 1, k, false);
      limit.samples_low = amps[h - 1].samples;
    } else {
      limit.confidence_low = kNaN;
    }
    if (h < amps.size()) {
      limit.confidence_high = share(h, k, true);
      limit.samples_high = amps[h].samples;
    } else {
      limit.confidence_high = kNaN;
    }
    // On a log scale: runs at Δσ > 0 only. Each carries its sample's seed (< 0: unknown), so
    // that a sample's runs are read as one onset, not as independent trials.
    std::vector<OnsetObservation> observed;
    for (std::size_t i = 0; i < out.runs.size(); ++i) {
      const DemClassification& c = out.runs[i];
      if (c.amplitude > 0.0)
        observed.push_back({c.amplitude, static_cast<int>(c.regime) >= k, seeds[i]});
    }
    if (!observed.empty()) limit.estimate = estimate_onset(observed);
    out.limits.push_back(limit);
  }

  // Each sample's own onsets, from its runs alone, on the amplitudes of the verdicts. Only
  // samples with one classified run at every amplitude take part: a gap (an amplitude not
  // run, or a run left out) would widen that sample's interval and show a disagreement
  // that the runs do not.
  std::vector<std::int64_t> distinct = seeds;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  if (out.samples_max < 2 || distinct.size() < 2 || distinct.front() < 0) return out;
  for (const std::int64_t seed : distinct) {
    // The sample's regime at each amplitude of out.amplitudes (−1: no run there).
    std::vector<int> regime(amps.size(), -1);
    bool complete = true;
    for (std::size_t i = 0; i < out.runs.size(); ++i) {
      if (seeds[i] != seed) continue;
      int& r = regime[amplitude_of[i]];
      if (r >= 0) complete = false;  // two runs of one sample at one amplitude
      r = static_cast<int>(out.runs[i].regime);
    }
    for (const int r : regime) complete = complete && r >= 0;
    if (!complete) continue;
    for (int k = 1; k <= 3; ++k) {
      SampleInterval s{seed, 0.0, kInf};
      for (std::size_t a = 0; a < amps.size(); ++a) {
        if (regime[a] >= k) {
          s.high = amps[a].amplitude;
          break;
        }
        s.low = amps[a].amplitude;
      }
      out.limits[k - 1].per_sample.push_back(s);
    }
  }
  if (out.limits.front().per_sample.size() < 2)
    for (AmplitudeInterval& limit : out.limits) limit.per_sample.clear();
  return out;
}

}  // namespace shakedown::calibration
