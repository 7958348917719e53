// The validation misfit judged against its noise (calibration/validation_verdict.hpp): the
// pieces against their closed forms, then the verdict on synthetic ensembles whose samples
// are a known expected response plus AR(1) noise along the cycles, through the misfit's own
// points (compare_points): the noise test's false rejections, and the decision on a model
// with a known systematic error.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "calibration/detail/fit_misfit.hpp"
#include "calibration/fit.hpp"
#include "calibration/validation_verdict.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/path.hpp"

using namespace shakedown;
using namespace shakedown::calibration;

namespace {

// The material of test_calibration_fit (G, K, R_1, R_n, H_1, H_{n−1}, recall, d_0, M_d, the
// rest off): at Δσ = 0.1 … 0.3 it yields on several surfaces and ratchets.
const std::vector<double> kTruth = {0.05, 0.08, 4e-6, 1.2e-4, 0.3, 0.01, 0.3, 0.0, 1.0, 0.0,
                                    0.0,  0.0,  0.0,  0.0,    0.0, 0.0,  0.0, 0.0, 0.0};
constexpr double kP0 = 6e-4, kPeriod = 1000.0;
constexpr int kCycles = 40;
const std::vector<double> kAmplitudes = {0.1, 0.2, 0.3};
/// The four measures compared by default (eps_v is 0 without dilatancy; loops are off).
const char* const kMeasured[] = {"gamma", "dgamma_dN", "resilient_strain", "loop_dissipation"};

FitSpec spec() {
  FitSpec s;
  s.source = "test_validation_verdict";
  s.surfaces = 6;
  for (std::size_t i = 0; i < parameter_names().size(); ++i) {
    ParameterSpec p;
    p.name = parameter_names()[i];
    p.value = kTruth[i];
    s.parameters.push_back(p);
  }
  s.floor_fraction = 0.0;  // the relative scale is then the plain RMS of the centre
  s.threads = 1;
  // The four per-cycle measures the synthetic noise is drawn on (kMeasured), cycle by cycle;
  // the tail rate, one point per group, is judged in ThePointsAreTheMisfitsOwn.
  s.weight_dgamma_dN = 1.0;
  s.weight_tail_rate = 0.0;
  return s;
}

const plasticity::ModelParameters& truth_model() {
  static const plasticity::ModelParameters model = model_from_parameters(spec(), kTruth);
  return model;
}

/// The expected response: the model's /cycles table at each amplitude.
const std::vector<Table>& expected_cycles() {
  static const std::vector<Table> tables = [] {
    std::vector<Table> out;
    for (double a : kAmplitudes) {
      plasticity::IntegrationOptions o;
      o.integrator = plasticity::Integrator::exact;
      out.push_back(plasticity::simulate(
                        truth_model(), plasticity::cyclic_biaxial_path(kP0, a, kPeriod, kCycles), o)
                        .cycles);
    }
    return out;
  }();
  return tables;
}

/// The DEM's noise as these tests draw it: per sample, `level` × the measure's RMS, AR(1)
/// along the cycles with lag-1 correlation `lag1`, independent between samples. A sample's
/// measures and amplitudes share its noise (one series per sample, as a softer sample is
/// softer in every measure and at every amplitude), unless `shared` is false: then every
/// (sample, amplitude, measure) draws its own.
struct Noise {
  double level = 0.5;
  double lag1 = 0.8;
  bool shared = true;
};

/// `samples` samples at each amplitude of kAmplitudes: the expected response times (1 + bias)
/// plus Noise, as in-memory DEM runs (one ensemble per amplitude, the samples' seeds 0 … n − 1).
std::vector<DemRun> draw_ensembles(std::mt19937_64& rng, int samples, Noise noise,
                                   double bias = 0.0) {
  std::normal_distribution<double> xi(0.0, 1.0);
  const auto series = [&] {  // stationary from the first cycle
    std::vector<double> ar(kCycles);
    ar[0] = xi(rng);
    for (int N = 1; N < kCycles; ++N)
      ar[N] = noise.lag1 * ar[N - 1] + std::sqrt(1.0 - noise.lag1 * noise.lag1) * xi(rng);
    return ar;
  };
  std::vector<std::vector<double>> of_sample;
  for (int k = 0; k < samples; ++k) of_sample.push_back(series());
  std::vector<DemRun> runs;
  for (std::size_t a = 0; a < kAmplitudes.size(); ++a)
    for (int k = 0; k < samples; ++k) {
      DemRun r;
      r.file = fmt::format("amp_{}_seed_{}", kAmplitudes[a], k);
      r.p0 = kP0;
      r.amplitude = kAmplitudes[a];
      r.period = kPeriod;
      r.cycles = kCycles;
      r.sample_seed = k;
      r.complete = true;
      r.path = plasticity::cyclic_biaxial_path(kP0, kAmplitudes[a], kPeriod, kCycles);
      r.cycle_table = expected_cycles()[a];
      for (const char* name : kMeasured) {
        auto& v = r.cycle_table.columns()[r.cycle_table.index_of(name)].values;
        double rms = 0.0;
        for (double x : v) rms += x * x / static_cast<double>(v.size());
        rms = std::sqrt(rms);
        const std::vector<double> ar = noise.shared ? of_sample[k] : series();
        for (std::size_t N = 0; N < v.size(); ++N)
          v[N] = v[N] * (1.0 + bias) + noise.level * rms * ar[N];
      }
      runs.push_back(std::move(r));
    }
  return runs;
}

/// The systematic relative misfit of the truth against an expected response (1 + bias) times
/// it, with the noise-free scale: (bias / (1 + bias))² at every point.
double systematic_of(double bias) {
  return bias * bias / ((1.0 + bias) * (1.0 + bias));
}
/// The bias whose systematic relative misfit is `systematic` (> 0 side).
double bias_for(double systematic) {
  return std::sqrt(systematic) / (1.0 - std::sqrt(systematic));
}

/// The rate's binomial tolerance: 3 standard deviations of a rate p over `draws`.
double binomial_tolerance(double p, int draws) {
  return 3.0 * std::sqrt(p * (1.0 - p) / draws);
}

}  // namespace

// ---------------------------------------------------------------------------------------
// The pieces.
// ---------------------------------------------------------------------------------------

TEST(ValidationVerdict, TheEffectivePointsOfAnAr1SeriesAreTheClosedForm) {
  // Σ_ij a^|i−j| = K (1 + a)/(1 − a) − 2a (1 − a^K)/(1 − a)², a = φ².
  for (int k : {1, 2, 5, 50, 400})
    for (double phi : {0.0, 0.3, -0.5, 0.8, 0.95}) {
      const double a = phi * phi;
      const double closed =
          k * (1 + a) / (1 - a) - 2 * a * (1 - std::pow(a, k)) / ((1 - a) * (1 - a));
      EXPECT_NEAR(squared_correlation_sum(k, phi), closed, 1e-9 * closed) << k << " " << phi;
    }
  EXPECT_DOUBLE_EQ(effective_points(50, 0.0), 50.0);  // independent points
  EXPECT_DOUBLE_EQ(effective_points(50, 1.0), 1.0);   // one level shared by all
  // Long series: K (1 − φ²)/(1 + φ²), 1e4 points at φ = 0.8: 10⁴ × 0.36/1.64, less the ends'
  // 2a/(1 − a)² / K relative.
  EXPECT_NEAR(effective_points(10000, 0.8), 10000 * 0.36 / 1.64, 0.01 * 10000 * 0.36 / 1.64);
}

TEST(ValidationVerdict, TheFQuantileIsTheTabulatedOne) {
  // 95 % points of F(ν1, ν2) (Abramowitz & Stegun table 26.9; NIST/SEMATECH).
  EXPECT_NEAR(f_quantile(1, 1, 0.95), 161.45, 0.01);
  EXPECT_NEAR(f_quantile(5, 10, 0.95), 3.3258, 1e-4);
  EXPECT_NEAR(f_quantile(10, 20, 0.95), 2.3479, 1e-4);
  EXPECT_NEAR(f_quantile(4, 12, 0.95), 3.2592, 1e-4);
  EXPECT_NEAR(f_quantile(30, 60, 0.95), 1.6491, 1e-4);
  // Real degrees of freedom lie between their integer neighbours'.
  const double between = f_quantile(7.5, 15.5, 0.95);
  EXPECT_LT(between, f_quantile(7, 15, 0.95));
  EXPECT_GT(between, f_quantile(8, 16, 0.95));
  EXPECT_TRUE(std::isnan(f_quantile(0.0, 3.0, 0.95)));
}

TEST(ValidationVerdict, TheNoiseCorrelationIsTheSamplesNotTheModelsError) {
  // One block of 4000 points, 3 samples of AR(1) noise with φ = 0.7; the residuals a smooth
  // model error (a slow sine) that is perfectly correlated from point to point. The estimate
  // reads the deviations: φ within 4 standard errors, √((1 − φ²)/(n K)) = 0.0065.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> xi(0.0, 1.0);
  const int k = 4000, n = 3;
  const double phi = 0.7;
  std::vector<double> ar(n);
  for (double& x : ar) x = xi(rng);
  std::vector<ComparedPoint> block;
  for (int i = 0; i < k; ++i) {
    ComparedPoint p;
    p.relative_residual = 0.3 * std::sin(i / 200.0);
    p.floor = 0.01;
    p.samples = n;
    double mean = 0.0;
    for (double& x : ar) {
      if (i > 0) x = phi * x + std::sqrt(1 - phi * phi) * xi(rng);
      mean += x / n;
    }
    for (double x : ar) p.deviations.push_back(0.1 * (x - mean));
    block.push_back(std::move(p));
  }
  EXPECT_NEAR(noise_lag1_correlation(block), phi, 4 * std::sqrt((1 - phi * phi) / (n * k)));
  block.resize(1);
  EXPECT_EQ(noise_lag1_correlation(block), 0.0);  // one point: nothing to correlate
}

TEST(ValidationVerdict, OneBlockOfIndependentPointsIsTheExactFTest) {
  // K independent points, n samples: T ~ F(K, K (n − 1)) exactly, and the verdict's ν are
  // these when the deviations do not correlate along the block (here exactly: neighbours'
  // deviations are orthogonal, so φ = 0).
  std::vector<ComparedPoint> block;
  const int k = 30, n = 4;
  for (int i = 0; i < k; ++i) {
    ComparedPoint p;
    p.relative_residual = 0.1;
    p.floor = 0.01;
    p.samples = n;
    // Deviations orthogonal between neighbours: (1, −1, 0, 0) then (0, 0, 1, −1), …
    p.deviations = i % 2 == 0 ? std::vector<double>{1, -1, 0, 0} : std::vector<double>{0, 0, 1, -1};
    block.push_back(p);
  }
  const ValidationVerdict v = judge_validation(block);
  ASSERT_EQ(v.decision, ValidationDecision::pass);  // D = 0.01 − 0.01 = 0 ± small
  EXPECT_EQ(v.lag1_min, 0.0);
  EXPECT_DOUBLE_EQ(v.nu1, k);
  EXPECT_DOUBLE_EQ(v.nu2, k * (n - 1));
  EXPECT_DOUBLE_EQ(v.ratio, 1.0);
  EXPECT_DOUBLE_EQ(v.critical_value, f_quantile(k, k * (n - 1), 0.95));
  EXPECT_NEAR(v.systematic, 0.0, 1e-15);
  // Var D: 4 f (eᵀe − f K) + 2 f² K n/(n − 1), eᵀe = K 0.01 = f K: the noise term alone.
  EXPECT_NEAR(v.std_error, std::sqrt(2 * 0.01 * 0.01 * k * n / (n - 1.0)) / k, 1e-15);
}

TEST(ValidationVerdict, NothingComparedOrNoNoiseEstimateIsNotJudged) {
  EXPECT_EQ(judge_validation({}).decision, ValidationDecision::not_judged);
  EXPECT_NE(judge_validation({}).reason.find("nothing is compared"), std::string::npos);
  ComparedPoint single;  // a single run: no noise estimate
  single.relative_residual = 0.2;
  const ValidationVerdict v = judge_validation({single, single});
  EXPECT_EQ(v.decision, ValidationDecision::not_judged);
  EXPECT_NE(v.reason.find("no validation run has a noise estimate"), std::string::npos) << v.reason;
  EXPECT_EQ(v.points_left_out, 2);
  EXPECT_NE(validation_verdict_text(v).find("NOT JUDGED (no validation run"), std::string::npos);
  ComparedPoint bad = single;
  bad.relative_residual = std::nan("");
  EXPECT_EQ(judge_validation({bad}).decision, ValidationDecision::not_judged);
}

// ---------------------------------------------------------------------------------------
// Through the misfit's own points.
// ---------------------------------------------------------------------------------------

TEST(ValidationVerdict, ThePointsAreTheMisfitsOwn) {
  // V and F of the verdict are the set's relative misfit and noise floor when every group is
  // an ensemble; a single run added is left out of both, its points counted as such.
  std::mt19937_64 rng(11);
  const FitSpec s = spec();
  std::vector<DemRun> runs = draw_ensembles(rng, 3, Noise{}, 0.1);
  const detail::Prepared prepared = detail::prepare(s, runs);
  const detail::Evaluation e =
      detail::evaluate(s, prepared, truth_model(), false, false, nullptr, nullptr, nullptr);
  const ValidationVerdict v = judge_against_noise(s, truth_model(), runs);
  ASSERT_NE(v.decision, ValidationDecision::not_judged) << v.reason;
  EXPECT_NEAR(v.misfit, e.relative_misfit, 1e-12 * e.relative_misfit);
  EXPECT_NEAR(v.noise_floor, detail::relative_noise_floor(prepared), 1e-12 * v.noise_floor);
  EXPECT_EQ(v.points, static_cast<long>(kAmplitudes.size() * 4 * kCycles));
  EXPECT_EQ(v.judged.size(), kAmplitudes.size() * 4);
  EXPECT_EQ(v.units, 1);  // the amplitudes share their samples (seeds 0, 1, 2)
  EXPECT_EQ(v.points_left_out, 0);
  EXPECT_EQ(v.samples, 3);
  // Every point's deviations: the members' deviations from their mean, which average to 0,
  // and whose sample variance over n is the point's floor on average over the block.
  const std::vector<ComparedPoint> points = compare_points(s, truth_model(), runs);
  ASSERT_EQ(points.size(), static_cast<std::size_t>(v.points));
  double pooled = 0.0;
  for (int i = 0; i < kCycles; ++i) {
    ASSERT_EQ(points[i].deviations.size(), 3u);
    double sum = 0.0, squares = 0.0;
    for (double d : points[i].deviations) {
      sum += d;
      squares += d * d;
    }
    EXPECT_NEAR(sum, 0.0, 1e-12);
    pooled += squares / 2.0 / 3.0 / kCycles;  // s²/n, averaged over the block
  }
  EXPECT_NEAR(pooled, points[0].floor, 1e-12 * pooled);

  // With the tail rate: one more point per group, judged like the others, V and F still the
  // misfit's own.
  FitSpec with_tail = s;
  with_tail.weight_tail_rate = 1.0;
  const detail::Prepared tail_prepared = detail::prepare(with_tail, runs);
  const detail::Evaluation tail_e = detail::evaluate(with_tail, tail_prepared, truth_model(), false,
                                                     false, nullptr, nullptr, nullptr);
  const ValidationVerdict tail_v = judge_against_noise(with_tail, truth_model(), runs);
  EXPECT_EQ(tail_v.points, v.points + static_cast<long>(kAmplitudes.size()));
  EXPECT_NEAR(tail_v.misfit, tail_e.relative_misfit, 1e-12 * tail_e.relative_misfit);
  EXPECT_NEAR(tail_v.noise_floor, detail::relative_noise_floor(tail_prepared),
              1e-12 * tail_v.noise_floor);

  DemRun single = runs.front();
  single.file = "single";
  single.amplitude = single.amplitude * 1.5;  // another loading: a group of its own
  single.path = plasticity::cyclic_biaxial_path(kP0, single.amplitude, kPeriod, kCycles);
  runs.push_back(single);
  const ValidationVerdict mixed = judge_against_noise(s, truth_model(), runs);
  EXPECT_EQ(mixed.points, v.points);
  EXPECT_EQ(mixed.points_left_out, 4 * kCycles);
  EXPECT_NEAR(mixed.misfit, v.misfit, 1e-12 * v.misfit);
  EXPECT_NE(validation_verdict_text(mixed).find(
                fmt::format("over the {} of {} compared points with a noise estimate", v.points,
                            v.points + 4 * kCycles)),
            std::string::npos)
      << validation_verdict_text(mixed);
}

namespace {

/// Over `draws` draws of 3 samples at every amplitude, the model the expected response: the
/// share the noise test rejects, and the mean ν1 and ν2.
struct NullRun {
  double rejected = 0.0, nu1 = 0.0, nu2 = 0.0, lag1 = 0.0, systematic = 0.0, floor = 0.0;
};
NullRun null_run(int draws, Noise noise, unsigned seed) {
  std::mt19937_64 rng(seed);
  const FitSpec s = spec();
  NullRun out;
  for (int d = 0; d < draws; ++d) {
    const ValidationVerdict v =
        judge_against_noise(s, truth_model(), draw_ensembles(rng, 3, noise));
    EXPECT_NE(v.decision, ValidationDecision::not_judged) << v.reason;
    out.rejected += !v.consistent_with_noise / static_cast<double>(draws);
    out.nu1 += v.nu1 / draws;
    out.nu2 += v.nu2 / draws;
    out.lag1 += 0.5 * (v.lag1_min + v.lag1_max) / draws;
    out.systematic += v.systematic / draws;
    out.floor += v.noise_floor / draws;
  }
  std::printf(
      "noise test (%s noise): %.1f %% of %d draws rejected; mean ν1 %.1f, ν2 %.1f, lag-1 %.2f, "
      "F %.3f, D %.4f\n",
      noise.shared ? "shared" : "independent", 100 * out.rejected, draws, out.nu1, out.nu2,
      out.lag1, out.floor, out.systematic);
  return out;
}

}  // namespace

TEST(ValidationVerdict, AModelEqualToTheExpectedResponsePassesTheNoiseTest95PercentOfTimes) {
  // 1000 draws of 3 samples at 3 amplitudes, 4 measures × 40 cycles each, with the DEM's
  // noise: per sample half the measure's RMS, AR(1) with φ = 0.8 along the cycles, shared by
  // the sample's measures and amplitudes (the verdict's worst case, then exact); the model is
  // the expected response. The noise test rejects 5 % of them, within 3 binomial standard
  // deviations (0.69 % for 1000 draws: 2.9 … 7.1 %).
  constexpr int kDraws = 1000;
  const NullRun shared = null_run(kDraws, Noise{}, 2024);
  EXPECT_NEAR(shared.rejected, 0.05, binomial_tolerance(0.05, kDraws));
  // One shared noise: the 12 blocks are worth one block's 40²/Q(40, 0.8) = 9.3 independent
  // points (within the spread of the estimated φ), and F has n − 1 = 2 times as many.
  EXPECT_NEAR(shared.nu1, effective_points(kCycles, 0.8), 0.2 * effective_points(kCycles, 0.8));
  EXPECT_NEAR(shared.nu2 / shared.nu1, 2.0, 0.05);
  // Independent noise in every block: the worst case is then conservative, rejecting less.
  const NullRun independent = null_run(kDraws / 4, Noise{0.5, 0.8, false}, 2025);
  EXPECT_LE(independent.rejected, 0.05);
}

TEST(ValidationVerdict, ASystematicErrorIsJudgedAgainstTheGoal) {
  // The samples' expected response is (1 + bias) times the model's: a systematic relative
  // misfit (bias/(1 + bias))² at every point. With the DEM's noise (as above, shared) and 16
  // samples per amplitude (SE ≈ 0.009 near 0, 0.026 at 0.2), well above the goal (0.2, four
  // times it) the verdict fails, well below (0.002) it passes, each in at least 95 % of 200
  // draws. With 3 samples the noise allows neither in so many (0.2 fails in about 80 %, the
  // rest undecided), which is the verdict's point.
  constexpr int kDraws = 200;
  std::mt19937_64 rng(99);
  const FitSpec s = spec();
  for (const auto& [systematic, wanted] :
       {std::pair{0.2, ValidationDecision::fail}, std::pair{0.002, ValidationDecision::pass}}) {
    int right = 0;
    double mean_d = 0.0, mean_se = 0.0;
    for (int d = 0; d < kDraws; ++d) {
      const ValidationVerdict v = judge_against_noise(
          s, truth_model(), draw_ensembles(rng, 16, Noise{}, bias_for(systematic)));
      if (v.decision == wanted) ++right;
      mean_d += v.systematic / kDraws;
      mean_se += v.std_error / kDraws;
    }
    std::printf("systematic %.3f (bias %.3f): %s in %d of %d draws; mean D %.4f, SE %.4f\n",
                systematic, bias_for(systematic), to_string(wanted).c_str(), right, kDraws, mean_d,
                mean_se);
    EXPECT_NEAR(systematic_of(bias_for(systematic)), systematic, 1e-12);
    EXPECT_GE(right, 0.95 * kDraws) << systematic;
  }
}

TEST(ValidationVerdict, NearTheGoalTheSamplesNeededDecideIt) {
  // A systematic part of 0.025, half the goal, with the DEM's noise and 3 samples per
  // amplitude: the verdict is mostly undecided and names the samples that would decide it,
  // where D + 1.645 SE reaches the goal with D where it is (one sample fewer does not). New
  // ensembles of that many samples pass it about half the time (when their D comes out no
  // larger), of 4 times as many in most draws (the bound then lies 2 × 1.645 halved SE from D;
  // 74 % here, not 95 %: from 3 samples D comes out low near the goal, and skewed), and fail it
  // almost never.
  constexpr int kDraws = 60, kCheck = 80;
  std::mt19937_64 rng(5);
  const FitSpec s = spec();
  const double bias = bias_for(0.025);
  std::vector<int> needed;
  for (int d = 0; d < kDraws; ++d) {
    const ValidationVerdict v =
        judge_against_noise(s, truth_model(), draw_ensembles(rng, 3, Noise{}, bias));
    if (v.decision != ValidationDecision::undecided || v.out_of_reach) continue;
    ASSERT_GT(v.samples_needed, v.samples);
    const auto decided = [&](int samples) {
      const double bound = kDecisionQuantile * projected_std_error(v, samples);
      return v.systematic < v.goal ? v.systematic + bound <= v.goal : v.systematic - bound > v.goal;
    };
    EXPECT_TRUE(decided(v.samples_needed)) << v.samples_needed;
    EXPECT_FALSE(decided(v.samples_needed - 1)) << v.samples_needed;
    if (v.systematic < v.goal) needed.push_back(v.samples_needed);
  }
  ASSERT_GE(needed.size(), kDraws / 2u);  // mostly undecided (and on the right side)
  std::sort(needed.begin(), needed.end());
  const int median = needed[needed.size() / 2];
  const auto decisions = [&](int samples) {
    std::array<int, 4> count = {0, 0, 0, 0};  // pass, fail, undecided, not judged
    for (int d = 0; d < kCheck; ++d)
      ++count[static_cast<int>(
          judge_against_noise(s, truth_model(), draw_ensembles(rng, samples, Noise{}, bias))
              .decision)];
    return count;
  };
  const std::array<int, 4> at = decisions(median), four = decisions(4 * median);
  std::printf(
      "near the goal: %zu of %d undecided below it at 3 samples, median need %d; with %d "
      "samples %d of %d pass, %d fail; with %d, %d pass, %d fail\n",
      needed.size(), kDraws, median, median, at[0], kCheck, at[1], 4 * median, four[0], four[1]);
  EXPECT_GE(at[0], kCheck / 4);
  EXPECT_GE(four[0], kCheck / 2);
  EXPECT_LE(at[1] + four[1], 2);
}
