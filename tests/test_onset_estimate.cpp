// The onset of a regime as a probit fit over the runs of a sweep: coverage of the
// profile-likelihood interval on ensembles drawn from a known probit, the bounds for sweeps
// the data cannot place, and independence of the order of the runs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <utility>

#include "calibration/onset_estimate.hpp"
#include "common/error.hpp"

namespace sc = shakedown::calibration;

namespace {

/// n runs at each amplitude, the first k[i] of them beyond.
std::vector<sc::OnsetObservation> runs_of(const std::vector<double>& amplitudes,
                                          const std::vector<int>& beyond, int n) {
  std::vector<sc::OnsetObservation> runs;
  for (std::size_t i = 0; i < amplitudes.size(); ++i)
    for (int s = 0; s < n; ++s) runs.push_back({amplitudes[i], s < beyond[i]});
  return runs;
}

bool contains(const sc::OnsetEstimate& e, double truth) {
  switch (e.placement) {
    case sc::OnsetPlacement::estimated:
    case sc::OnsetPlacement::between:
      return e.low <= truth && truth <= e.high;
    case sc::OnsetPlacement::above:
      return truth > e.low;
    case sc::OnsetPlacement::below:
      return truth < e.high;
    case sc::OnsetPlacement::unplaced:
      return true;
  }
  return false;
}

}  // namespace

/// A sweep of `samples` samples, each run at every amplitude, each with one onset drawn from
/// ln(onset) ~ N(ln median, spread²): a run is beyond when its amplitude is at or above its
/// sample's onset. Sample s has the id 1000 + 7 s.
std::vector<sc::OnsetObservation> latent_sweep(const std::vector<double>& amplitudes, int samples,
                                               double median, double spread, std::mt19937_64& rng) {
  std::normal_distribution<double> ln_onset(std::log(median), spread);
  std::vector<sc::OnsetObservation> runs;
  for (int s = 0; s < samples; ++s) {
    const double onset = std::exp(ln_onset(rng));
    for (const double a : amplitudes) runs.push_back({a, a >= onset, 1000 + 7 * s});
  }
  return runs;
}

TEST(OnsetEstimate, IntervalCoversTheTrueOnsetAtItsLevel) {
  // A sweep as the model reads it: each of 8 samples has one onset, ln(onset) ~ N(ln 0.2,
  // 0.5²), and is run at 7 amplitudes around it, so its runs are beyond from its onset up.
  // Of the 800 ensembles (fixed by the seed) the 90 % interval must cover 0.2 in 90 % of those
  // that give a number, within 2.5 binomial standard errors (√(0.9 · 0.1 / 800) = 0.011).
  // 775 do with this seed; the others are bounds ("between" where all 8 samples' intervals
  // overlap), not counted. With the χ²₁ quantile as threshold the coverage is 84.5 % (the
  // small-sample deficit of the profile likelihood), with the threshold calibrated to the 8
  // samples 88.5 %; reading the runs as independent trials (no sample ids) gives 70 %.
  const double truth = 0.2, spread = 0.5;
  const std::vector<double> amplitudes = {0.05, 0.08, 0.12, 0.2, 0.3, 0.5, 0.8};
  std::mt19937_64 rng(20261224);
  const int draws = 800, samples = 8;
  int covered = 0, estimated = 0;
  for (int d = 0; d < draws; ++d) {
    const sc::OnsetEstimate e =
        sc::estimate_onset(latent_sweep(amplitudes, samples, truth, spread, rng));
    if (e.placement != sc::OnsetPlacement::estimated) continue;
    ++estimated;
    EXPECT_EQ(e.samples, samples);
    EXPECT_LT(e.low, e.median);
    EXPECT_LT(e.median, e.high);
    EXPECT_GE(e.low, amplitudes.front());
    EXPECT_LE(e.high, amplitudes.back());
    covered += contains(e, truth) ? 1 : 0;
  }
  EXPECT_GE(estimated, 0.95 * draws);
  const double coverage = static_cast<double>(covered) / estimated;
  RecordProperty("coverage", std::to_string(coverage));
  RecordProperty("estimated", std::to_string(estimated));
  EXPECT_NEAR(coverage, 0.90, 2.5 * std::sqrt(0.9 * 0.1 / estimated));
}

TEST(OnsetEstimate, SymmetricDataPutTheOnsetAtTheCentreOfASymmetricInterval) {
  // Counts mirrored about ln 0.2 (k beyond at 0.2/r, n − k at 0.2 r): by symmetry of the
  // probit the estimate is 0.2 and the interval symmetric in ln Δσ, low · high = 0.2².
  const std::vector<double> amplitudes = {0.2 / 4, 0.2 / 2, 0.2, 0.2 * 2, 0.2 * 4};
  const sc::OnsetEstimate e = sc::estimate_onset(runs_of(amplitudes, {1, 2, 3, 4, 5}, 6));
  ASSERT_EQ(e.placement, sc::OnsetPlacement::estimated) << e.note;
  EXPECT_NEAR(e.median, 0.2, 1e-8);
  EXPECT_NEAR(e.low * e.high, 0.04, 1e-8);
  EXPECT_LT(e.low, 0.2 / 1.2);
  EXPECT_GT(e.high, 0.2 * 1.2);
  EXPECT_NEAR(e.chi2_quantile, 2.705543454095404, 1e-12);  // χ²₁ at 90 % = 1.6449²
  EXPECT_EQ(e.runs, 30);
  EXPECT_EQ(e.beyond, 15);
  EXPECT_TRUE(sc::onset_text(e).starts_with("0.2 (90 %: ")) << sc::onset_text(e);
}

TEST(OnsetEstimate, AllRunsOnOneSideGiveABound) {
  const std::vector<double> amplitudes = {1e-4, 0.01, 0.1, 0.3, 0.5, 0.7};
  const sc::OnsetEstimate none = sc::estimate_onset(runs_of(amplitudes, {0, 0, 0, 0, 0, 0}, 3));
  EXPECT_EQ(none.placement, sc::OnsetPlacement::above);
  EXPECT_EQ(none.low, 0.7);
  EXPECT_TRUE(std::isnan(none.median));
  EXPECT_EQ(sc::onset_text(none), "> 0.7");
  const sc::OnsetEstimate all = sc::estimate_onset(runs_of(amplitudes, {3, 3, 3, 3, 3, 3}, 3));
  EXPECT_EQ(all.placement, sc::OnsetPlacement::below);
  EXPECT_EQ(all.high, 1e-4);
  EXPECT_EQ(sc::onset_text(all), "< 0.0001");
}

TEST(OnsetEstimate, SeparatedRunsGiveTheGapNotANumber) {
  const std::vector<double> amplitudes = {1e-4, 0.01, 0.1, 0.3, 0.5, 0.7};
  // Complete separation: short up to 0.3, beyond from 0.5.
  const sc::OnsetEstimate gap = sc::estimate_onset(runs_of(amplitudes, {0, 0, 0, 0, 3, 3}, 3));
  EXPECT_EQ(gap.placement, sc::OnsetPlacement::between) << gap.note;
  EXPECT_EQ(gap.low, 0.3);
  EXPECT_EQ(gap.high, 0.5);
  EXPECT_EQ(sc::onset_text(gap), "between 0.3 and 0.5");
  // Quasi-complete: mixed at 0.5 alone (the collapse onset: one sample of three at
  // 0.5): the slope is not determined, the onset lies between the neighbours 0.3 and 0.7.
  const sc::OnsetEstimate one = sc::estimate_onset(runs_of(amplitudes, {0, 0, 0, 0, 1, 3}, 3));
  EXPECT_EQ(one.placement, sc::OnsetPlacement::between) << one.note;
  EXPECT_EQ(one.low, 0.3);
  EXPECT_EQ(one.high, 0.7);
  // Mixed at the largest amplitude only: a lower bound at its neighbour.
  const sc::OnsetEstimate top = sc::estimate_onset(runs_of(amplitudes, {0, 0, 0, 0, 0, 2}, 3));
  EXPECT_EQ(top.placement, sc::OnsetPlacement::above) << top.note;
  EXPECT_EQ(top.low, 0.5);
}

TEST(OnsetEstimate, AnIntervalRunningOffTheRangeOrAFlatFitIsABound) {
  // The fraction beyond rises to one half at the largest amplitude: Δσ₅₀ is near the top,
  // and the interval's upper end lies above the sampled range.
  const std::vector<double> amplitudes = {0.05, 0.1, 0.2, 0.4};
  const sc::OnsetEstimate off = sc::estimate_onset(runs_of(amplitudes, {0, 1, 1, 2}, 4));
  EXPECT_EQ(off.placement, sc::OnsetPlacement::above) << off.note;
  EXPECT_GT(off.low, 0.05);
  EXPECT_LT(off.low, 0.4);
  EXPECT_TRUE(std::isinf(off.high));
  // Half of the runs beyond at every amplitude: no slope, nothing placed.
  const sc::OnsetEstimate flat = sc::estimate_onset(runs_of(amplitudes, {2, 2, 2, 2}, 4));
  EXPECT_EQ(flat.placement, sc::OnsetPlacement::unplaced) << flat.note;
  EXPECT_EQ(sc::onset_text(flat), "not placed");
  // Beyond at the small amplitudes, short at the large: reversed, nothing placed.
  const sc::OnsetEstimate reversed = sc::estimate_onset(runs_of(amplitudes, {4, 3, 1, 0}, 4));
  EXPECT_EQ(reversed.placement, sc::OnsetPlacement::unplaced) << reversed.note;
}

TEST(OnsetEstimate, DoesNotDependOnTheOrderOfTheRunsNorOnTheSampleIds) {
  const std::vector<double> amplitudes = {0.05, 0.08, 0.12, 0.2, 0.3, 0.5, 0.8};
  std::mt19937_64 draw(11);
  std::vector<sc::OnsetObservation> runs = latent_sweep(amplitudes, 8, 0.2, 0.5, draw);
  const sc::OnsetEstimate first = sc::estimate_onset(runs);
  ASSERT_EQ(first.placement, sc::OnsetPlacement::estimated) << first.note;
  std::mt19937 rng(3);
  for (int shuffle = 0; shuffle < 5; ++shuffle) {
    std::shuffle(runs.begin(), runs.end(), rng);
    // New ids, in reverse order of the old (ids 1000 + 7 s).
    std::vector<sc::OnsetObservation> relabelled = runs;
    for (sc::OnsetObservation& r : relabelled) r.sample = 5'000'000'000 - (shuffle + 3) * r.sample;
    const sc::OnsetEstimate e = sc::estimate_onset(relabelled);
    EXPECT_EQ(e.placement, first.placement);
    EXPECT_EQ(e.median, first.median);  // bit for bit
    EXPECT_EQ(e.low, first.low);
    EXPECT_EQ(e.high, first.high);
    EXPECT_EQ(e.spread, first.spread);
  }
}

TEST(OnsetEstimate, RunsWithoutSamplesGiveTheBernoulliProbit) {
  // Each run without a sample id is a sample of its own, and its interval-censored term is
  // its Bernoulli probit term: the fit is the binomial probit over the runs. The numbers are
  // those of the binomial probit fit (Newton in (α, β) over the runs grouped by amplitude)
  // before samples were read, to the tolerance of its convergence (steps below 1e-10).
  const std::vector<double> amplitudes = {0.05, 0.08, 0.12, 0.2, 0.3, 0.5, 0.8};
  struct Case {
    std::vector<int> beyond;
    double median, low, high, spread;
  };
  const std::vector<Case> cases = {{{0, 1, 1, 3, 4, 5, 6},
                                    0.21094663289216475,
                                    0.15559308975497277,
                                    0.28896415589548213,
                                    0.72811086408577297},
                                   {{0, 0, 2, 1, 3, 6, 5},
                                    0.26996308262319352,
                                    0.19837353250750489,
                                    0.37997723902719743,
                                    0.75244346157879793}};
  for (const Case& c : cases) {
    std::vector<sc::OnsetObservation> runs = runs_of(amplitudes, c.beyond, 6);
    const sc::OnsetEstimate e = sc::estimate_onset(runs, {.small_sample = false});
    ASSERT_EQ(e.placement, sc::OnsetPlacement::estimated) << e.note;
    EXPECT_EQ(e.samples, 42);
    EXPECT_NEAR(e.median, c.median, 1e-8 * c.median);
    EXPECT_NEAR(e.low, c.low, 1e-8 * c.low);
    EXPECT_NEAR(e.high, c.high, 1e-8 * c.high);
    EXPECT_NEAR(e.spread, c.spread, 1e-8 * c.spread);
    EXPECT_EQ(e.threshold, e.chi2_quantile);
    // Distinct ids are the same: every run is still a sample of its own.
    for (std::size_t i = 0; i < runs.size(); ++i) runs[i].sample = static_cast<std::int64_t>(i);
    const sc::OnsetEstimate ids = sc::estimate_onset(runs, {.small_sample = false});
    EXPECT_NEAR(ids.median, c.median, 1e-8 * c.median);
    EXPECT_NEAR(ids.low, c.low, 1e-8 * c.low);
    // Calibrated to 42 samples the threshold is a little above χ²₁ (42 ln(1 + t²₄₁/41) with
    // t₄₁ = 1.6829 at 95 %): the same fit, a slightly wider interval.
    const sc::OnsetEstimate calibrated = sc::estimate_onset(runs);
    EXPECT_EQ(calibrated.median, ids.median);
    EXPECT_NEAR(calibrated.threshold, 42.0 * std::log1p(1.6829 * 1.6829 / 41.0), 2e-3);
    EXPECT_LT(calibrated.low, ids.low);
    EXPECT_GT(calibrated.high, ids.high);
  }
}

TEST(OnsetEstimate, ASamplesRunsAreOneOnsetNotIndependentTrials) {
  // Four samples, each run at every amplitude, whose onsets lie in (0.08, 0.12], (0.12, 0.2],
  // (0.2, 0.3] and (0.3, 0.5]. Read as independent trials the 28 runs place the onset as
  // tightly as 28 coin flips would; as four samples they are four censored observations of
  // ln(onset), and the interval is wider. The threshold for m = 4 is
  // 4 ln(1 + t₃²/3) with t₃ = 2.3534 (the 95 % quantile with 3 degrees of freedom).
  const std::vector<double> amplitudes = {0.05, 0.08, 0.12, 0.2, 0.3, 0.5, 0.8};
  const std::vector<double> onsets = {0.1, 0.15, 0.25, 0.4};
  std::vector<sc::OnsetObservation> runs;
  for (std::size_t s = 0; s < onsets.size(); ++s)
    for (const double a : amplitudes)
      runs.push_back({a, a >= onsets[s], static_cast<std::int64_t>(s)});
  const sc::OnsetEstimate samples = sc::estimate_onset(runs);
  ASSERT_EQ(samples.placement, sc::OnsetPlacement::estimated) << samples.note;
  EXPECT_EQ(samples.samples, 4);
  EXPECT_EQ(samples.runs, 28);
  EXPECT_NEAR(samples.threshold, 4.0 * std::log1p(2.3534 * 2.3534 / 3.0), 1e-3);
  // By symmetry of the intervals in ln Δσ about ln √(0.12 · 0.3)… only nearly: the grid is
  // not geometric, so the median is only between the middle intervals' ends.
  EXPECT_GT(samples.median, 0.12);
  EXPECT_LT(samples.median, 0.3);
  for (sc::OnsetObservation& r : runs) r.sample = -1;
  const sc::OnsetEstimate trials = sc::estimate_onset(runs, {.small_sample = false});
  ASSERT_EQ(trials.placement, sc::OnsetPlacement::estimated) << trials.note;
  EXPECT_GT(std::log(samples.high / samples.low), 1.5 * std::log(trials.high / trials.low));
}

TEST(OnsetEstimate, SamplesWhoseIntervalsOverlapGiveBetween) {
  // Three samples run at different amplitudes, onsets in (0.2, 0.5], (0.3, 0.8] and
  // (0.2, 0.5]: one onset for all in (0.3, 0.5] fits every sample, with no spread.
  const std::vector<sc::OnsetObservation> runs = {{0.1, false, 1}, {0.2, false, 1}, {0.5, true, 1},
                                                  {0.8, true, 1},  {0.1, false, 2}, {0.3, false, 2},
                                                  {0.8, true, 2},  {0.2, false, 3}, {0.5, true, 3}};
  const sc::OnsetEstimate gap = sc::estimate_onset(runs);
  EXPECT_EQ(gap.placement, sc::OnsetPlacement::between) << gap.note;
  EXPECT_EQ(gap.low, 0.3);
  EXPECT_EQ(gap.high, 0.5);
  EXPECT_EQ(gap.samples, 3);
  // A sample that falls back short above its first crossing is read at that crossing: sample
  // 4 is beyond at 0.3, short at 0.5 and beyond at 0.8, so its onset is in (0.2, 0.3]; pooled
  // as trials its short run at 0.5 would mix the runs. With it the common part is (0.3, 0.3]:
  // the intervals meet at 0.3 only, and the onset is between its neighbours 0.2 and 0.5.
  std::vector<sc::OnsetObservation> mixed = runs;
  for (const auto& [a, beyond] :
       {std::pair{0.1, false}, {0.2, false}, {0.3, true}, {0.5, false}, {0.8, true}})
    mixed.push_back({a, beyond, 4});
  const sc::OnsetEstimate meet = sc::estimate_onset(mixed);
  EXPECT_EQ(meet.placement, sc::OnsetPlacement::between) << meet.note;
  EXPECT_EQ(meet.low, 0.2);
  EXPECT_EQ(meet.high, 0.5);
  EXPECT_NE(meet.note.find("1 of 4 samples fall back"), std::string::npos) << meet.note;
  // Without sample 2 the others share (0.2, 0.3]: between 0.2 and 0.3.
  std::vector<sc::OnsetObservation> shared;
  for (const sc::OnsetObservation& r : mixed)
    if (r.sample != 2) shared.push_back(r);
  const sc::OnsetEstimate common = sc::estimate_onset(shared);
  EXPECT_EQ(common.placement, sc::OnsetPlacement::between) << common.note;
  EXPECT_EQ(common.low, 0.2);
  EXPECT_EQ(common.high, 0.3);
  // Every sample beyond at its smallest amplitude, even one that falls back later: "<".
  const sc::OnsetEstimate low = sc::estimate_onset(
      {{0.1, true, 1}, {0.2, true, 1}, {0.2, true, 2}, {0.3, false, 2}, {0.5, true, 2}});
  EXPECT_EQ(low.placement, sc::OnsetPlacement::below) << low.note;
  EXPECT_EQ(low.high, 0.1);
}

TEST(OnsetEstimate, BadInputIsAnError) {
  EXPECT_THROW(sc::estimate_onset({}), shakedown::Error);
  EXPECT_THROW(sc::estimate_onset({{0.0, true}}), shakedown::Error);
  EXPECT_THROW(sc::estimate_onset({{0.1, true}}, {.level = 1.0}), shakedown::Error);
}
