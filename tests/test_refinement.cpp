// Refining a DEM sweep (calibration/refinement.hpp) on synthetic ensembles whose samples
// each have one latent onset, ln(onset) ~ N(ln Δσ₅₀, spread²): a run is past the boundary
// when its amplitude is at or above its sample's onset. The refinement is run to its end as
// a sweep would run it, each round's runs "made" by evaluating that rule.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>

#include "calibration/ensemble.hpp"
#include "calibration/reference_limits.hpp"
#include "calibration/refinement.hpp"
#include "common/error.hpp"

namespace sc = shakedown::calibration;

namespace {

/// An ensemble of latent onsets, one per seed, drawn on first use from the seed alone (a new
/// sample's onset does not depend on when it is added).
struct LatentEnsemble {
  double median = 0.25, spread = 0.3;
  std::uint64_t draw = 0;  ///< which ensemble of many
  std::map<std::uint64_t, double> onsets;
  double onset(std::uint64_t seed) {
    auto it = onsets.find(seed);
    if (it != onsets.end()) return it->second;
    std::mt19937_64 rng(draw * 1'000'003 + seed);
    std::normal_distribution<double> ln_onset(std::log(median), spread);
    return onsets[seed] = std::exp(ln_onset(rng));
  }
  sc::DemClassification run(std::uint64_t seed, double amplitude) {
    sc::DemClassification c;
    c.amplitude = amplitude;
    c.sample_seed = static_cast<std::int64_t>(seed);
    c.regime =
        amplitude >= onset(seed) ? sc::DemRegime::ratcheting : sc::DemRegime::plastic_shakedown;
    return c;
  }
};

struct Refined {
  std::vector<sc::DemClassification> runs;
  std::vector<sc::RefinePlan> plans;  ///< one per round planned, the last one the stop
  sc::RefineState state;
};

/// The sweep seeds × amplitudes, then rounds until the plan stops.
Refined refine(LatentEnsemble& ensemble, const std::vector<std::uint64_t>& seeds,
               const std::vector<double>& amplitudes, const sc::RefineOptions& options) {
  Refined out;
  out.state.seeds = seeds;
  const auto make = [&](std::uint64_t seed, double a) {
    out.runs.push_back(ensemble.run(seed, a));
    out.state.design.push_back({seed, a, ""});
    ++out.state.runs;
    out.state.core_seconds += 10.0;  // every run costs 10 core-seconds
    out.state.longest_run_seconds = 10.0;
  };
  for (std::uint64_t s : seeds)
    for (double a : amplitudes) make(s, a);
  for (;;) {
    sc::RefinePlan plan = sc::plan_refinement(sc::dem_limits(out.runs), out.state, options);
    out.plans.push_back(plan);
    if (plan.stop != sc::RefineStop::none) break;
    for (std::uint64_t s : plan.seeds) out.state.seeds.push_back(s);
    for (const sc::PlannedRun& r : plan.runs) make(r.seed, r.amplitude);
    ++out.state.round;
  }
  return out;
}

sc::RefineOptions ratcheting_only(double ratio) {
  sc::RefineOptions o;
  o.ratio = ratio;
  o.onsets = {sc::Onset::ratcheting};
  return o;
}

const std::vector<double> kGrid = {1e-4, 0.01, 0.1, 0.3, 0.5, 0.7};

/// x to 3 significant digits, as the planner names amplitudes.
double three_digit(double x) {
  const double scale = std::pow(10.0, 2 - std::floor(std::log10(x)));
  return std::round(x * scale) / scale;
}

}  // namespace

TEST(Refinement, NewAmplitudesGoBetweenNeighboursWhoseRunsDisagree) {
  LatentEnsemble ensemble;
  ensemble.draw = 3;
  sc::RefineOptions options = ratcheting_only(1.5);
  options.max_rounds = 1;
  const Refined r = refine(ensemble, {1, 2, 3}, kGrid, options);
  ASSERT_EQ(r.plans.size(), 2u);
  const sc::RefinePlan& first = r.plans.front();
  ASSERT_EQ(first.stop, sc::RefineStop::none);
  ASSERT_FALSE(first.runs.empty());
  const sc::DemLimits before = sc::dem_limits(
      std::vector<sc::DemClassification>(r.runs.begin(), r.runs.begin() + 3 * kGrid.size()));
  for (const sc::PlannedRun& p : first.runs) {
    if (p.reason.rfind("between", 0) != 0) continue;
    SCOPED_TRACE(p.reason);
    // Its neighbours on the grid: the runs there disagree (not all on one side at both).
    const auto hi = std::upper_bound(kGrid.begin(), kGrid.end(), p.amplitude);
    ASSERT_TRUE(hi != kGrid.begin() && hi != kGrid.end());
    const double a = *(hi - 1), b = *hi;
    EXPECT_NEAR(p.amplitude, std::sqrt(a * b), 0.005 * std::sqrt(a * b)) << "3 digits";
    int beyond_a = 0, beyond_b = 0;
    for (const auto& c : before.runs) {
      if (c.amplitude == a) beyond_a += c.regime >= sc::DemRegime::ratcheting;
      if (c.amplitude == b) beyond_b += c.regime >= sc::DemRegime::ratcheting;
    }
    EXPECT_FALSE((beyond_a == 0 && beyond_b == 0) || (beyond_a == 3 && beyond_b == 3));
  }
  // Every new amplitude runs on every sample of the sweep.
  std::map<double, int> per_amplitude;
  for (const sc::PlannedRun& p : first.runs)
    if (std::find(first.seeds.begin(), first.seeds.end(), p.seed) == first.seeds.end())
      ++per_amplitude[p.amplitude];
  for (const auto& [a, n] : per_amplitude) EXPECT_EQ(n, 3) << a;
  EXPECT_EQ(r.plans.back().stop, sc::RefineStop::rounds);
}

TEST(Refinement, StopsOnceTheIntervalIsWithinTheRatio) {
  // Enough budget: the refinement ends narrow, with the interval it reports within the
  // ratio, in each of 20 ensembles.
  for (std::uint64_t draw = 0; draw < 20; ++draw) {
    SCOPED_TRACE(draw);
    LatentEnsemble ensemble;
    ensemble.draw = draw;
    sc::RefineOptions options = ratcheting_only(1.5);
    options.max_rounds = 40;
    const Refined r = refine(ensemble, {1, 2, 3}, kGrid, options);
    const sc::RefinePlan& last = r.plans.back();
    ASSERT_EQ(last.stop, sc::RefineStop::narrow) << last.reason;
    ASSERT_EQ(last.onsets.size(), 1u);
    EXPECT_LE(last.onsets[0].width, 1.5);
    EXPECT_LE(last.onsets[0].estimate.high / last.onsets[0].estimate.low, 1.5);
  }
}

TEST(Refinement, StopsAtTheRunBudgetWithoutExceedingIt) {
  LatentEnsemble ensemble;
  sc::RefineOptions options = ratcheting_only(1.05);  // not reachable in 30 runs
  options.max_runs = 30;
  const Refined r = refine(ensemble, {1, 2, 3}, kGrid, options);
  EXPECT_EQ(r.plans.back().stop, sc::RefineStop::runs) << r.plans.back().reason;
  EXPECT_LE(r.state.runs, 30);
  EXPECT_GT(r.state.runs, 18) << "the budget left room for a round";
}

TEST(Refinement, StopsAtTheCoreSecondBudgetFromTheCostPerRunSoFar) {
  LatentEnsemble ensemble;
  sc::RefineOptions options = ratcheting_only(1.05);
  options.max_core_seconds = 305.0;  // 10 s per run: at most 30 runs
  const Refined r = refine(ensemble, {1, 2, 3}, kGrid, options);
  EXPECT_EQ(r.plans.back().stop, sc::RefineStop::time) << r.plans.back().reason;
  EXPECT_LE(r.state.core_seconds, 305.0);
}

TEST(Refinement, AnOnsetNoRunReachesWidensTheRangeUpwards) {
  LatentEnsemble ensemble;
  ensemble.median = 5.0;  // far above the grid
  ensemble.spread = 0.01;
  sc::RefineOptions options = ratcheting_only(1.5);
  options.max_rounds = 1;
  const Refined r = refine(ensemble, {1, 2}, {0.1, 0.3}, options);
  const sc::RefinePlan& first = r.plans.front();
  ASSERT_EQ(first.stop, sc::RefineStop::none);
  ASSERT_EQ(first.runs.size(), 2u);
  for (const sc::PlannedRun& p : first.runs) EXPECT_DOUBLE_EQ(p.amplitude, 0.6);
  EXPECT_TRUE(first.seeds.empty());
}

TEST(Refinement, ASplitEnsembleGetsNewSamplesThatBracketTheirOwnOnsets) {
  // Every sample between 0.3 and 0.5 but one: an ensemble split at 0.3 on a fine grid.
  std::vector<sc::DemClassification> runs;
  sc::RefineState state;
  state.seeds = {4, 7, 9};
  for (std::uint64_t s : state.seeds)
    for (double a : {0.2, 0.25, 0.3, 0.35}) {
      sc::DemClassification c;
      c.amplitude = a;
      c.sample_seed = static_cast<std::int64_t>(s);
      const double onset = s == 4 ? 0.22 : 0.32;
      c.regime = a >= onset ? sc::DemRegime::ratcheting : sc::DemRegime::plastic_shakedown;
      runs.push_back(c);
      state.design.push_back({s, a, ""});
      ++state.runs;
    }
  sc::RefineOptions options = ratcheting_only(1.1);
  options.samples_per_round = 2;
  const sc::RefinePlan plan = sc::plan_refinement(sc::dem_limits(runs), state, options);
  ASSERT_EQ(plan.stop, sc::RefineStop::none) << plan.reason;
  EXPECT_EQ(plan.seeds, (std::vector<std::uint64_t>{10, 11})) << "after the largest seed";
  for (std::uint64_t seed : plan.seeds) {
    std::vector<double> at;
    for (const sc::PlannedRun& p : plan.runs)
      if (p.seed == seed) at.push_back(p.amplitude);
    ASSERT_FALSE(at.empty());
    // From the last amplitude with every run short (0.2) to the first with every run past
    // (0.35): each new sample's own onset is bracketed.
    EXPECT_DOUBLE_EQ(*std::min_element(at.begin(), at.end()), 0.2) << seed;
    EXPECT_DOUBLE_EQ(*std::max_element(at.begin(), at.end()), 0.35) << seed;
  }
}

TEST(Refinement, AGridFinerThanTheSpreadGetsSamplesNotAmplitudes) {
  // Six samples on amplitudes 1.25 apart (wider than √1.5) with onsets spread by 0.5 in
  // ln Δσ: each sample's onset is bracketed more finely than the samples differ, so the
  // round adds samples and no amplitude. With a spread of 0.02 the same grid is split.
  std::vector<double> grid;
  for (double a = 0.1; a < 0.65; a *= 1.25) grid.push_back(three_digit(a));
  const std::vector<std::uint64_t> seeds = {1, 2, 3, 4, 5, 6};
  int wide = 0;
  for (std::uint64_t draw = 0; draw < 10; ++draw) {
    SCOPED_TRACE(draw);
    LatentEnsemble ensemble;
    ensemble.draw = draw;
    ensemble.spread = 0.5;
    sc::RefineOptions options = ratcheting_only(1.5);
    options.max_rounds = 1;
    const Refined r = refine(ensemble, seeds, grid, options);
    const sc::RefinePlan& first = r.plans.front();
    ASSERT_EQ(first.onsets.size(), 1u);
    const sc::OnsetEstimate& e = first.onsets[0].estimate;
    if (e.placement != sc::OnsetPlacement::estimated || !(e.spread > std::log(1.25))) continue;
    ++wide;
    ASSERT_EQ(first.stop, sc::RefineStop::none) << first.reason;
    EXPECT_FALSE(first.seeds.empty());
    for (const sc::PlannedRun& p : first.runs)
      EXPECT_NE(std::find(first.seeds.begin(), first.seeds.end(), p.seed), first.seeds.end())
          << p.amplitude << " on an old sample: " << p.reason;
  }
  EXPECT_GE(wide, 5) << "too few draws had a fitted spread wider than the grid";

  LatentEnsemble narrow;
  narrow.spread = 0.02;
  narrow.median = 0.27;
  sc::RefineOptions options = ratcheting_only(1.05);
  options.max_rounds = 1;
  const Refined r = refine(narrow, seeds, grid, options);
  const sc::RefinePlan& first = r.plans.front();
  ASSERT_EQ(first.stop, sc::RefineStop::none) << first.reason;
  const bool split_grid = std::any_of(first.runs.begin(), first.runs.end(), [&](const auto& p) {
    return std::find(grid.begin(), grid.end(), p.amplitude) == grid.end() &&
           p.reason.rfind("between", 0) == 0;
  });
  EXPECT_TRUE(split_grid) << first.reason;
}

TEST(Refinement, ThePlanDoesNotDependOnTheOrderOfTheRuns) {
  LatentEnsemble ensemble;
  ensemble.draw = 5;
  std::vector<sc::DemClassification> runs;
  sc::RefineState state;
  state.seeds = {1, 2, 3};
  for (std::uint64_t s : state.seeds)
    for (double a : kGrid) {
      runs.push_back(ensemble.run(s, a));
      state.design.push_back({s, a, ""});
    }
  state.runs = static_cast<int>(runs.size());
  const sc::RefinePlan a = sc::plan_refinement(sc::dem_limits(runs), state);
  std::reverse(runs.begin(), runs.end());
  std::mt19937_64 rng(1);
  std::shuffle(runs.begin() + 3, runs.end(), rng);
  const sc::RefinePlan b = sc::plan_refinement(sc::dem_limits(runs), state);
  ASSERT_EQ(a.runs.size(), b.runs.size());
  for (std::size_t i = 0; i < a.runs.size(); ++i) {
    EXPECT_EQ(a.runs[i].seed, b.runs[i].seed);
    EXPECT_EQ(a.runs[i].amplitude, b.runs[i].amplitude);
  }
  EXPECT_EQ(a.seeds, b.seeds);
}

TEST(Refinement, BadOptionsNameTheirRange) {
  sc::RefineOptions o;
  o.ratio = 1.0;
  try {
    sc::validate(o, "dem sweep --refine");
    FAIL() << "ratio 1 accepted";
  } catch (const shakedown::Error& e) {
    EXPECT_NE(std::string(e.what()).find("allowed > 1 … 100"), std::string::npos) << e.what();
  }
  o = {};
  o.max_rounds = 0;
  EXPECT_THROW(sc::validate(o, "x"), shakedown::Error);
}

TEST(Refinement, TheRefinedIntervalCoversTheTrueOnsetAtItsLevel) {
  // A design that puts runs where the answer is may bias the estimate it then reports; over
  // 400 ensembles refined to a factor 1.5, the 90 % interval still holds the true Δσ₅₀ = 0.25
  // at its level. The binomial standard error of the coverage is √(0.9·0.1/400) = 0.015:
  // ±3 of them.
  int covered = 0;
  double samples = 0.0;
  constexpr int kDraws = 400;
  for (std::uint64_t draw = 0; draw < kDraws; ++draw) {
    LatentEnsemble ensemble;
    ensemble.draw = draw;
    sc::RefineOptions options = ratcheting_only(1.5);
    options.max_rounds = 40;
    const Refined r = refine(ensemble, {1, 2, 3}, kGrid, options);
    ASSERT_EQ(r.plans.back().stop, sc::RefineStop::narrow) << draw;
    const sc::OnsetEstimate& e = r.plans.back().onsets[0].estimate;
    covered += e.low <= ensemble.median && ensemble.median <= e.high;
    samples += static_cast<double>(r.state.seeds.size());
  }
  const double coverage = static_cast<double>(covered) / kDraws;
  EXPECT_NEAR(coverage, 0.90, 3 * 0.015) << covered << " of " << kDraws;
  // A factor 1.5 at a spread of 0.3 in ln(onset) takes about (2 · 1.645 · 0.3 / ln 1.5)² ≈ 6
  // samples for a normal mean; the censoring by the amplitudes costs a few more.
  EXPECT_GT(samples / kDraws, 5.0);
  EXPECT_LT(samples / kDraws, 14.0);
}

TEST(LimitsCsv, AnOnsetWithNoRunToEstimateItFromIsNanNotZero) {
  // Runs at Δσ = 0 only: no estimate on a log scale, so its numbers are not numbers.
  sc::DemClassification c;
  c.amplitude = 0.0;
  c.sample_seed = 1;
  c.regime = sc::DemRegime::viscous_shakedown;
  const std::string csv = sc::limits_csv(sc::dem_limits(std::vector<sc::DemClassification>{c}));
  const std::string row = csv.substr(csv.find("\nratcheting,") + 1);
  // … runs, beyond, samples, placement, median, low, high, spread_ln, level, …
  EXPECT_NE(row.find(",0,0,0,not placed,nan,nan,nan,nan,nan,"), std::string::npos) << row;
}

// ---------------------------------------------------------------------------------------
// A larger sweep's limits table read back (calibration/reference_limits.hpp).
// ---------------------------------------------------------------------------------------

namespace {

std::string write_text(const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path) << text;
  return path;
}

/// Latent-onset runs of `seeds` samples on a fine grid (as LatentEnsemble), classified.
sc::DemLimits latent_limits(double median, int seeds, std::uint64_t draw) {
  LatentEnsemble ensemble;
  ensemble.median = median;
  ensemble.draw = draw;
  std::vector<sc::DemClassification> runs;
  for (std::uint64_t s = 1; s <= static_cast<std::uint64_t>(seeds); ++s)
    for (double a = 0.1; a < 0.8; a *= 1.15) runs.push_back(ensemble.run(s, a));
  return sc::dem_limits(runs);
}

}  // namespace

TEST(ReferenceLimits, ReadsBackWhatLimitsCsvWrites) {
  const sc::DemLimits limits = latent_limits(0.3, 12, 1);
  const std::string file = write_text("reference_round_trip.csv", sc::limits_csv(limits));
  const sc::ReferenceLimits ref = sc::read_reference_limits(file);
  ASSERT_EQ(ref.onsets.size(), limits.limits.size());
  for (std::size_t i = 0; i < ref.onsets.size(); ++i) {
    const sc::OnsetEstimate &a = ref.onsets[i].estimate, &b = limits.limits[i].estimate;
    EXPECT_EQ(ref.onsets[i].onset, limits.limits[i].onset);
    EXPECT_EQ(a.placement, b.placement);
    EXPECT_EQ(a.runs, b.runs);
    EXPECT_EQ(a.samples, b.samples);
    if (b.runs > 0 && b.placement == sc::OnsetPlacement::estimated) {
      // 17 significant digits: the numbers come back exactly.
      EXPECT_EQ(a.median, b.median);
      EXPECT_EQ(a.low, b.low);
      EXPECT_EQ(a.high, b.high);
      EXPECT_EQ(sc::onset_text(a), sc::onset_text(b));
    }
  }
  EXPECT_EQ(ref.samples, 12);
}

TEST(ReferenceLimits, TellsInsideOverlappingAndDisjointIntervals) {
  // A latent ensemble (onsets around 0.3) against itself: inside (equal ranges); ranges
  // made by hand against 0.25 … 0.4; an ensemble whose onsets lie around 0.65 with a narrow
  // spread against the first: disjoint.
  const sc::DemLimits twelve = latent_limits(0.3, 12, 1);
  const sc::ReferenceLimits ref =
      sc::read_reference_limits(write_text("reference_twelve.csv", sc::limits_csv(twelve)));
  const auto ratcheting = [](const std::vector<sc::ReferenceComparison>& rows) {
    for (const sc::ReferenceComparison& c : rows)
      if (c.onset == sc::Onset::ratcheting) return c;
    ADD_FAILURE() << "no ratcheting row";
    return sc::ReferenceComparison{};
  };
  const sc::ReferenceComparison same = ratcheting(sc::compare_with_reference(twelve, ref));
  ASSERT_EQ(same.here.placement, sc::OnsetPlacement::estimated);
  EXPECT_EQ(same.relation, sc::ReferenceRelation::inside);
  EXPECT_DOUBLE_EQ(same.width_here, same.width_reference);

  // The relation of two ranges, by construction: the reference's interval 0.25 … 0.4.
  sc::ReferenceLimits fixed;
  fixed.onsets.push_back({sc::Onset::ratcheting, {}});
  sc::OnsetEstimate& r = fixed.onsets[0].estimate;
  r.placement = sc::OnsetPlacement::estimated;
  r.low = 0.25;
  r.high = 0.4;
  r.runs = 30;
  struct Case {
    sc::OnsetPlacement placement;
    double low, high;
    sc::ReferenceRelation relation;
  };
  using P = sc::OnsetPlacement;
  using R = sc::ReferenceRelation;
  const double inf = std::numeric_limits<double>::infinity();
  for (const Case& k :
       {Case{P::estimated, 0.3, 0.35, R::inside}, Case{P::between, 0.2, 0.5, R::contains},
        Case{P::estimated, 0.35, 0.6, R::overlaps}, Case{P::estimated, 0.5, 0.7, R::disjoint},
        Case{P::above, 0.45, inf, R::disjoint}, Case{P::above, 0.3, inf, R::overlaps},
        Case{P::below, 0.0, 0.2, R::disjoint}, Case{P::unplaced, 0.1, 0.7, R::not_compared},
        Case{P::between, 0.4, 0.5, R::disjoint}, Case{P::between, 0.2, 0.25, R::disjoint},
        Case{P::estimated, NAN, 0.3, R::not_compared}}) {
    sc::DemLimits here;
    here.limits.emplace_back();
    here.limits[0].onset = sc::Onset::ratcheting;
    here.limits[0].estimate.placement = k.placement;
    here.limits[0].estimate.low = k.low;
    here.limits[0].estimate.high = k.high;
    here.limits[0].estimate.runs = 10;
    const sc::ReferenceComparison c = ratcheting(sc::compare_with_reference(here, fixed));
    EXPECT_EQ(c.relation, k.relation)
        << sc::to_string(k.placement) << " " << k.low << " … " << k.high;
  }

  LatentEnsemble far;
  far.median = 0.65;
  far.spread = 0.02;
  std::vector<sc::DemClassification> runs;
  for (std::uint64_t s = 1; s <= 6; ++s)
    for (double a : {0.3, 0.5, 0.6, 0.7, 0.8}) runs.push_back(far.run(s, a));
  const sc::ReferenceComparison apart =
      ratcheting(sc::compare_with_reference(sc::dem_limits(runs), ref));
  ASSERT_LT(ref.onsets[1].estimate.high, 0.55) << "the reference's interval ends below 0.55";
  EXPECT_EQ(apart.relation, sc::ReferenceRelation::disjoint) << sc::onset_text(apart.here);
}

TEST(ReferenceLimits, ABadTableNamesTheFileTheLineAndTheColumn) {
  const auto error = [](const std::string& text) {
    try {
      sc::read_reference_limits(write_text("reference_bad.csv", text));
    } catch (const shakedown::Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(error("a [1],b [1]\n1,2\n").find(":1: no column \"onset\""), std::string::npos);
  const std::string good = sc::limits_csv(latent_limits(0.3, 3, 2));
  std::string bad = good;
  bad.replace(bad.find("\nratcheting,") + 1, 10, "ratchets!!");
  EXPECT_NE(error(bad).find(":3: unknown onset \"ratchets!!\""), std::string::npos) << error(bad);
  bad = good;
  // The ratcheting row's placement, the 11th field.
  std::size_t at = bad.find("\nratcheting,") + 1;
  for (int field = 0; field < 10; ++field) at = bad.find(',', at) + 1;
  bad.replace(at, bad.find(',', at) - at, "somewhere");
  EXPECT_NE(error(bad).find("unknown placement \"somewhere\""), std::string::npos) << error(bad);
  EXPECT_NE(error("").find("empty"), std::string::npos);
  const std::size_t second = good.find("\nratcheting,") + 1;
  const std::string twice = good + good.substr(second, good.find('\n', second) + 1 - second);
  EXPECT_NE(error(twice).find(":5: the onset \"ratcheting\" a second time"), std::string::npos)
      << error(twice);
  // CR LF lines read as LF ones.
  std::string crlf;
  for (char ch : good) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  const sc::ReferenceLimits a = sc::read_reference_limits(write_text("reference_lf.csv", good));
  const sc::ReferenceLimits b = sc::read_reference_limits(write_text("reference_crlf.csv", crlf));
  ASSERT_EQ(a.onsets.size(), b.onsets.size());
  for (std::size_t i = 0; i < a.onsets.size(); ++i) {
    EXPECT_EQ(a.onsets[i].estimate.placement, b.onsets[i].estimate.placement);
    EXPECT_EQ(a.onsets[i].estimate.runs, b.onsets[i].estimate.runs);
  }
}
