// The validation misfit judged against its noise (calibration/validation_verdict.hpp): the
// pieces against their closed forms and tabulated values.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "calibration/validation_verdict.hpp"

using namespace shakedown::calibration;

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
