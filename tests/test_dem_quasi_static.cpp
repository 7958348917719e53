// Quasi-static loops: the per-cycle diagnostics on synthetic signals with known answers,
// the run-level flag on a run made dynamic on purpose and on a converged one, the period
// convergence study, settling for tiny loads, seeds, and the rounding-noise rule for Λ.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/cycle_measures.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/converge.hpp"
#include "dem/protocols/quasi_static.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"

using namespace shakedown;
using namespace shakedown::dem;

namespace {

/// The CI-size scene: examples/quick_biaxial.toml's physics (100 disks, the paper's groups).
Scene quick_scene() {
  Scene s;
  s.source = "quick.toml";
  s.grains.count = 100;
  s.grains.seed = 7;
  s.loading.amplitude = 0.1;
  s.output.samples_per_cycle = 40;
  validate(s);
  return s;
}

const Packing& quick_packing() {
  static const Packing packing = prepare_sample(quick_scene());
  return packing;
}

RunResult run_at(Scene s, const Packing& packing) {
  validate(s);
  System system = system_from_packing(s, packing);
  return run_cyclic_test(system, s);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace

// A loop γ(τ) = a (1 − cos 2π(τ/T − φ)) peaks at τ = (φ + ½) T: the lag must come out
// as φ. With 1000 steps and the three-point parabola the peak is placed to O(h³) of the
// step: 1e-6 of the period is far above that error.
TEST(QuasiStatic, PhaseLagOfASyntheticLoopIsItsShift) {
  const int n = 1000;
  for (double phi : {0.0, 0.013, 0.1, -0.07, 0.31}) {
    CycleDiagnostics d(n, 2.0, 1.0);
    auto gamma = [&](int k) {
      return 1.0 - std::cos(2.0 * M_PI * (static_cast<double>(k) / n - phi));
    };
    d.start_cycle(0.0, gamma(0));
    for (int k = 1; k <= n; ++k) d.add_step(gamma(k));
    EXPECT_NEAR(d.finish()[0], phi, 1e-6) << "phi " << phi;
  }
}

// A rate-independent loop that ratchets — elastic strain q/G plus a permanent strain that
// grows as (q/q_max)^m only while q rises — peaks with the load however large the ratchet.
// Its peak is a kink (steeper before than after), where the three-point parabola places
// the vertex within half a step of the true peak: lag 0 to 0.5/n. A creep that goes on at a
// constant rate after the peak delays it (positive lag, the rate dependence the criterion is for).
TEST(QuasiStatic, RatchetingDoesNotLagButCreepDoes) {
  const int n = 1000;
  for (double ratchet : {0.1, 1.0, 3.0}) {  // permanent strain per cycle / resilient strain
    for (double m : {1.0, 3.0}) {
      CycleDiagnostics d(n, 2.0, 1.0);
      double permanent = 0.0, q_peak = 0.0;
      auto gamma = [&](int k) {
        const double q = 0.5 * (1.0 - std::cos(2.0 * M_PI * k / n));  // 0 … 1 … 0
        if (q > q_peak) {
          permanent += ratchet * (std::pow(q, m) - std::pow(q_peak, m));
          q_peak = q;
        }
        return q + permanent;
      };
      d.start_cycle(0.0, gamma(0));
      for (int k = 1; k <= n; ++k) d.add_step(gamma(k));
      EXPECT_NEAR(d.finish()[0], 0.0, 0.5 / n) << "ratchet " << ratchet << " m " << m;
    }
  }
  CycleDiagnostics d(n, 2.0, 1.0);
  auto creeping = [&](int k) {
    const double x = static_cast<double>(k) / n;
    return 0.5 * (1.0 - std::cos(2.0 * M_PI * x)) + 0.5 * x;  // creep: half a loop per cycle
  };
  d.start_cycle(0.0, creeping(0));
  for (int k = 1; k <= n; ++k) d.add_step(creeping(k));
  // dγ/dτ = π sin 2πx + 0.5 = 0 at sin 2πx = −1/(2π): x = ½ + asin(1/(2π))/(2π).
  EXPECT_NEAR(d.finish()[0], std::asin(1.0 / (2.0 * M_PI)) / (2.0 * M_PI), 1e-6);
}

// I = |dγ/dt| d √(ρ/p) from the sample intervals; the largest interval rate is taken,
// and the energy ratio is the largest kinetic/elastic of the samples.
TEST(QuasiStatic, InertialNumberAndEnergyRatioFromSamples) {
  CycleDiagnostics d(10, 2.0, 4.0);
  d.start_cycle(0.0, 0.0);
  d.add_sample(1.0, 1e-4, 1e-2, 1e-6, 1e-3);  // rate 1e-4
  d.add_sample(2.0, 4e-4, 1e-2, 5e-6, 1e-3);  // rate 3e-4: I = 3e-4 · 2 · √(4/1e-2) = 1.2e-2
  d.add_sample(3.0, 5e-4, 4e-2, 2e-6, 1e-3);
  const auto row = d.finish();
  EXPECT_TRUE(std::isnan(row[0]));  // no steps were given: no lag
  EXPECT_NEAR(row[1], 5e-3, 1e-15);
  EXPECT_NEAR(row[2], 3e-4 * 2.0 * std::sqrt(4.0 / 1e-2), 1e-15);
}

// Λ is a ratio of noise when the loading work is rounding noise: undefined, not a number.
TEST(QuasiStatic, LambdaIsUndefinedWhenTheLoadingWorkIsRoundingNoise) {
  CycleMeasures m;
  m.cycle = 2;
  m.gamma = 1e-3;
  m.gamma_max = 1.1e-3;
  m.q_range = 1.0;
  m.loop_dissipation = 1e-17;
  m.loading_work = 3e-17;  // 3e-13 of the work scale q_range × 1e-4
  EXPECT_TRUE(std::isnan(cycle_value(cycle_row(m, 1e-3, 0.0), CycleColumn::Lambda)));
  m.loading_work = 5e-5;  // an elastic half cycle's work: defined
  m.loop_dissipation = 1e-5;
  EXPECT_DOUBLE_EQ(cycle_value(cycle_row(m, 1e-3, 0.0), CycleColumn::Lambda), 0.2);
}

// The paper's period is too short for the 100-disk sample (the loops lag by a tenth of a
// period, bench/quasistatic), sixteen times longer is converged: the flag must tell them
// apart, and say why.
TEST(QuasiStatic, FlagsADynamicRunAndPassesAConvergedOne) {
  Scene s = quick_scene();
  s.loading.cycles = 4;
  s.loading.period = 500.0;
  const RunResult fast = run_at(s, quick_packing());
  EXPECT_FALSE(fast.quasi_static.quasi_static) << fast.quasi_static.summary;
  EXPECT_GT(fast.quasi_static.median_phase_lag, 0.1);
  EXPECT_TRUE(fast.quasi_static.judged);
  EXPECT_NE(fast.quasi_static.summary.find("rate-dependent"), std::string::npos);
  s.loading.cycles = 3;
  s.loading.period = 16000.0;
  const RunResult slow = run_at(s, quick_packing());
  EXPECT_TRUE(slow.quasi_static.quasi_static) << slow.quasi_static.summary;
  EXPECT_LT(slow.quasi_static.median_phase_lag, 0.02);
  EXPECT_LT(slow.quasi_static.median_inertial_number, 1e-3);
  // The columns are in /cycles, one value per cycle.
  EXPECT_EQ(slow.cycles.values("phase_lag").size(), 3u);
  EXPECT_GT(slow.cycles.values("kinetic_elastic_ratio_max")[1], 0.0);
}

// The study's answer is the smallest period whose measures agree with those at twice the
// period; every shorter period must disagree with its double, and the independent
// diagnostic (lag, inertial number) must call the converged period quasi-static.
TEST(QuasiStatic, ConvergenceFindsTheSmallestConvergedPeriod) {
  ConvergenceOptions o;
  o.amplitude = 0.1;
  o.cycles = 4;
  o.max_doublings = 5;
  o.jobs = 2;
  o.time_step_factors = {0.05};
  const ConvergenceStudy study = run_convergence(quick_scene(), quick_packing(), o);
  ASSERT_FALSE(std::isnan(study.converged_period));
  bool found = false;
  for (std::size_t k = 1; k < study.rows.size(); ++k) {
    const ConvergenceRow& r = study.rows[k];
    if (r.time_step_factor != quick_scene().integration.time_step_factor) continue;
    const bool within = r.change_gamma <= o.tolerance && r.change_lambda <= o.tolerance &&
                        r.change_resilient <= o.tolerance;
    EXPECT_EQ(r.converged, within);
    if (!found) {
      EXPECT_EQ(within, study.rows[k - 1].period == study.converged_period) << r.period;
      if (within) found = true;
    }
  }
  EXPECT_TRUE(found);
  // The independent diagnostic (lag, inertial number) agrees: the study's quasi-static
  // period is converged and passes, and it is not shorter than the converged one.
  ASSERT_FALSE(std::isnan(study.quasi_static_period));
  EXPECT_GE(study.quasi_static_period, study.converged_period);
  for (const ConvergenceRow& r : study.rows) {
    if (r.period == study.quasi_static_period && r.time_step_factor == 0.1) {
      EXPECT_TRUE(r.result.quasi_static.quasi_static) << r.result.quasi_static.summary;
    }
  }
  EXPECT_GT(study.converged_period, quick_scene().loading.period);  // the paper's is too short
  // Halving the time step at the converged period changes nothing that matters.
  const ConvergenceRow& finer = study.rows.back();
  EXPECT_EQ(finer.time_step_factor, 0.05);
  EXPECT_EQ(finer.period, study.converged_period);
  EXPECT_TRUE(finer.converged);
  EXPECT_EQ(study.table("t_s").rows(), study.rows.size());
}

// Settling brings the sample to rest tied to the load to come: its drift per period is
// measured and far below the resilient strain of Δσ = 1e-8 (~8e-11 here). The loops at
// 1e-8 and 1e-7 are then the same linear response: resilient strains in the ratio 10, and
// Λ_N equal cycle by cycle to well within the scatter of Λ_N over the cycles. Without
// settling the drift (~1e-7 per cycle) swamps the 1e-8 loop and Λ is noise.
TEST(QuasiStatic, SettledSampleResolvesTheTiniestLoads) {
  Scene s = quick_scene();
  s.preparation.max_drift = 1e-12;
  validate(s);
  const Packing settled = prepare_sample(s);
  EXPECT_LT(settled.report.drift_per_period, 1e-12);
  s.loading.cycles = 12;
  s.loading.amplitude = 1e-8;
  const RunResult small = run_at(s, settled);
  s.loading.amplitude = 1e-7;
  const RunResult larger = run_at(s, settled);
  std::vector<double> lambda_small, lambda_larger;
  for (std::size_t k = 1; k < small.cycles.rows(); ++k) {
    const double ratio =
        larger.cycles.values("resilient_strain")[k] / small.cycles.values("resilient_strain")[k];
    EXPECT_NEAR(ratio, 10.0, 1e-2) << "cycle " << k + 1;
    lambda_small.push_back(small.cycles.values("Lambda")[k]);
    lambda_larger.push_back(larger.cycles.values("Lambda")[k]);
    // The permanent strain moves by far less than the loop.
    EXPECT_LT(std::abs(small.cycles.values("dgamma_dN")[k]),
              0.1 * small.cycles.values("resilient_strain")[k]);
  }
  std::vector<double> sorted = lambda_small;
  std::sort(sorted.begin(), sorted.end());
  const double scatter = sorted[sorted.size() * 3 / 4] - sorted[sorted.size() / 4];
  ASSERT_GT(scatter, 0.0);
  EXPECT_LT(std::abs(median(lambda_small) - median(lambda_larger)), 0.1 * scatter);
  for (std::size_t k = 0; k < lambda_small.size(); ++k)
    EXPECT_NEAR(lambda_small[k], lambda_larger[k], 0.1 * scatter) << "cycle " << k + 2;
}

// A seed's prepared sample depends on the grains and the preparation only: runs at any
// loading period or history sampling start from the same packing, bit for bit.
TEST(QuasiStatic, PreparedSampleDoesNotDependOnTheLoading) {
  Scene a = quick_scene();
  a.grains.count = 40;
  Scene b = a;
  b.loading.period = 8000.0;
  b.output.samples_per_cycle = 25;
  validate(a);
  validate(b);
  const Packing pa = prepare_sample(a), pb = prepare_sample(b);
  EXPECT_EQ(pa.particles.x, pb.particles.x);
  EXPECT_EQ(pa.particles.vy, pb.particles.vy);
  EXPECT_EQ(pa.spring_xi, pb.spring_xi);
  EXPECT_EQ(pa.width, pb.width);
}

// Seeds make different samples, the same seed the same sample bit for bit.
TEST(QuasiStatic, SeedsMakeDifferentSamplesAndTheSameSeedTheSameBits) {
  Scene a = quick_scene();
  a.grains.count = 40;
  Scene b = a;
  b.grains.seed = 8;
  validate(a);
  validate(b);
  double side_a = 0, side_b = 0, side_c = 0;
  const Particles pa = generate_disks(a, &side_a), pb = generate_disks(b, &side_b);
  const Particles pc = generate_disks(a, &side_c);
  EXPECT_NE(pa.radius, pb.radius);
  EXPECT_NE(pa.x, pb.x);
  EXPECT_EQ(pa.radius, pc.radius);
  EXPECT_EQ(pa.x, pc.x);
  EXPECT_EQ(side_a, side_c);
}
