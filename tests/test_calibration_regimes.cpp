// Regimes of DEM runs from synthetic per-cycle tables, the DEM limits of a sweep, and the
// model's limits with their spread on a Mróz model whose limits are closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <random>

#include "calibration/regimes.hpp"
#include "common/cycle_measures.hpp"
#include "common/error.hpp"

namespace sc = shakedown::calibration;
namespace sp = shakedown::plasticity;

namespace {

/// A synthetic DEM run: γ_N, the resilient strain, n_s and Λ per cycle, in the /cycles
/// layout dem/ writes (the shared columns of common/cycle_measures.hpp, then
/// sliding_fraction_max).
struct Synthetic {
  double amplitude = 0.01;
  int cycles = 100;
  std::function<double(int)> gamma;  ///< γ_N
  std::function<double(int)> resilient = [](int) { return 1e-4; };
  std::function<double(int)> sliding = [](int) { return 0.05; };
  std::function<double(int)> lambda = [](int) { return 0.4; };
  bool collapsed = false;
};

sc::DemRun make_run(const Synthetic& s) {
  sc::DemRun run;
  run.file = "synthetic_" + std::to_string(s.amplitude) + ".h5";
  run.p0 = 6e-4;
  run.amplitude = s.amplitude;
  run.period = 1000;
  run.cycles = s.cycles;
  run.collapsed = s.collapsed;
  run.complete = !s.collapsed;
  run.cycle_table = shakedown::Table("cycles");
  shakedown::add_cycle_columns(run.cycle_table, "k_n", "t_s");
  run.cycle_table.add_column("sliding_fraction_max", "1", "largest sliding fraction");
  double gamma_prev = 0;
  for (int N = 1; N <= s.cycles; ++N) {
    shakedown::CycleMeasures m;
    m.cycle = N;
    m.t_end = N * run.period;
    m.gamma = s.gamma(N);
    m.gamma_max = m.gamma + s.resilient(N);
    m.q_range = 0.5 * run.p0 * s.amplitude;
    m.loading_work = 0.5 * m.q_range * s.resilient(N);
    m.loop_dissipation = s.lambda(N) * m.loading_work;
    m.loop_dissipation_total = m.loop_dissipation;
    std::vector<double> row = shakedown::cycle_row(m, gamma_prev, 0.0);
    row.push_back(s.sliding(N));
    run.cycle_table.append_row(row);
    gamma_prev = m.gamma;
  }
  return run;
}

// The four regimes, as docs/physics.md §2.5 describes them.

Synthetic viscous(double amplitude) {
  Synthetic s;
  s.amplitude = amplitude;
  // A strain that only wanders (±1e-12 per cycle against a resilient strain of 1e-12, as at
  // Δσ ~ 1e-8) and no sliding after a 2-cycle transient.
  auto noise = std::make_shared<std::vector<double>>();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1e-12, 1e-12);
  for (int N = 0; N <= s.cycles; ++N) noise->push_back(u(rng));
  s.gamma = [noise](int N) { return (*noise)[N]; };
  s.resilient = [](int) { return 1e-12; };
  s.sliding = [](int N) { return N <= 2 ? 0.01 : 0.0; };
  s.lambda = [](int N) { return 0.3 + 0.2 * std::sin(1.7 * N); };  // noisy single-cycle Λ
  return s;
}

Synthetic plastic(double amplitude) {
  Synthetic s;
  s.amplitude = amplitude;
  s.gamma = [](int N) { return 1e-3 * (1 - std::exp(-N / 8.0)); };
  return s;
}

// Post-compaction on the arctan law, then a constant rate from N1, where the law's rate
// a b / (1 + u²) has come down to it (u1 = √(a b / r − 1)).
constexpr double kA = 1e-3, kB = 0.1, kC = 0.5, kRate = 1e-6;
const double kD = -kA * std::atan(kC);  // γ_0 = 0 on the law
double arctan_law(int N) {
  return kA * std::atan(kB * N + kC) + kD;
}
Synthetic ratcheting(double amplitude) {
  Synthetic s;
  s.amplitude = amplitude;
  s.cycles = 400;
  const int n1 = static_cast<int>(std::lround((std::sqrt(kA * kB / kRate - 1) - kC) / kB));
  s.gamma = [n1](int N) { return N <= n1 ? arctan_law(N) : arctan_law(n1) + kRate * (N - n1); };
  return s;
}

Synthetic collapse_fast(double amplitude) {
  Synthetic s;
  s.amplitude = amplitude;
  s.gamma = [](int N) { return 1e-5 * N; };  // 0.1 resilient strain per cycle
  s.lambda = [](int) { return 0.9; };
  return s;
}

}  // namespace

TEST(DemRegimes, ViscousWhenNothingSlidesWhateverTheWander) {
  const sc::DemClassification c = sc::classify_dem_run(make_run(viscous(1e-6)));
  EXPECT_EQ(c.regime, sc::DemRegime::viscous_shakedown) << c.reason;
  EXPECT_EQ(c.sliding_fraction, 0.0);
  // The wander's tail slope (3.9e-15 per cycle for this seed) is above the ratcheting
  // threshold against the tiny resilient strain: n_s, not the rate, decides.
  EXPECT_GT(c.rate_ratio, sc::DemClassifyOptions{}.ratchet_threshold);
  // Λ is averaged over the tail (cycles 67–100): the mean of 0.3 + 0.2 sin(1.7 N) there is
  // within 0.2 · 2 / 34 of 0.3 (a sine sum over 34 cycles is bounded by 1/|sin(0.85)|).
  EXPECT_NEAR(c.lambda, 0.3, 0.02);
  EXPECT_EQ(c.tail_first, 67);
  EXPECT_FALSE(c.arctan.fitted);
  EXPECT_NE(c.reason.find("viscous"), std::string::npos);
}

TEST(DemRegimes, PlasticShakedownWhenTheRateDecays) {
  const sc::DemClassification c = sc::classify_dem_run(make_run(plastic(1e-3)));
  EXPECT_EQ(c.regime, sc::DemRegime::plastic_shakedown) << c.reason;
  // γ_N = A (1 − e^{−N/8}): the tail's slope is of order (A/8) e^{−83/8} ≈ 4e-9 per cycle,
  // 4e-5 of the resilient strain, and the rate falls by ~e^{−33/8} between the thirds.
  EXPECT_LT(c.rate_ratio, 1e-4);
  EXPECT_LT(c.decay, 0.05);
  EXPECT_GT(c.decay, 0.0);
}

TEST(DemRegimes, PlasticShakedownWhileTheRateIsStillFalling) {
  // A slower transient: the tail rate is still above the threshold but halves more than
  // once between the middle and last thirds.
  Synthetic s = plastic(1e-3);
  s.gamma = [](int N) { return 1e-3 * (1 - std::exp(-N / 30.0)); };
  const sc::DemClassification c = sc::classify_dem_run(make_run(s));
  EXPECT_GT(c.rate_ratio, 1e-3);
  EXPECT_LT(c.decay, 0.5);
  EXPECT_EQ(c.regime, sc::DemRegime::plastic_shakedown) << c.reason;
  EXPECT_NE(c.reason.find("still decays"), std::string::npos);
}

TEST(DemRegimes, RatchetingAfterAnArctanPostCompaction) {
  const sc::DemClassification c = sc::classify_dem_run(make_run(ratcheting(1e-2)));
  EXPECT_EQ(c.regime, sc::DemRegime::ratcheting) << c.reason;
  // The tail (cycles 268–400) is exactly linear at kRate: slope and decay are exact to
  // rounding; rate ratio = 1e-6 / 1e-4.
  EXPECT_NEAR(c.rate, kRate, 1e-12);
  EXPECT_NEAR(c.rate_ratio, 1e-2, 1e-8);
  EXPECT_NEAR(c.decay, 1.0, 1e-6);
  // The window ends where the 3-cycle mean rate falls below 3 × 1e-6 (u ≈ 5.7, N ≈ 52), well
  // inside the arctan part (N ≤ 95): the data there are the law itself, so the fit
  // recovers it to the optimiser's convergence (1e-6 relative is far looser than that).
  ASSERT_TRUE(c.arctan.fitted) << c.arctan.note;
  EXPECT_EQ(c.arctan.first, 1);
  EXPECT_GT(c.arctan.last, 45);
  EXPECT_LT(c.arctan.last, 60);
  EXPECT_NEAR(c.arctan.a, kA, 1e-6 * kA);
  EXPECT_NEAR(c.arctan.b, kB, 1e-6 * kB);
  EXPECT_NEAR(c.arctan.c, kC, 1e-6 * kC);
  EXPECT_NEAR(c.arctan.d, kD, 1e-6 * std::abs(kD));
  EXPECT_LT(c.arctan.rms, 1e-12 * kA);
  // The law in the reason with its signs as operators: d = −a arctan(0.5) < 0 reads
  // "− 0.0004636", not "+ -0.0004636".
  EXPECT_NE(c.reason.find("γ_N = 0.001 arctan(0.1 N + 0.5) − 0.0004636 over cycles 1–"),
            std::string::npos)
      << c.reason;
  EXPECT_EQ(c.reason.find("+ -"), std::string::npos) << c.reason;
}

// Bursts against sustained rates. Every series carries a Gaussian scatter of 2e-9 on γ_N
// (the increments scatter by 2.8e-9, 3 % of the rules' resolution 1e-3 ε_r = 1e-7, so the
// burst threshold is 5 × 1e-7 from the median increment); the tail is cycles 67–100.

namespace {

/// γ_N(N) plus the scatter, fixed by `seed`.
std::function<double(int)> with_scatter(std::function<double(int)> gamma, unsigned seed) {
  auto scatter = std::make_shared<std::vector<double>>();
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 2e-9);
  for (int N = 0; N <= 1000; ++N) scatter->push_back(normal(rng));
  return [gamma, scatter](int N) { return gamma(N) + (*scatter)[N]; };
}

/// The settled series of plastic() with bursts: `per_cycle` extra strain in each cycle listed.
std::function<double(int)> settled_with_bursts(std::vector<int> cycles, double per_cycle) {
  return [cycles, per_cycle](int N) {
    double extra = 0.0;
    for (const int b : cycles)
      if (b <= N) extra += per_cycle;
    return 1e-3 * (1 - std::exp(-N / 8.0)) + extra;
  };
}

}  // namespace

TEST(DemRegimes, ASteadyRatchetHasNoBurst) {
  Synthetic s = plastic(0.1);
  s.gamma = with_scatter([](int N) { return 1e-6 * N; }, 11);
  const sc::DemClassification c = sc::classify_dem_run(make_run(s));
  EXPECT_EQ(c.regime, sc::DemRegime::ratcheting) << c.reason;
  EXPECT_EQ(c.burst_cycles, 0);
  EXPECT_EQ(c.steady_rate, c.rate);       // no burst: the plain least-squares slope, bit for bit
  EXPECT_NEAR(c.rate_ratio, 1e-2, 1e-4);  // 1e-6 / 1e-4, to the scatter's 3e-10 on the slope
}

TEST(DemRegimes, OneBurstInASettledSeriesIsNotARate) {
  // 3e-6 per cycle (0.03 ε_r) in cycles 80–82 of a series that settled by cycle 60: the
  // least-squares tail rate, 9e-6 spread over the 34 tail cycles, is ~4e-3 ε_r and read as a
  // rate (the rules before bursts were told apart called it ratcheting); the steady rate is
  // the settled series' ~6e-9 per cycle.
  Synthetic s = plastic(0.1);
  s.gamma = with_scatter(settled_with_bursts({80, 81, 82}, 3e-6), 12);
  const sc::DemClassification c = sc::classify_dem_run(make_run(s));
  EXPECT_EQ(c.regime, sc::DemRegime::plastic_shakedown) << c.reason;
  EXPECT_EQ(c.burst_cycles, 3);
  EXPECT_NEAR(c.burst_strain, 9e-6, 5e-8);  // less the median increment and the scatter
  EXPECT_GT(std::abs(c.rate) / c.resilient_strain, 1e-3);
  EXPECT_LT(c.rate_ratio, 1e-4);
  EXPECT_NE(c.reason.find("3 burst cycles"), std::string::npos) << c.reason;
}

TEST(DemRegimes, SeveralSettledBurstsAreNotARate) {
  // Two 2-cycle bursts 6 cycles apart in the first half of the tail (67–100), settled for
  // the rest of it: 4 of the tail's 33 increments.
  Synthetic s = plastic(0.1);
  s.gamma = with_scatter(settled_with_bursts({72, 73, 78, 79}, 2e-6), 13);
  const sc::DemClassification c = sc::classify_dem_run(make_run(s));
  EXPECT_EQ(c.regime, sc::DemRegime::plastic_shakedown) << c.reason;
  EXPECT_EQ(c.burst_cycles, 4);
  EXPECT_NEAR(c.burst_strain, 8e-6, 5e-8);
  EXPECT_LT(c.rate_ratio, 1e-4);
}

TEST(DemRegimes, BurstsThatKeepComingAreARate) {
  {  // three 2-cycle bursts 10 cycles apart, the last in the tail's second half: 2e-6 × 6
     // over 33 cycles is 3.6e-7 per cycle, 3.6e-3 ε_r, a stick-slip ratchet
    Synthetic s = plastic(0.1);
    s.gamma = with_scatter(settled_with_bursts({72, 73, 82, 83, 92, 93}, 2e-6), 13);
    const sc::DemClassification c = sc::classify_dem_run(make_run(s));
    EXPECT_EQ(c.burst_cycles, 0);
    EXPECT_EQ(c.steady_rate, c.rate);
    EXPECT_EQ(c.regime, sc::DemRegime::ratcheting) << c.reason;
  }
  {  // a one-cycle slip every 4 cycles: three ordinary cycles between slips and 8 of 33
     // increments (under a quarter), but recurring to the end
    Synthetic s = plastic(0.1);
    std::vector<int> slips;
    for (int N = 4; N <= 100; N += 4) slips.push_back(N);
    s.gamma = with_scatter(settled_with_bursts(slips, 2e-6), 17);
    const sc::DemClassification c = sc::classify_dem_run(make_run(s));
    EXPECT_EQ(c.burst_cycles, 0);
    EXPECT_EQ(c.regime, sc::DemRegime::ratcheting) << c.reason;
    EXPECT_NEAR(c.rate_ratio, 5e-3, 1e-3);  // 2e-6 every 4 cycles = 5e-7 per cycle
  }
}

TEST(DemRegimes, PureScatterHasNoBurst) {
  Synthetic s = plastic(0.1);
  s.gamma = with_scatter([](int) { return 1e-3; }, 14);
  const sc::DemClassification c = sc::classify_dem_run(make_run(s));
  EXPECT_EQ(c.regime, sc::DemRegime::plastic_shakedown) << c.reason;
  EXPECT_EQ(c.burst_cycles, 0);
  EXPECT_EQ(c.steady_rate, c.rate);
}

TEST(DemRegimes, ABurstThatHasNotSettledOrBurstsEveryFewCyclesAreARate) {
  {  // a burst of 1e-5 per cycle (0.1 ε_r) in the last three cycles: it may be the start
     // of a collapse, so it counts in the rate (3e-7 per cycle over the tail, 3e-3 ε_r)
    Synthetic s = plastic(0.1);
    s.gamma = with_scatter(settled_with_bursts({98, 99, 100}, 1e-5), 15);
    const sc::DemClassification c = sc::classify_dem_run(make_run(s));
    EXPECT_EQ(c.burst_cycles, 0);
    EXPECT_EQ(c.steady_rate, c.rate);
    EXPECT_GE(c.regime, sc::DemRegime::ratcheting) << c.reason;
  }
  {  // a stick-slip ratchet: 3e-6 in two cycles of every five, each slip settling for three
     // cycles, but 12 of the tail's 33 increments: over a quarter, so a rate
    Synthetic s = plastic(0.1);
    std::vector<int> slips;
    for (int N = 5; N <= 100; N += 5) slips.insert(slips.end(), {N, N + 1});
    s.gamma = with_scatter(settled_with_bursts(slips, 3e-6), 16);
    const sc::DemClassification c = sc::classify_dem_run(make_run(s));
    EXPECT_EQ(c.burst_cycles, 0);
    EXPECT_EQ(c.regime, sc::DemRegime::ratcheting) << c.reason;
    EXPECT_NEAR(c.rate_ratio, 1.2e-2, 1e-3);  // 1.2e-6 per cycle on average
  }
}

TEST(DemRegimes, ArctanFitWithARisingThenFallingRate) {
  // c < 0: the rate peaks at N = 40 inside the window (an inflection of γ_N); with 1e-9
  // noise on a 1.5e-3 rise the parameters come back to ~1e-3 (noise / signal × √(points)).
  const double a = 5e-4, b = 0.05, c = -2.0, d = 1e-3;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1e-9);
  std::vector<double> N, g;
  for (int k = 1; k <= 120; ++k) {
    N.push_back(k);
    g.push_back(a * std::atan(b * k + c) + d + noise(rng));
  }
  const sc::ArctanFit f = sc::fit_arctan_law(N, g);
  ASSERT_TRUE(f.fitted) << f.note;
  EXPECT_NEAR(f.a, a, 2e-3 * a);
  EXPECT_NEAR(f.b, b, 2e-3 * b);
  EXPECT_NEAR(f.c, c, 2e-3 * std::abs(c));
  EXPECT_NEAR(f.d, d, 2e-3 * d);
  EXPECT_NEAR(f.rms, 1e-9, 3e-10);  // the residual is the noise
}

TEST(DemRegimes, IncrementalCollapse) {
  {  // fast: 0.1 resilient strain per cycle, not decaying
    const sc::DemClassification c = sc::classify_dem_run(make_run(collapse_fast(0.3)));
    EXPECT_EQ(c.regime, sc::DemRegime::incremental_collapse) << c.reason;
    EXPECT_NEAR(c.rate_ratio, 0.1, 1e-9);
    EXPECT_NE(c.reason.find("fast"), std::string::npos);
  }
  {  // accelerating but slow: rate 1e-8 e^{N/30}, at most 1.5 % of ε_r; the slope ratio of
     // the thirds is ≈ e^{50/30} ≈ 5 > 2
    Synthetic s = plastic(0.2);
    s.cycles = 150;
    s.gamma = [](int N) { return 1e-8 * 30 * (std::exp(N / 30.0) - 1); };
    const sc::DemClassification c = sc::classify_dem_run(make_run(s));
    EXPECT_EQ(c.regime, sc::DemRegime::incremental_collapse) << c.reason;
    EXPECT_LT(c.rate_ratio, 0.05);
    EXPECT_NEAR(c.decay, std::exp(50.0 / 30.0), 0.5);
    EXPECT_NE(c.reason.find("accelerating"), std::string::npos);
  }
  {  // collapsed flag, whatever the table says
    Synthetic s = plastic(0.5);
    s.collapsed = true;
    EXPECT_EQ(sc::classify_dem_run(make_run(s)).regime, sc::DemRegime::incremental_collapse);
    s.cycles = 0;
    EXPECT_EQ(sc::classify_dem_run(make_run(s)).regime, sc::DemRegime::incremental_collapse);
  }
  {  // Λ > 1 at a moderate steady rate
    Synthetic s = ratcheting(0.25);
    s.lambda = [](int) { return 1.2; };
    const sc::DemClassification c = sc::classify_dem_run(make_run(s));
    EXPECT_EQ(c.regime, sc::DemRegime::incremental_collapse) << c.reason;
    EXPECT_NEAR(c.lambda, 1.2, 1e-12);
  }
}

TEST(DemRegimes, MissingColumnsAndEmptyRunsAreErrors) {
  sc::DemRun run = make_run(plastic(1e-3));
  run.cycle_table = shakedown::Table("cycles");
  shakedown::add_cycle_columns(run.cycle_table, "k_n", "t_s");
  run.cycle_table.append_row(std::vector<double>(shakedown::kSharedCycleColumnCount, 0.0));
  try {
    sc::classify_dem_run(run);
    FAIL() << "no error";
  } catch (const shakedown::Error& e) {
    EXPECT_NE(std::string(e.what()).find("sliding_fraction_max"), std::string::npos);
  }
  Synthetic s = plastic(1e-3);
  s.cycles = 0;
  EXPECT_THROW(sc::classify_dem_run(make_run(s)), shakedown::Error);
}

TEST(DemLimits, SweepGivesTheOnsetsAsIntervals) {
  // Given out of order on purpose.
  const std::vector<sc::DemRun> runs = {make_run(ratcheting(1e-2)),   make_run(viscous(1e-6)),
                                        make_run(collapse_fast(0.3)), make_run(plastic(1e-3)),
                                        make_run(ratcheting(0.1)),    make_run(viscous(1e-4))};
  const sc::DemLimits l = sc::dem_limits(runs);
  ASSERT_EQ(l.runs.size(), 6u);
  for (std::size_t i = 1; i < l.runs.size(); ++i)
    EXPECT_LT(l.runs[i - 1].amplitude, l.runs[i].amplitude);
  EXPECT_TRUE(l.monotone);
  EXPECT_TRUE(l.inversions.empty());
  ASSERT_EQ(l.limits.size(), 3u);
  const double expected[3][2] = {{1e-4, 1e-3}, {1e-3, 1e-2}, {0.1, 0.3}};
  const char* names[] = {"plastic shakedown", "ratcheting", "incremental collapse"};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(l.limits[k].name, names[k]);
    EXPECT_EQ(l.limits[k].onset, sc::kOnsets[k]);
    EXPECT_EQ(l.limits[k].low, expected[k][0]) << names[k];
    EXPECT_EQ(l.limits[k].high, expected[k][1]) << names[k];
    EXPECT_TRUE(l.limits[k].found);
    EXPECT_TRUE(l.limits[k].monotone);
  }
  // Onsets outside the sweep: no run collapses, none is viscous.
  const sc::DemLimits m = sc::dem_limits({make_run(plastic(1e-3)), make_run(ratcheting(1e-2))});
  EXPECT_EQ(m.limits[0].low, 0.0);
  EXPECT_EQ(m.limits[0].high, 1e-3);
  EXPECT_FALSE(m.limits[0].found);
  EXPECT_EQ(m.limits[2].low, 1e-2);
  EXPECT_TRUE(std::isinf(m.limits[2].high));
  EXPECT_FALSE(m.limits[2].found);
}

TEST(DemLimits, AnEnsembleGivesEachAmplitudeTheMajorityVerdictAndItsConfidence) {
  // Three samples per amplitude. At 1e-3 two shake down plastically and one ratchets; at
  // 1e-2 all three ratchet; at 0.1 one ratchets and two collapse; at 0.3 a tie between
  // ratcheting and collapse goes to collapse (the severe side).
  std::vector<sc::DemRun> runs;
  auto add = [&](Synthetic s, int sample) {
    sc::DemRun r = make_run(s);
    r.file = "seed_" + std::to_string(sample) + "_" + r.file;
    r.sample_seed = sample;
    runs.push_back(r);
  };
  for (int k = 0; k < 3; ++k) add(k < 2 ? plastic(1e-3) : ratcheting(1e-3), k);
  for (int k = 0; k < 3; ++k) add(ratcheting(1e-2), k);
  for (int k = 0; k < 3; ++k) add(k < 1 ? ratcheting(0.1) : collapse_fast(0.1), k);
  for (int k = 0; k < 2; ++k) add(k < 1 ? ratcheting(0.3) : collapse_fast(0.3), k);
  const sc::DemLimits l = sc::dem_limits(runs);
  EXPECT_EQ(l.runs.size(), 11u);
  ASSERT_EQ(l.amplitudes.size(), 4u);
  EXPECT_EQ(l.samples_max, 3);
  const sc::DemRegime expected[] = {sc::DemRegime::plastic_shakedown, sc::DemRegime::ratcheting,
                                    sc::DemRegime::incremental_collapse,
                                    sc::DemRegime::incremental_collapse};
  const int agreeing[] = {2, 3, 2, 1}, samples[] = {3, 3, 3, 2};
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(l.amplitudes[i].regime, expected[i]) << i;
    EXPECT_EQ(l.amplitudes[i].agreeing, agreeing[i]) << i;
    EXPECT_EQ(l.amplitudes[i].samples, samples[i]) << i;
    EXPECT_LE(l.amplitudes[i].rate_min, l.amplitudes[i].rate_mean);
    EXPECT_GE(l.amplitudes[i].rate_max, l.amplitudes[i].rate_mean);
  }
  EXPECT_DOUBLE_EQ(l.amplitudes[0].confidence(), 2.0 / 3.0);
  EXPECT_TRUE(l.monotone);
  // Ratcheting onset in (1e-3, 1e-2]: 2 of 3 at 1e-3 are below it, 3 of 3 at 1e-2 above.
  EXPECT_EQ(l.limits[1].low, 1e-3);
  EXPECT_EQ(l.limits[1].high, 1e-2);
  EXPECT_DOUBLE_EQ(l.limits[1].confidence_low, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(l.limits[1].confidence_high, 1.0);
  EXPECT_EQ(l.limits[1].samples_low, 3);
  // Collapse onset in (1e-2, 0.1]: all three at 1e-2 below it, 2 of 3 at 0.1 above.
  EXPECT_EQ(l.limits[2].low, 1e-2);
  EXPECT_EQ(l.limits[2].high, 0.1);
  EXPECT_DOUBLE_EQ(l.limits[2].confidence_low, 1.0);
  EXPECT_DOUBLE_EQ(l.limits[2].confidence_high, 2.0 / 3.0);
  // The estimates over all 11 runs of the 3 samples (calibration/onset_estimate.hpp). Every
  // run is at least plastic: an upper bound at the smallest amplitude. Ratcheting: samples 0
  // and 1 have their onset in (1e-3, 1e-2], sample 2 in (0, 1e-3]; the intervals meet at
  // 1e-3, the smallest amplitude: below its neighbour 1e-2. Collapse: samples 1 and 2 in
  // (1e-2, 0.1], sample 0 in (0.3, ∞): a fit, whose interval runs off the top of the sweep;
  // with 3 samples (threshold 3 ln(1 + t₂²/2) = 4.98) its lower end is below 1e-2.
  for (const auto& limit : l.limits) EXPECT_EQ(limit.estimate.runs, 11);
  EXPECT_EQ(l.limits[0].estimate.placement, sc::OnsetPlacement::below);
  EXPECT_EQ(l.limits[0].estimate.high, 1e-3);
  EXPECT_EQ(l.limits[1].estimate.placement, sc::OnsetPlacement::below);
  EXPECT_EQ(l.limits[1].estimate.high, 1e-2);
  EXPECT_EQ(l.limits[1].estimate.beyond, 9);
  const sc::OnsetEstimate& collapse = l.limits[2].estimate;
  EXPECT_EQ(collapse.beyond, 3);
  EXPECT_EQ(collapse.samples, 3);
  EXPECT_EQ(collapse.placement, sc::OnsetPlacement::above) << collapse.note;
  EXPECT_GT(collapse.low, 1e-3);
  EXPECT_LT(collapse.low, 1e-2);
  // Plastic-shakedown onset below the sweep: no run at its low end.
  EXPECT_EQ(l.limits[0].low, 0.0);
  EXPECT_TRUE(std::isnan(l.limits[0].confidence_low));
  EXPECT_DOUBLE_EQ(l.limits[0].confidence_high, 1.0);
  // Each sample's own onsets, from its runs alone. Sample 2 has no run at 0.3, so it takes
  // no part (its interval would be bracketed by other amplitudes than the others'); sample
  // 0 never collapses.
  const double inf = std::numeric_limits<double>::infinity();
  const double own[3][2][2] = {{{0.0, 1e-3}, {0.0, 1e-3}},    // plastic shakedown
                               {{1e-3, 1e-2}, {1e-3, 1e-2}},  // ratcheting
                               {{0.3, inf}, {1e-2, 0.1}}};    // collapse
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(l.limits[k].per_sample.size(), 2u) << k;
    for (int s = 0; s < 2; ++s) {
      EXPECT_EQ(l.limits[k].per_sample[s].seed, s);
      EXPECT_EQ(l.limits[k].per_sample[s].low, own[k][s][0]) << k << " " << s;
      EXPECT_EQ(l.limits[k].per_sample[s].high, own[k][s][1]) << k << " " << s;
    }
  }
  // Without sample 1 only sample 0 is complete: no per-sample onsets.
  std::vector<sc::DemRun> gappy;
  for (const sc::DemRun& r : runs)
    if (r.sample_seed != 1) gappy.push_back(r);
  for (const auto& limit : sc::dem_limits(gappy).limits) EXPECT_TRUE(limit.per_sample.empty());
  // One sample per amplitude is an ensemble of one: confidence 1 everywhere.
  const sc::DemLimits one = sc::dem_limits({make_run(plastic(1e-3)), make_run(ratcheting(1e-2))});
  EXPECT_EQ(one.samples_max, 1);
  EXPECT_TRUE(one.limits[1].per_sample.empty());
  EXPECT_DOUBLE_EQ(one.limits[1].confidence_low, 1.0);
  EXPECT_DOUBLE_EQ(one.limits[1].confidence_high, 1.0);
}

TEST(DemLimits, NonMonotoneSweepIsFlagged) {
  const sc::DemLimits l = sc::dem_limits({make_run(viscous(1e-4)), make_run(ratcheting(1e-3)),
                                          make_run(plastic(1e-2)), make_run(collapse_fast(0.1))});
  EXPECT_FALSE(l.monotone);
  ASSERT_EQ(l.inversions.size(), 1u);
  EXPECT_NE(l.inversions[0].find("0.01 (plastic shakedown)"), std::string::npos) << l.inversions[0];
  // Plastic-shakedown onset is clean; the ratcheting onset is the first crossing and is
  // marked, since Δσ = 0.01 falls back below it.
  EXPECT_TRUE(l.limits[0].monotone);
  EXPECT_EQ(l.limits[1].low, 1e-4);
  EXPECT_EQ(l.limits[1].high, 1e-3);
  EXPECT_FALSE(l.limits[1].monotone);
  EXPECT_TRUE(l.limits[2].monotone);
  EXPECT_EQ(l.limits[2].low, 1e-2);
  EXPECT_EQ(l.limits[2].high, 0.1);
}

// --- model limits -------------------------------------------------------------------------

namespace {

constexpr double kP0 = 1.0, kPeriod = 1.0;
constexpr double kR1 = 0.01, kRn = 0.1;

/// A 3-surface Mróz model (no recall, no dilatancy, failure surface) with R_1 and R_n fitted
/// on a log scale over one decade each; both at u = 1/2 of their bounds.
sc::FitSpec mroz_spec() {
  sc::FitSpec spec;
  spec.source = "mroz test";
  spec.surfaces = 3;
  spec.failure_surface = true;
  spec.form = sp::SurfaceForm::stress;
  spec.seed = 11;
  const double values[] = {1.0, 1.0, kR1, kRn, 10.0, 1.0, 0.0, 0.0, 1.0, 0.0,
                           0.0, 0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0};
  static_assert(std::size(values) == sc::kParameterCount, "one value per parameter");
  for (std::size_t i = 0; i < sc::parameter_names().size(); ++i) {
    sc::ParameterSpec p;
    p.name = sc::parameter_names()[i];
    p.value = values[i];
    if (p.name == "radius_min" || p.name == "radius_max") {
      p.fitted = true;
      p.log_scale = true;
      p.lower = values[i] / std::sqrt(10.0);
      p.upper = values[i] * std::sqrt(10.0);
    }
    spec.parameters.push_back(p);
  }
  return spec;
}

sc::FitResult mroz_fit(const sc::FitSpec& spec, double sigma_u) {
  sc::FitResult fit;
  for (const auto& p : spec.parameters) fit.parameters.push_back(p.value);
  fit.identifiability.names = {"radius_min", "radius_max"};
  fit.identifiability.covariance = Eigen::MatrixXd::Identity(2, 2) * sigma_u * sigma_u;
  fit.status = sc::FitStatus::converged;
  return fit;
}

sp::LimitOptions fast_limits() {
  sp::LimitOptions o;
  o.amplitude_min = 1e-3;
  o.amplitude_max = 2.0;
  o.relative_tolerance = 1e-4;
  // The cosine path's extremes are breakpoints that melan_check always adds, so a coarse
  // sampling gives the same interval; the default 4000 makes the (unshuffled) Welzl solver
  // dominated the run time.
  o.melan.samples_per_cycle = 200;
  return o;
}

}  // namespace

TEST(ModelLimits, UnitCoordinatesRoundTrip) {
  const sc::FitSpec spec = mroz_spec();
  const sc::ParameterSpec& r1 = spec.parameters[2];
  EXPECT_NEAR(sc::to_unit(r1, kR1), 0.5, 1e-15);
  EXPECT_NEAR(sc::from_unit(r1, 0.0), r1.lower, 1e-17);
  sc::ParameterSpec lin{"recall", true, 0.0, 0.0, 2.0, false};
  EXPECT_DOUBLE_EQ(sc::to_unit(lin, 0.5), 0.25);
  EXPECT_DOUBLE_EQ(sc::from_unit(lin, sc::to_unit(lin, 1.3)), 1.3);
}

TEST(ModelLimits, MrozClosedFormsAndTheirSpread) {
  const sc::FitSpec spec = mroz_spec();
  const int samples = 40;
  const sc::ModelLimits narrow =
      sc::model_limits(spec, mroz_fit(spec, 0.01), kP0, kPeriod, samples, fast_limits());
  const sc::ModelLimits wide =
      sc::model_limits(spec, mroz_fit(spec, 0.04), kP0, kPeriod, samples, fast_limits());
  // Best fit: 2R_1/P0, 4R_1/P0, (no ratcheting in Mróz: the next onset is collapse) 2R_n/P0,
  // Melan 4R_1/P0 and 2R_n/P0. √(low·high) with high/low − 1 ≤ 1e-4 is within 5e-5.
  const double closed[6] = {2 * kR1 / kP0, 4 * kR1 / kP0, 2 * kRn / kP0,
                            2 * kRn / kP0, 4 * kR1 / kP0, 2 * kRn / kP0};
  const auto best = std::array<const sp::LimitBracket*, 6>{
      &narrow.best.elastic,  &narrow.best.shakedown,       &narrow.best.ratcheting,
      &narrow.best.collapse, &narrow.best.melan_shakedown, &narrow.best.melan_failure};
  ASSERT_EQ(narrow.names.size(), 6u);
  ASSERT_EQ(narrow.percentiles.size(), 6u);
  EXPECT_EQ(narrow.samples, samples);
  EXPECT_EQ(narrow.failed, 0);
  // Median of 40 samples: its standard error is 1.2533 σ_u / √40 in u, i.e. × ln 10 in
  // ln(limit) (one decade of bounds); 3 standard errors plus the bisection tolerance.
  const double median_tol = 3 * 1.2533 / std::sqrt(40.0) * std::log(10.0);
  for (int k = 0; k < 6; ++k) {
    SCOPED_TRACE(narrow.names[k]);
    EXPECT_TRUE(best[k]->found());
    EXPECT_NEAR(best[k]->estimate, closed[k], 1e-4 * closed[k]);
    const auto& pn = narrow.percentiles[k];
    const auto& pw = wide.percentiles[k];
    EXPECT_LE(pn[0], pn[1]);
    EXPECT_LE(pn[1], pn[2]);
    EXPECT_NEAR(std::log(pn[1] / closed[k]), 0.0, median_tol * 0.01 + 2e-4);
    EXPECT_NEAR(std::log(pw[1] / closed[k]), 0.0, median_tol * 0.04 + 2e-4);
    EXPECT_EQ(narrow.found_fraction[k], 1.0);
    // Spread: the same seed draws the same z, u − u* scales with σ_u (no clipping at
    // 0.5 ± 4·0.04), so ln(p84/p16) is 4 times larger, up to the bisection tolerance
    // (1e-4 against a spread of ~2 · 0.01 · ln 10 ≈ 0.05) and the linear interpolation.
    const double spread_n = std::log(pn[2] / pn[0]);
    const double spread_w = std::log(pw[2] / pw[0]);
    EXPECT_NEAR(spread_w / spread_n, 4.0, 0.08);
    // And the spread itself is ~2 σ_u ln 10 (± the sampling error of 40 quantiles, ~20 %).
    EXPECT_GT(spread_n, 0.5 * 2 * 0.01 * std::log(10.0));
    EXPECT_LT(spread_n, 1.5 * 2 * 0.01 * std::log(10.0));
  }
  // R_1 and R_n are independent: the elastic limit (R_1) and collapse (R_n) do not move
  // together, but the three R_1 limits keep their exact ratios sample by sample.
  EXPECT_NEAR(narrow.percentiles[1][1] / narrow.percentiles[0][1], 2.0, 2e-4);
  EXPECT_GT(narrow.seconds, 0.0);
  EXPECT_EQ(narrow.p0, kP0);
}

TEST(ModelLimits, NoSamplesOrBadCovariance) {
  const sc::FitSpec spec = mroz_spec();
  const sc::ModelLimits none =
      sc::model_limits(spec, mroz_fit(spec, 0.01), kP0, kPeriod, 0, fast_limits());
  EXPECT_EQ(none.samples, 0);
  // No sample, no spread: the percentiles are NaN (not a zero spread); the best fit holds
  // the limit.
  for (int k = 0; k < 6; ++k)
    for (int q = 0; q < 3; ++q) EXPECT_TRUE(std::isnan(none.percentiles[k][q]));
  EXPECT_NEAR(none.best.elastic.estimate, 2 * kR1 / kP0, 1e-4 * 2 * kR1 / kP0);
  sc::FitResult bad = mroz_fit(spec, 0.01);
  bad.identifiability.covariance = Eigen::MatrixXd::Identity(3, 3);
  EXPECT_THROW(sc::model_limits(spec, bad, kP0, kPeriod, 5, fast_limits()), shakedown::Error);
  // No P0 / period anywhere.
  EXPECT_THROW(sc::model_limits(spec, mroz_fit(spec, 0.01), 5, fast_limits()), shakedown::Error);
}

// One vocabulary of onsets on both sides: each names the DEM regime it begins, and the
// model's limit search's bracket of the same transition (the model's "shakedown" is the
// supremum of elastic shakedown, i.e. the onset of plastic shakedown).
TEST(DemRegimes, TheOnsetsNameTheDemRegimeAndTheModelsLimit) {
  shakedown::plasticity::ShakedownLimits limits;
  const std::pair<sc::Onset, const shakedown::plasticity::LimitBracket*> expected[] = {
      {sc::Onset::plastic_shakedown, &limits.shakedown},
      {sc::Onset::ratcheting, &limits.ratcheting},
      {sc::Onset::incremental_collapse, &limits.collapse}};
  const char* names[] = {"shakedown", "ratcheting", "collapse"};
  for (int k = 0; k < 3; ++k) {
    const auto [onset, bracket] = expected[k];
    EXPECT_EQ(&sc::model_limit(limits, onset), bracket);
    EXPECT_EQ(sc::model_limit_name(onset), names[k]);
    EXPECT_EQ(sc::to_string(onset), sc::to_string(sc::first_regime(onset)));
    EXPECT_EQ(static_cast<int>(sc::first_regime(onset)), k + 1);
  }
}
