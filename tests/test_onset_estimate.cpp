// The onset of a regime as a probit fit over the runs of a sweep: coverage of the
// profile-likelihood interval on ensembles drawn from a known probit, the bounds for sweeps
// the data cannot place, and independence of the order of the runs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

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

TEST(OnsetEstimate, IntervalCoversTheTrueOnsetAtItsLevel) {
  // A probit in ln Δσ with Δσ₅₀ = 0.2 and a spread of ln(onset) over samples of 0.5, sampled
  // like a refined sweep: 8 samples at 7 amplitudes around it. Of 400 ensembles the 90 %
  // interval must cover 0.2 in 90 % of them, within 2.5 binomial standard errors
  // (√(0.9 · 0.1 / 400) = 0.015); the draws are fixed by the seed.
  const double truth = 0.2, spread = 0.5;
  const std::vector<double> amplitudes = {0.05, 0.08, 0.12, 0.2, 0.3, 0.5, 0.8};
  std::mt19937_64 rng(20261224);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const int draws = 400, samples = 8;
  int covered = 0, estimated = 0;
  for (int d = 0; d < draws; ++d) {
    std::vector<sc::OnsetObservation> runs;
    for (const double a : amplitudes)
      for (int s = 0; s < samples; ++s) {
        const double p = 0.5 * std::erfc(-std::log(a / truth) / spread / std::sqrt(2.0));
        runs.push_back({a, uniform(rng) < p});
      }
    const sc::OnsetEstimate e = sc::estimate_onset(runs);
    if (e.placement == sc::OnsetPlacement::estimated) {
      ++estimated;
      EXPECT_LT(e.low, e.median);
      EXPECT_LT(e.median, e.high);
      EXPECT_GE(e.low, amplitudes.front());
      EXPECT_LE(e.high, amplitudes.back());
    }
    covered += contains(e, truth) ? 1 : 0;
  }
  // The design places the onset well: bounds (separated draws) are rare, so the coverage
  // is that of the interval.
  EXPECT_GE(estimated, 0.95 * draws);
  const double coverage = static_cast<double>(covered) / draws;
  RecordProperty("coverage", std::to_string(coverage));
  RecordProperty("estimated", std::to_string(estimated));
  EXPECT_NEAR(coverage, 0.90, 2.5 * std::sqrt(0.9 * 0.1 / draws));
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

TEST(OnsetEstimate, DoesNotDependOnTheOrderOfTheRuns) {
  const std::vector<double> amplitudes = {0.05, 0.08, 0.12, 0.2, 0.3, 0.5, 0.8};
  std::vector<sc::OnsetObservation> runs = runs_of(amplitudes, {0, 1, 1, 3, 4, 5, 6}, 6);
  const sc::OnsetEstimate first = sc::estimate_onset(runs);
  ASSERT_EQ(first.placement, sc::OnsetPlacement::estimated) << first.note;
  std::mt19937 rng(3);
  for (int shuffle = 0; shuffle < 5; ++shuffle) {
    std::shuffle(runs.begin(), runs.end(), rng);
    const sc::OnsetEstimate e = sc::estimate_onset(runs);
    EXPECT_EQ(e.placement, first.placement);
    EXPECT_EQ(e.median, first.median);  // bit for bit
    EXPECT_EQ(e.low, first.low);
    EXPECT_EQ(e.high, first.high);
    EXPECT_EQ(e.spread, first.spread);
  }
}

TEST(OnsetEstimate, BadInputIsAnError) {
  EXPECT_THROW(sc::estimate_onset({}), shakedown::Error);
  EXPECT_THROW(sc::estimate_onset({{0.0, true}}), shakedown::Error);
  EXPECT_THROW(sc::estimate_onset({{0.1, true}}, {.level = 1.0}), shakedown::Error);
}
