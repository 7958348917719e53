// Shakedown checks (plasticity/shakedown.hpp): the classifier on hand-made per-cycle tables with
// known limits, Melan's static check and the limit search against the closed forms of
// docs/physics.md §3.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "common/cycle_measures.hpp"
#include "common/error.hpp"
#include "plasticity/shakedown.hpp"

namespace sp = shakedown::plasticity;
using sp::Regime;

namespace {

// ----------------------------------------------------------------------------- models

// Two surfaces, R_1 = 1 (H_1 = 1e3) inside a failure surface R_2 = 3, stress form.
// On the DEM path with P0 = 100: elastic to Δσ = 2 R_1/P0 = 0.02, elastic shakedown to
// 4 R_1/P0 = 0.04, plastic shakedown to 2 R_2/P0 = 0.06, then collapse.
constexpr double kP0 = 100.0, kPeriod = 1.0;
sp::ModelParameters mroz_two_surfaces() {
  sp::ModelParameters m;
  m.name = "mroz-2";
  m.elasticity = {1e4, 1e4, 1.0, 0.0};
  m.surfaces = {{1.0, 1e3, 0.0}, {3.0, 0.0, 0.0}};
  return m;
}

// Single surface with Armstrong–Frederick recall: R = 200, H = C = 2e4, ζ = 100, so
// c = C/ζ = 200 and the recall saturates at |α| → 200; no failure surface.
sp::ModelParameters armstrong_frederick() {
  sp::ModelParameters m;
  m.name = "af";
  m.elasticity = {1e5, 1e5, 1.0, 0.0};
  m.surfaces = {{200.0, 2e4, 100.0}};
  return m;
}

// A stress cycle q ∈ [q_min, q_max] (cosine, starting at q_min) at constant p.
sp::LoadPath stress_cycle(double q_min, double q_max, int cycles = 1) {
  sp::LoadPath path;
  path.p = {sp::Control::stress, sp::Channel::Kind::cosine, 1000.0, 0.0, 1.0, {}, {}};
  path.q = {sp::Control::stress, sp::Channel::Kind::cosine, q_min, q_max - q_min, 1.0, {}, {}};
  path.period = 1.0;
  path.cycles = cycles;
  path.description = "stress cycle";
  return path;
}

// ----------------------------------------------------------------- hand-made responses

// A Response whose /cycles table has the shared columns (built by cycle_row, as the
// Recorder does) and the model's per-cycle dissipation column, from per-cycle series.
struct Series {
  std::function<double(int)> dgamma;       // Δγ_N
  std::function<double(int)> dissipation;  // D_N
  double resilient = 1e-2;                 // resilient strain of every cycle
  double q_range = 10.0;
};
sp::Response synthetic(const Series& s, int cycles) {
  sp::Response r;
  r.cycles = shakedown::Table("cycles");
  shakedown::add_cycle_columns(r.cycles, "k_n", "t_s");
  r.cycles.add_column("dissipation", "k_n", "dissipation during the cycle");
  double gamma = 0.0;
  for (int n = 1; n <= cycles; ++n) {
    shakedown::CycleMeasures m;
    m.cycle = n;
    m.t_end = n;
    const double previous = gamma;
    gamma += s.dgamma(n);
    m.gamma = gamma;
    m.gamma_max = gamma + s.resilient;
    m.q_range = s.q_range;
    m.loop_dissipation = m.loop_dissipation_total = s.dissipation(n);
    m.loading_work = 0.5 * s.q_range * s.resilient;  // the normaliser W_N = 0.05
    std::vector<double> row = shakedown::cycle_row(m, previous, 0.0);
    row.push_back(s.dissipation(n));
    r.cycles.append_row(row);
  }
  r.cycles_done = cycles;
  r.final_state.gamma = r.final_state.gamma_p = gamma;
  return r;
}

}  // namespace

// ============================================================= classifier, hand-made

TEST(ClassifyResponse, GeometricRatchetRateIsExtrapolatedToItsLimit) {
  // Δγ_N = 1e-3 + 4e-4 · 0.8^N: Aitken Δ² is exact for a geometric approach, so the fitted
  // dγ_∞ is 1e-3 to rounding (the last value is still 1e-3 + 4e-4·0.8^30 = 1e-3 (1 + 5e-4)).
  const Series s{[](int n) { return 1e-3 + 4e-4 * std::pow(0.8, n); },
                 [](int n) { return 0.02 + 0.01 * std::pow(0.8, n); }};
  const sp::ShakedownClassification c = sp::classify_response(synthetic(s, 30));
  EXPECT_EQ(c.regime, Regime::ratcheting) << c.reason;
  EXPECT_TRUE(c.clear);
  EXPECT_EQ(c.gamma_rate.method, "aitken");
  EXPECT_NEAR(c.gamma_rate.limit, 1e-3, 1e-14);
  EXPECT_LT(c.gamma_rate.uncertainty, 1e-13);
  EXPECT_NEAR(c.dissipation.limit, 0.02, 1e-13);
  // r_∞ = 1e-3 / 1e-2 = 0.1 against the threshold 1e-8: 7 decades.
  EXPECT_NEAR(c.confidence, 7.0, 1e-9);
  EXPECT_EQ(c.ratchet_ratio.first_cycle, 2);
}

TEST(ClassifyResponse, PowerLawApproachGetsAnHonestErrorBar) {
  // Δγ_N = 1e-3 (1 + 1/N²), the slow approach of a post-compaction phase: Aitken leaves
  // ≈ 1e-3/(3N²) = 2e-7 at N = 40, and the error bar must cover it (but stay far below the
  // raw distance 6e-7 of the last value).
  const Series s{[](int n) { return 1e-3 * (1.0 + 1.0 / (double(n) * n)); },
                 [](int) { return 0.02; }};
  const sp::ShakedownClassification c = sp::classify_response(synthetic(s, 40));
  EXPECT_EQ(c.regime, Regime::ratcheting);
  const double error = std::abs(c.gamma_rate.limit - 1e-3);
  EXPECT_GT(error, 1e-7);                      // the extrapolation is not exact here ...
  EXPECT_LE(error, c.gamma_rate.uncertainty);  // ... and the error bar says so
  EXPECT_LT(c.gamma_rate.uncertainty, 1e-3 / (40.0 * 40.0));
  EXPECT_TRUE(c.gamma_rate.converged);  // u ~ 3e-7 ≤ convergence_tolerance 1e-3 × |limit|
}

TEST(ClassifyResponse, DecayingDissipationIsElasticShakedown) {
  const Series s{[](int n) { return 1e-3 * std::pow(0.5, n); },
                 [](int n) { return 0.05 * std::pow(0.5, n); }};
  const sp::ShakedownClassification c = sp::classify_response(synthetic(s, 40));
  EXPECT_EQ(c.regime, Regime::elastic_shakedown) << c.reason;
  EXPECT_TRUE(c.clear);
  // Differences below 1e-3 × the threshold count as zero, so the fit stops at the last
  // value 0.5^40 = 9.1e-13 instead of extrapolating further.
  EXPECT_LT(c.dissipation_ratio.limit, 1e-11);
  EXPECT_NEAR(c.total_dissipation, 0.05 * (1.0 - std::pow(0.5, 40)), 1e-15);
}

TEST(ClassifyResponse, ConstantLoopsWithoutAccumulationArePlasticShakedown) {
  const Series s{[](int n) { return n == 1 ? 5e-3 : 0.0; }, [](int) { return 0.01; }};
  const sp::ShakedownClassification c = sp::classify_response(synthetic(s, 20));
  EXPECT_EQ(c.regime, Regime::plastic_shakedown) << c.reason;
  EXPECT_TRUE(c.clear);
  EXPECT_EQ(c.dissipation.method, "constant");
  EXPECT_DOUBLE_EQ(c.dissipation.limit, 0.01);
  EXPECT_DOUBLE_EQ(c.dissipation_ratio.limit, 0.01 / 0.05);
  EXPECT_EQ(c.gamma_rate.limit, 0.0);
  // The ratchet rate is exactly 0 (16 decades, the cap); d_∞ = 0.2 is log10(0.2/1e-8) above.
  EXPECT_NEAR(c.confidence, std::log10(0.2 / 1e-8), 1e-9);
}

TEST(ClassifyResponse, GrowingRateIsIncrementalCollapse) {
  const Series s{[](int n) { return 1e-4 * std::pow(1.1, n); }, [](int) { return 0.01; }};
  const sp::ShakedownClassification c = sp::classify_response(synthetic(s, 20));
  EXPECT_EQ(c.regime, Regime::incremental_collapse) << c.reason;
  EXPECT_TRUE(c.ratchet_ratio.diverging);
  EXPECT_FALSE(c.clear);  // needs a longer run to confirm
}

TEST(ClassifyResponse, ThresholdsDecideAndSetTheConfidence) {
  // A ratchet ratio of 2e-8 (Δγ = 2e-10, resilient 1e-2) against the default 1e-8 is
  // ratcheting with log10(2) decades; with the threshold raised to 1e-7 it is shakedown.
  const Series s{[](int) { return 2e-10; }, [](int) { return 0.01; }};
  const sp::Response r = synthetic(s, 20);
  sp::ShakedownClassification c = sp::classify_response(r);
  EXPECT_EQ(c.regime, Regime::ratcheting);
  EXPECT_NEAR(c.confidence, std::log10(2.0), 1e-9);
  sp::ClassifyOptions o;
  o.ratchet_threshold = 1e-7;
  c = sp::classify_response(r, o);
  EXPECT_EQ(c.regime, Regime::plastic_shakedown);
  o.ratchet_threshold = -1.0;
  EXPECT_THROW(sp::classify_response(r, o), shakedown::Error);
}

TEST(ClassifyResponse, StatusAndNoFlow) {
  const Series none{[](int) { return 0.0; }, [](int) { return 0.0; }};
  sp::Response r = synthetic(none, 20);
  EXPECT_EQ(sp::classify_response(r).regime, Regime::elastic);
  r.status = sp::RunStatus::collapse;
  EXPECT_EQ(sp::classify_response(r).regime, Regime::incremental_collapse);
  EXPECT_TRUE(sp::classify_response(r).clear);
  r.status = sp::RunStatus::numerical_failure;
  EXPECT_EQ(sp::classify_response(r).regime, Regime::undetermined);
}

// ===================================================================== Melan check

TEST(MelanCheck, MrozOnTheDemPathAgreesWithTheClosedForms) {
  const sp::ModelParameters m = mroz_two_surfaces();
  // q ∈ [0, P0 Δσ/2]: half range P0 Δσ/4, centre P0 Δσ/4; limit 4 R_1/P0 = 0.04.
  for (double a : {0.01, 0.03, 0.04, 0.05}) {
    const sp::MelanResult r = sp::melan_check(m, sp::cyclic_biaxial_path(kP0, a, kPeriod, 1));
    EXPECT_NEAR(r.radius, kP0 * a / 4.0, 1e-13);
    EXPECT_NEAR(r.centre, kP0 * a / 4.0, 1e-13);
    EXPECT_NEAR(r.margin, 1.0 - kP0 * a / 4.0, 1e-13);
    EXPECT_EQ(r.backstress_bound, 2.0);  // R_2 − R_1 (failure surface)
    EXPECT_EQ(r.outer_limit, 3.0);
    EXPECT_EQ(r.elastic_from_virgin, a <= 0.02);
    EXPECT_EQ(r.verdict,
              a <= 0.04 ? sp::MelanVerdict::elastic_shakedown : sp::MelanVerdict::not_guaranteed)
        << a << ": " << r.explanation;
  }
  // Just either side of the limit, and the failure surface at 2 R_2/P0 = 0.06.
  auto verdict = [&](double a) {
    return sp::melan_check(m, sp::cyclic_biaxial_path(kP0, a, kPeriod, 1)).verdict;
  };
  EXPECT_EQ(verdict(0.04 * (1 - 1e-9)), sp::MelanVerdict::elastic_shakedown);
  EXPECT_EQ(verdict(0.04 * (1 + 1e-9)), sp::MelanVerdict::not_guaranteed);
  EXPECT_EQ(verdict(0.06 * (1 - 1e-9)), sp::MelanVerdict::not_guaranteed);
  EXPECT_EQ(verdict(0.06), sp::MelanVerdict::failure);
}

TEST(MelanCheck, RecallBoundsTheBackstress) {
  // AF: |α| < c = 200, so |q| < R + c = 400 can be carried. q ∈ [−150, 240]: half range
  // 195 ≤ 200, admissible α ∈ [40, 50]; q ∈ [−150, 300] (range 450 > 400) never shakes down;
  // q_max = 410 ≥ 400 is beyond the saturated recall.
  const sp::ModelParameters m = armstrong_frederick();
  sp::MelanResult r = sp::melan_check(m, stress_cycle(-150.0, 240.0));
  EXPECT_EQ(r.verdict, sp::MelanVerdict::elastic_shakedown) << r.explanation;
  EXPECT_DOUBLE_EQ(r.backstress_bound, 200.0);
  EXPECT_DOUBLE_EQ(r.outer_limit, 400.0);
  EXPECT_NEAR(r.alpha_min, 40.0, 1e-12);
  EXPECT_NEAR(r.alpha_max, 50.0, 1e-12);
  EXPECT_NEAR(r.backstress, 45.0, 1e-12);
  EXPECT_EQ(sp::melan_check(m, stress_cycle(-150.0, 300.0)).verdict,
            sp::MelanVerdict::not_guaranteed);
  EXPECT_EQ(sp::melan_check(m, stress_cycle(-150.0, 410.0)).verdict, sp::MelanVerdict::failure);
}

// Fading recall: the static check asks for the faded state, ζ → r ζ⁰. With r = 0.5 the AF
// bound c = 1/(ζ c) doubles to 400 (outer limit R + 400 = 600), so q_max = 410, beyond the
// constant-recall limit 400, is no failure; with r = 0 nothing bounds α (no failure surface):
// a range ≤ 2R shakes down wherever it sits.
TEST(MelanCheck, FadingRecallBoundsWithTheFadedRecall) {
  sp::ModelParameters m = armstrong_frederick();
  m.recall_fading = {5e-3, 0.5};
  sp::MelanResult r = sp::melan_check(m, stress_cycle(-150.0, 410.0));
  EXPECT_EQ(r.verdict, sp::MelanVerdict::not_guaranteed) << r.explanation;
  EXPECT_DOUBLE_EQ(r.backstress_bound, 400.0);
  EXPECT_DOUBLE_EQ(r.outer_limit, 600.0);
  EXPECT_EQ(sp::melan_check(m, stress_cycle(-150.0, 610.0)).verdict, sp::MelanVerdict::failure);
  m.recall_fading.floor = 0.0;
  r = sp::melan_check(m, stress_cycle(1000.0, 1390.0));
  EXPECT_EQ(r.verdict, sp::MelanVerdict::elastic_shakedown) << r.explanation;
  EXPECT_TRUE(std::isinf(r.outer_limit));
}

TEST(MelanCheck, StressRatioFormUsesQOverP) {
  // x = q/(P0 + q) on the DEM path: η_max = P0Δσ/2 / (P0 (1 + Δσ/2)), so the range fits
  // 2 m_1 = 0.4 iff Δσ ≤ 4/3 (η_max = 0.4).
  sp::ModelParameters m;
  m.form = sp::SurfaceForm::stress_ratio;
  m.elasticity = {1e4, 1e4, 1.0, 0.0};
  m.surfaces = {{0.2, 10.0, 0.0}, {0.9, 0.0, 0.0}};
  auto melan = [&](double a) {
    return sp::melan_check(m, sp::cyclic_biaxial_path(kP0, a, kPeriod, 1));
  };
  EXPECT_NEAR(melan(4.0 / 3.0).radius, 0.2, 1e-14);
  EXPECT_EQ(melan(4.0 / 3.0 * (1 - 1e-9)).verdict, sp::MelanVerdict::elastic_shakedown);
  EXPECT_EQ(melan(4.0 / 3.0 * (1 + 1e-9)).verdict, sp::MelanVerdict::not_guaranteed);
}

TEST(MelanCheck, RejectsStrainControlAndBadOptions) {
  sp::LoadPath path = sp::cyclic_biaxial_path(kP0, 0.01, kPeriod, 2);
  sp::MelanOptions o;
  o.cycle = 3;
  EXPECT_THROW(sp::melan_check(mroz_two_surfaces(), path, o), shakedown::Error);
  path.q.control = sp::Control::strain;
  EXPECT_THROW(sp::melan_check(mroz_two_surfaces(), path), shakedown::Error);
}

// ============================================================ incremental, with runs

TEST(RunUntilClassified, MrozEitherSideOfTheLimitsAgreesWithMelan) {
  const sp::ModelParameters m = mroz_two_surfaces();
  struct Case {
    double amplitude;
    Regime regime;
    sp::MelanVerdict melan;
  };
  for (const Case& k :
       {Case{0.01, Regime::elastic, sp::MelanVerdict::elastic_shakedown},
        Case{0.04 * (1 - 1e-3), Regime::elastic_shakedown, sp::MelanVerdict::elastic_shakedown},
        Case{0.04 * (1 + 1e-3), Regime::plastic_shakedown, sp::MelanVerdict::not_guaranteed},
        Case{0.06 * (1 + 1e-3), Regime::incremental_collapse, sp::MelanVerdict::failure}}) {
    const sp::LoadPath path = sp::cyclic_biaxial_path(kP0, k.amplitude, kPeriod, 1);
    const sp::ClassifiedRun run = sp::run_until_classified(m, path);
    EXPECT_EQ(run.integrator, sp::Integrator::exact);
    EXPECT_EQ(run.classification.regime, k.regime)
        << k.amplitude << ": " << run.classification.reason;
    EXPECT_TRUE(run.classification.clear) << k.amplitude;
    EXPECT_EQ(run.runs, 1) << k.amplitude;  // Mróz settles in the first batch of 20 cycles
    EXPECT_EQ(sp::melan_check(m, path).verdict, k.melan) << k.amplitude;
  }
}

TEST(RunUntilClassified, ThreeSurfaceMrozLoopIsTheMasingLoopEnergy) {
  // Iwan elements k = (6000, 3000, 1000), ε_y = (1e-4, 3e-4, 1e-3): R = (1, 1.8, 2.5),
  // failure at 2.5. Δσ = 0.045 > 4 R_1/P0 = 0.04: q ∈ [0, 2.25], stress amplitude 1.125 =
  // F(ε_a) with ε_a = (1.125 − 0.6)/4000 = 1.3125e-4; loop energy (docs/physics.md §3)
  // Σ 4 k_i ε_yi (ε_a − ε_yi)_+ = 4·6000·1e-4·3.125e-5 = 7.5e-5, the same every cycle.
  const sp::ModelParameters m = sp::mroz_from_iwan({6000.0, 3000.0, 1000.0}, {1e-4, 3e-4, 1e-3});
  ASSERT_EQ(m.size(), 3);
  const sp::ClassifiedRun run =
      sp::run_until_classified(m, sp::cyclic_biaxial_path(kP0, 0.045, kPeriod, 1));
  const auto& c = run.classification;
  EXPECT_EQ(c.regime, Regime::plastic_shakedown) << c.reason;
  EXPECT_TRUE(c.clear);
  // Exact integrator: closed forms between events, so rounding only.
  EXPECT_NEAR(c.dissipation.limit, 7.5e-5, 1e-12);
  EXPECT_NEAR(c.gamma_rate.limit, 0.0, 1e-15);
}

TEST(RunUntilClassified, ArmstrongFrederickRatchetsAtTheClosedFormRate) {
  // q ∈ [−150, 300], range 450 > 2R = 400, q_max < R + c = 400: steady ratcheting per cycle
  // (1/ζ) ln[(c² − X_a²)/(c² − X_b²)] with X_a = q_min + R = 50, X_b = q_max − R = 100.
  const double c = 200.0, zeta = 100.0, xa = 50.0, xb = 100.0;
  const double rate = std::log((c * c - xa * xa) / (c * c - xb * xb)) / zeta;  // 2.2314e-3
  const sp::ModelParameters m = armstrong_frederick();
  const sp::ClassifiedRun run = sp::run_until_classified(m, stress_cycle(-150.0, 300.0));
  const auto& k = run.classification;
  EXPECT_EQ(k.regime, Regime::ratcheting) << k.reason;
  EXPECT_TRUE(k.clear);
  // The fit extrapolates the geometric approach of Δγ_N; its own error bar is far below
  // 1e-9 of the rate once converged, so a relative 1e-8 is a strict test of both.
  EXPECT_NEAR(k.gamma_rate.limit, rate, 1e-8 * rate) << "uncertainty " << k.gamma_rate.uncertainty;
  EXPECT_LT(k.gamma_rate.uncertainty, 1e-8 * rate);
  // Collapse once q_max ≥ R + c: the recall saturates.
  const sp::ClassifiedRun collapse = sp::run_until_classified(m, stress_cycle(-150.0, 410.0));
  EXPECT_EQ(collapse.classification.regime, Regime::incremental_collapse)
      << collapse.classification.reason;
  EXPECT_EQ(collapse.response.status, sp::RunStatus::collapse);
  // Range below 2R: the loops stop dissipating.
  EXPECT_EQ(sp::run_until_classified(m, stress_cycle(-150.0, 240.0)).classification.regime,
            Regime::elastic_shakedown);
}

// The incremental check with the optional terms (docs/plasticity.md §2, §3), on the AF cycle
// q ∈ [−150, 300] that ratchets steadily with constant recall (test above):
//  - recall fading to r = 0 (κ₀ = 5e-3, twice the plastic strain of a half cycle, so the
//    recall falls by e^{−1} a cycle): the ratchet dies out geometrically and the Masing-like
//    loop stays: plastic shakedown, its loop the recall-free one, 2R · 2(q_a − R)/H = 1.0;
//  - r = 0.5: a steady ratchet at the AF rate of ζ = 50, c = 400 (the closed form of
//  docs/physics.md §3);
//  - densification (h = 40 on a compacting dilatancy): the surface grows until the range fits
//    (2R → 450): elastic shakedown, where the same model without it compacts for ever.
// Both run on the exact integrator (collocation in κ, and in ε_c and κ, to rounding); the
// rates are asserted to 1e-6 relative.
TEST(RunUntilClassified, FadingRecallAndDensificationShakeDown) {
  sp::ModelParameters fading = armstrong_frederick();
  fading.recall_fading = {5e-3, 0.0};
  // The same cycle from the virgin state (CVODE starts at q = 0): 0 → 300, then −150 ↔ 300,
  // tabulated for the longest run (640 cycles).
  sp::LoadPath path = stress_cycle(-150.0, 300.0);
  path.q = {sp::Control::stress, sp::Channel::Kind::table, 0.0, 0.0, 1.0, {0.0}, {0.0}};
  for (int n = 0; n < 640; ++n) {
    path.q.times.insert(path.q.times.end(), {n + 0.5, n + 1.0});
    path.q.values.insert(path.q.values.end(), {300.0, -150.0});
  }
  EXPECT_EQ(sp::choose_integrator(fading, path, {}), sp::Integrator::exact);
  const sp::ClassifiedRun shaken = sp::run_until_classified(fading, path);
  EXPECT_EQ(shaken.classification.regime, Regime::plastic_shakedown)
      << shaken.classification.reason;
  EXPECT_NEAR(shaken.classification.dissipation.limit, 1.0, 1e-6);

  fading.recall_fading.floor = 0.5;
  const double c = 400.0, zeta = 50.0, xa = 50.0, xb = 100.0;
  const double rate = std::log((c * c - xa * xa) / (c * c - xb * xb)) / zeta;
  const sp::ClassifiedRun steady = sp::run_until_classified(fading, path);
  EXPECT_EQ(steady.classification.regime, Regime::ratcheting) << steady.classification.reason;
  EXPECT_NEAR(steady.classification.gamma_rate.limit, rate, 1e-6 * rate);

  sp::ModelParameters dense = armstrong_frederick();
  dense.surfaces = {{200.0, 2e4, 0.0}, {1e4, 0.0, 0.0}};
  dense.dilatancy = {0.5, 1e9};
  dense.densification.hardening = 40.0;
  EXPECT_EQ(sp::choose_integrator(dense, path, {}), sp::Integrator::exact);
  const sp::ClassifiedRun elastic = sp::run_until_classified(dense, path);
  EXPECT_EQ(elastic.classification.regime, Regime::elastic_shakedown)
      << elastic.classification.reason;
  // Without densification the same surfaces dissipate for ever and compact every cycle by
  // d_0 × the plastic strain walked, 0.5 · 2 (450 − 400)/H = 2.5e-3: volumetric ratcheting.
  dense.densification.hardening = 0.0;
  const sp::ClassifiedRun compacting = sp::run_until_classified(dense, path);
  EXPECT_EQ(compacting.classification.regime, Regime::ratcheting);
  EXPECT_NEAR(compacting.classification.eps_v_rate.limit, 2.5e-3, 1e-6 * 2.5e-3);
}

TEST(RunUntilClassified, CompactionUnderClosedShearLoopsIsRatcheting) {
  // The two-surface Mróz model with dilatancy d_0 = 0.1, M_d = 1 (the exact integrator with
  // its quadrature, docs/plasticity.md §5; CVODE BDF as the cross-check). Δσ = 0.05:
  // q ∈ [0, 2.5], the γ loops close (plastic shakedown in shear) but
  // each cycle compacts by d_0 ∮ (1 − η/M_d) |dγ^p|, η = q/(P0 + q), over the plastic parts
  // q: 2 → 2.5 (loading) and 0.5 → 0 (unloading), dγ^p = dq/H_1:
  //   ∫_a^b (1 − q/(M (P0+q))) dq / H = [(b − a)(1 − 1/M) + (P0/M) ln((P0+b)/(P0+a))] / H.
  sp::ModelParameters m = mroz_two_surfaces();
  m.dilatancy = {0.1, 1.0};
  auto part = [](double a, double b) {
    return ((b - a) * (1.0 - 1.0) + kP0 * std::log((kP0 + b) / (kP0 + a))) / 1e3;
  };
  const double compaction = 0.1 * (part(2.0, 2.5) + part(0.0, 0.5));  // ≈ 9.8775e-5 per cycle
  const sp::LoadPath path = sp::cyclic_biaxial_path(kP0, 0.05, kPeriod, 1);
  for (sp::Integrator integrator : {sp::Integrator::exact, sp::Integrator::cvode_bdf}) {
    sp::ClassifiedRunOptions o;
    if (integrator != sp::Integrator::exact) o.integrator = integrator;
    EXPECT_EQ(sp::choose_integrator(m, path, o), integrator);
    const sp::ClassifiedRun run = sp::run_until_classified(m, path, o);
    const auto& c = run.classification;
    EXPECT_EQ(c.regime, Regime::ratcheting) << c.reason;
    EXPECT_TRUE(c.clear);
    // CVODE at rtol 1e-8 scatters Δε_v,N by ~5e-6 relative from cycle to cycle (measured; at
    // rtol 1e-12 it matches the closed form to 1e-9): the fit averages, so 2e-5 relative.
    // The quadrature is exact to rounding over a cycle's ~1e3 terms: 1e-10.
    const double tolerance = integrator == sp::Integrator::exact ? 1e-10 : 2e-5;
    EXPECT_NEAR(c.eps_v_rate.limit, compaction, tolerance * compaction);
    // Shear loops close: Δγ_N is integration noise, far below the volumetric rate.
    EXPECT_LT(std::abs(c.gamma_rate.limit), 1e-3 * compaction);
    std::printf("%s compaction run: %d runs, %ld cycles, deps_v/dN %.12g vs %.12g\n",
                sp::to_string(integrator).c_str(), run.runs, run.cycles_simulated,
                c.eps_v_rate.limit, compaction);
  }
}

// ==================================================================== limit search

TEST(FindLimits, MrozLimitsToTheRequestedTolerance) {
  const sp::ModelParameters m = mroz_two_surfaces();
  sp::LimitOptions o;
  o.relative_tolerance = 1e-6;
  int calls = 0;
  o.progress = [&](const sp::LimitSample&, int evaluations) { EXPECT_EQ(++calls, evaluations); };
  const sp::ShakedownLimits l = sp::find_limits(m, kP0, kPeriod, o);
  // Closed forms: a bracket [low, high] with high/low − 1 ≤ 1e-6 must contain them. The
  // classifier resolves d_∞ = D/W ≥ 1e-8, i.e. an excess of the range over 2 R_1 of ~4e-9
  // relative for these moduli, far inside the tolerance.
  auto expect_bracket = [&](const sp::LimitBracket& b, double exact) {
    ASSERT_TRUE(b.found()) << b.name << " " << sp::to_string(b.location);
    EXPECT_LE(b.low, exact) << b.name;
    EXPECT_GE(b.high, exact) << b.name;
    EXPECT_LE(b.high / b.low - 1.0, 1e-6) << b.name;
  };
  expect_bracket(l.elastic, 2.0 * 1.0 / kP0);
  expect_bracket(l.shakedown, 4.0 * 1.0 / kP0);
  expect_bracket(l.collapse, 2.0 * 3.0 / kP0);
  expect_bracket(l.melan_shakedown, 4.0 * 1.0 / kP0);
  expect_bracket(l.melan_failure, 2.0 * 3.0 / kP0);
  EXPECT_EQ(l.shakedown.below, Regime::elastic_shakedown);
  EXPECT_EQ(l.shakedown.above, Regime::plastic_shakedown);
  // No recall: no ratcheting; the onset of accumulation is the collapse limit itself.
  EXPECT_FALSE(l.has(Regime::ratcheting));
  EXPECT_TRUE(l.has(Regime::plastic_shakedown));
  EXPECT_EQ(l.ratcheting.low, l.collapse.low);
  EXPECT_EQ(l.ratcheting.above, Regime::incremental_collapse);
  EXPECT_TRUE(l.monotone);
  EXPECT_EQ(l.unclear, 0);
  EXPECT_EQ(l.integrator, sp::Integrator::exact);
  EXPECT_EQ(calls, l.evaluations);
  EXPECT_EQ(static_cast<int>(l.samples.size()), l.evaluations);
  std::printf(
      "find_limits Mroz: elastic %.9g shakedown %.9g collapse %.9g; %d evaluations, %d "
      "runs\n",
      l.elastic.estimate, l.shakedown.estimate, l.collapse.estimate, l.evaluations, l.runs);
}

TEST(FindLimits, ArmstrongFrederickRatchetsWithoutPlasticShakedown) {
  // One surface R = 1, C = H = 1e3, ζ = 100 (c = 10) on the DEM path, q ∈ [0, P0Δσ/2]:
  // elastic to q_max = R (Δσ = 0.02), elastic shakedown to a range 2R (0.04), then
  // ratcheting at (1/ζ) ln[(c² − R²)/(c² − (q_max − R)²)] > 0 at once (no plastic shakedown
  // in between), collapse at q_max = R + c (Δσ = 0.22). The collapse strain is lifted so
  // that the strain accumulated by fast ratcheting does not end the runs first.
  sp::ModelParameters m;
  m.elasticity = {1e4, 1e4, 1.0, 0.0};
  m.surfaces = {{1.0, 1e3, 100.0}};
  sp::LimitOptions o;
  o.relative_tolerance = 1e-4;
  o.run.integration.collapse_strain = 1e9;
  const sp::ShakedownLimits l = sp::find_limits(m, kP0, kPeriod, o);
  auto expect_bracket = [&](const sp::LimitBracket& b, double exact) {
    ASSERT_TRUE(b.found()) << b.name << " " << sp::to_string(b.location);
    EXPECT_LE(b.low, exact) << b.name;
    EXPECT_GE(b.high, exact) << b.name;
    EXPECT_LE(b.high / b.low - 1.0, 1e-4) << b.name;
  };
  expect_bracket(l.elastic, 0.02);
  expect_bracket(l.shakedown, 0.04);
  expect_bracket(l.ratcheting, 0.04);
  expect_bracket(l.collapse, 0.22);
  expect_bracket(l.melan_shakedown, 0.04);
  expect_bracket(l.melan_failure, 0.22);
  EXPECT_EQ(l.shakedown.above, Regime::ratcheting);
  EXPECT_TRUE(l.has(Regime::ratcheting));
  EXPECT_FALSE(l.has(Regime::plastic_shakedown));
  EXPECT_TRUE(l.monotone);
  std::printf("find_limits AF: shakedown %.7g collapse %.7g; %d evaluations, %d runs, %.3f s\n",
              l.shakedown.estimate, l.collapse.estimate, l.evaluations, l.runs, l.wall_seconds);
}

TEST(FindLimits, RejectsBadOptions) {
  sp::LimitOptions o;
  o.amplitude_min = 1.0;
  o.amplitude_max = 0.5;
  EXPECT_THROW(sp::find_limits(mroz_two_surfaces(), kP0, kPeriod, o), shakedown::Error);
  o = {};
  o.relative_tolerance = 0.0;
  EXPECT_THROW(sp::find_limits(mroz_two_surfaces(), kP0, kPeriod, o), shakedown::Error);
  EXPECT_THROW(sp::find_limits(mroz_two_surfaces(), -1.0, kPeriod), shakedown::Error);
}
