// The optional terms of the nested-surface model (docs/plasticity.md §2–§4): recall that
// fades with the accumulated plastic strain, densification hardening, and the overstress
// viscosity, each against a closed form; and the model file's keys for them.
//
// CVODE runs use rtol 1e-10 (atol 1e-14 on strains): the rate-independent solution between
// located events is a quadrature of smooth rates, whose global error stays within a few
// hundred rtol (tests/test_plasticity_cvode.cpp) — the 1e-7 relative checks keep that margin.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

namespace sp = shakedown::plasticity;
using sp::Control;
using sp::Integrator;

namespace {

sp::Channel constant_stress(double value) {
  return {Control::stress, sp::Channel::Kind::cosine, value, 0.0, 1.0, {}, {}};
}

sp::Channel table(Control control, std::vector<double> times, std::vector<double> values) {
  return {control, sp::Channel::Kind::table, 0.0, 0.0, 1.0, std::move(times), std::move(values)};
}

// q: 0 → q_max at t = 0.5, then q_min at t = 1, q_max at 1.5, …: every cycle N ends at q_min,
// so γ_N is the permanent strain at the same stress each cycle.
sp::LoadPath one_sided_cycles(double q_max, double q_min, int cycles) {
  std::vector<double> t{0.0}, v{0.0};
  for (int n = 0; n < cycles; ++n) {
    t.push_back(n + 0.5);
    v.push_back(q_max);
    t.push_back(n + 1.0);
    v.push_back(q_min);
  }
  sp::LoadPath path;
  path.p = constant_stress(1.0);
  path.q = table(Control::stress, t, v);
  path.period = 1.0;
  path.cycles = cycles;
  return path;
}

sp::IntegrationOptions tight(int samples = 0) {
  sp::IntegrationOptions o;
  o.integrator = Integrator::cvode_bdf;
  o.relative_tolerance = 1e-10;
  o.absolute_tolerance = 1e-14;
  o.samples_per_cycle = samples;
  o.collapse_strain = 10.0;
  return o;
}

const std::vector<double>& col(const sp::Response& r, const std::string& name) {
  return r.cycles.values(name);
}

double rel(double a, double b) {
  return std::abs(a - b) / std::max(std::abs(b), 1e-300);
}

// One Armstrong–Frederick surface: R = 1, H = 100 (c = 0.01), ζ⁰ = 20, G = K = 1000, cycled
// between q_min = −1.5 and q_max = 3. The centre runs over [X_a, X_b] = [q_min + R, q_max − R]
// = [−0.5, 2] every half cycle (it is tied to the stress point while the surface slides), so
// each half cycle makes the plastic strain L ≈ c (X_b − X_a) = 0.025 and κ grows by ≈ 2L a
// cycle. cζ⁰X_b = 0.4 < 1: far from saturation.
constexpr double kR = 1.0, kH = 100.0, kZeta = 20.0, kQmax = 3.0, kQmin = -1.5;
constexpr double kXa = kQmin + kR, kXb = kQmax - kR;

sp::ModelParameters fading_surface(double kappa0, double floor) {
  sp::ModelParameters m;
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 1000.0;
  m.surfaces = {{kR, kH, kZeta}};
  m.recall_fading = {kappa0, floor};
  return m;
}

}  // namespace

// r = 0: ζ = ζ⁰ e^{−κ/κ₀}. To first order in cζX the cycle's ratchet is
//   δ_N = c² ∫ ζ(κ(α)) α dα over both halves ∝ ζ_N (the recall at the cycle's start),
// and ζ_{N+1} = ζ_N e^{−2L/κ₀}, so the increments form a geometric series with ratio
// ρ = e^{−2L/κ₀}; the corrections are of relative order cζ_N X, which fades with ζ_N itself.
// Asserted: (1) the ratio of successive increments tends to ρ (within 1e-3 by cycle 30,
// where cζ_N X_b = 0.4 ρ^30 ≈ 1e-3 bounds the correction); (2) the total strain converges to
// the sum of the series from cycle 30 on, γ_30 + δ_30 ρ/(1 − ρ), to the same relative order
// of the tail (1e-3 · δ_30 ρ/(1 − ρ)); (3) the dissipation per cycle tends to the Masing
// (Prager) loop of the recall-free surface, 4 R (q_a − R)/H with q_a = (q_max − q_min)/2.
TEST(RecallFading, RatchetIsAGeometricSeriesAndShakesDownToTheMasingLoop) {
  const double kappa0 = 0.25;
  const int cycles = 200;
  const auto r = sp::simulate_cvode(fading_surface(kappa0, 0.0),
                                    one_sided_cycles(kQmax, kQmin, cycles), tight());
  ASSERT_TRUE(r.complete()) << r.message;
  const auto& gamma = col(r, "gamma");
  const auto& rate = col(r, "dgamma_dN");
  const double L = (kXb - kXa) / kH;
  const double rho = std::exp(-2.0 * L / kappa0);
  // (1) The increments are positive (a ratchet) and their ratio approaches ρ as ζ_N fades.
  for (int n = 1; n < 60; ++n) ASSERT_GT(rate[n], 0.0) << "cycle " << n + 1;
  // Up to cycle 30: by cycle 40 the increment is ~1e-4 of the first and its difference of
  // two γ's carries the integration error (1e-10 γ ≈ 1e-5 of it), the floor of the ratio.
  double previous_deviation = 1.0;
  for (int n : {2, 5, 10, 20, 30}) {
    const double deviation = std::abs(rate[n] / rate[n - 1] / rho - 1.0);
    std::cout << "  cycle " << n + 1 << ": delta_N/delta_{N-1}/rho - 1 = " << deviation << "\n";
    EXPECT_LT(deviation, previous_deviation) << "cycle " << n + 1;
    previous_deviation = deviation;
  }
  EXPECT_LT(std::abs(rate[30] / rate[29] / rho - 1.0), 1e-3);
  // (2) The total: the sum of the geometric tail from cycle 31 (index 30) on.
  const double tail = rate[30] * rho / (1.0 - rho);
  const double predicted = gamma[30] + tail;
  std::cout << "  gamma_200 = " << gamma[cycles - 1] << ", geometric sum " << predicted
            << ", difference / tail = " << std::abs(gamma[cycles - 1] - predicted) / tail << "\n";
  EXPECT_LT(std::abs(gamma[cycles - 1] - predicted), 1e-3 * tail)
      << "γ_200 = " << gamma[cycles - 1] << ", geometric sum " << predicted;
  // It has converged: the last increment is at the integration floor (1e-8 of γ).
  EXPECT_LT(std::abs(rate[cycles - 1]), 1e-8 * gamma[cycles - 1]);
  // (3) The loop of a recall-free surface: 4 R (q_a − R)/H = 0.05; ζ_200 ≈ ζ⁰ e^{−40}, so
  // only the integration error (1e-8 relative) is left.
  const double masing = 4.0 * kR * (0.5 * (kQmax - kQmin) - kR) / kH;
  EXPECT_LT(rel(col(r, "loop_dissipation")[cycles - 1], masing), 1e-7);
  EXPECT_LT(rel(col(r, "dissipation")[cycles - 1], masing), 1e-7);
  // and early on, with the recall still strong, it is measurably not the Masing loop yet.
  EXPECT_GT(rel(col(r, "loop_dissipation")[1], masing), 1e-3);
}

// r > 0: ζ → r ζ⁰ as κ grows without bound, and the ratchet tends to the steady
// Armstrong–Frederick rate of docs/physics.md §3 at that recall,
//   (1/ζ_∞) ln[(c_∞² − X_a²)/(c_∞² − X_b²)],  c_∞ = H/ζ_∞:
// after 200 cycles κ ≈ 10 = 40 κ₀, the fading part (1 − r) e^{−40} is far below the
// integration error, so the closed form holds to it (1e-7 relative).
TEST(RecallFading, FloorLeavesTheSteadyArmstrongFrederickRatchet) {
  const double floor = 0.25, kappa0 = 0.25;
  const int cycles = 200;
  const auto r = sp::simulate_cvode(fading_surface(kappa0, floor),
                                    one_sided_cycles(kQmax, kQmin, cycles), tight());
  ASSERT_TRUE(r.complete()) << r.message;
  const double zeta = floor * kZeta, c = kH / zeta;
  const double steady = std::log((c * c - kXa * kXa) / (c * c - kXb * kXb)) / zeta;
  EXPECT_LT(rel(col(r, "dgamma_dN")[cycles - 1], steady), 1e-7);
  // Early cycles ratchet faster (more recall): the rate decays towards the steady one.
  EXPECT_GT(col(r, "dgamma_dN")[1], 1.5 * steady);
  // κ is the accumulated plastic strain: ≥ the plastic strain range walked, 2L a cycle.
  EXPECT_GT(r.final_state.kappa, 2.0 * (kXb - kXa) / kH * (cycles - 1));
}

// Without fading (κ₀ = 0) the recall is constant: bit-identical to a model that never had
// the key, and the steady rate is the full-recall Armstrong–Frederick one.
TEST(RecallFading, OffIsTheConstantRecallModel) {
  auto off = fading_surface(0.0, 0.0);
  sp::ModelParameters plain = off;
  plain.recall_fading = {};
  const auto path = one_sided_cycles(kQmax, kQmin, 4);
  const auto a = sp::simulate_cvode(off, path, tight(10));
  const auto b = sp::simulate_cvode(plain, path, tight(10));
  ASSERT_TRUE(a.complete());
  EXPECT_EQ(a.history.values("gamma"), b.history.values("gamma"));
  const double c = kH / kZeta;
  const double steady = std::log((c * c - kXa * kXa) / (c * c - kXb * kXb)) / kZeta;
  EXPECT_LT(rel(col(a, "dgamma_dN")[3], steady), 1e-7);
}

// Densification, one hardening surface R⁰ = 1, H = 100 (c = 0.01), no recall, a failure
// surface far out (R = 50), dilatancy with M_d = 1e9 so that D = d_0 = 0.5 (compaction) at
// every stress, h = 40. While the surface slides in direction s,
//   s dα = s dq − R⁰ h dε_c,  dε_c = D |dγ^p|,  |dγ^p| = c s dα
//   ⇒ |dγ^p| = c |dq| / (1 + c R⁰ h D)    (a constant tangent, 1/(H + R⁰ h D)),
// and the radius is R = R⁰ (1 + h ε_c) with ε_c = ε_v^p = D κ. Path q: 0 → 4 → −4 → 4.
// Closed forms, branch by branch (κ_b = plastic strain at the end of branch b):
//   first loading from q = R⁰:         κ_1 = c (4 − R⁰)/(1 + c R⁰ h D)
//   reversal at q = 4 yields at q = 4 − 2 R(ε_c,1), then slides to −4:
//                                      κ_2 − κ_1 = c (8 − 2 R_1)/(1 + c R⁰ h D), R_1 = R⁰(1 + h D
//                                      κ_1)
//   and likewise for the third branch.
// Asserted to 1e-8 relative (CVODE at rtol 1e-10): the plastic strains, ε_c = ε_v^p = D κ, and
// at every plastic sample the radius read from the state, s (q − α), against R⁰ (1 + h ε_c).
TEST(Densification, RadiiGrowByTheLawWithPlasticCompaction) {
  sp::ModelParameters m;
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 1000.0;
  m.surfaces = {{1.0, 100.0, 0.0}, {50.0, 0.0, 0.0}};
  m.dilatancy = {0.5, 1e9};
  m.densification.hardening = 40.0;
  sp::LoadPath path;
  path.p = constant_stress(100.0);
  path.q = table(Control::stress, {0.0, 1.0, 3.0, 5.0}, {0.0, 4.0, -4.0, 4.0});
  path.period = 5.0;
  path.cycles = 1;
  const auto r = sp::simulate_cvode(m, path, tight(500));
  ASSERT_TRUE(r.complete()) << r.message;
  const double c = 0.01, R0 = 1.0, h = 40.0, D = 0.5;
  const double tangent = c / (1.0 + c * R0 * h * D);
  const double k1 = tangent * (4.0 - R0);
  const double R1 = R0 * (1.0 + h * D * k1);
  const double k2 = k1 + tangent * (8.0 - 2.0 * R1);
  const double R2 = R0 * (1.0 + h * D * k2);
  const double k3 = k2 + tangent * (8.0 - 2.0 * R2);
  ASSERT_GT(8.0 - 2.0 * R2, 0.0);  // every branch is plastic
  const auto& t = r.history.values("t");
  const auto& gp = r.history.values("gamma_p");
  const auto& evp = r.history.values("eps_v_p");
  const auto& ec = r.history.values("eps_c");
  const auto& q = r.history.values("q");
  const auto& alpha = r.history.values("alpha_1");
  const auto& active = r.history.values("active_surfaces");
  const auto& dir = r.history.values("flow_direction");
  auto at = [&](double time) {
    for (std::size_t i = 0; i < t.size(); ++i)
      if (std::abs(t[i] - time) < 1e-9) return i;
    ADD_FAILURE() << "no sample at t = " << time;
    return std::size_t{0};
  };
  EXPECT_LT(rel(gp[at(1.0)], k1), 1e-8);
  EXPECT_LT(rel(gp[at(3.0)], k1 - (k2 - k1)), 1e-8);
  EXPECT_LT(rel(gp[at(5.0)], k1 - (k2 - k1) + (k3 - k2)), 1e-8);
  EXPECT_LT(rel(ec[at(5.0)], D * k3), 1e-8);
  EXPECT_LT(rel(r.final_state.eps_c, D * k3), 1e-8);
  int plastic_samples = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(ec[i], evp[i], 1e-12) << "t = " << t[i];  // compaction only: ε_c = ε_v^p
    if (active[i] < 1) continue;
    ++plastic_samples;
    const double radius = dir[i] * (q[i] - alpha[i]);
    EXPECT_LT(rel(radius, R0 * (1.0 + h * ec[i])), 1e-8) << "t = " << t[i];
  }
  EXPECT_GT(plastic_samples, 250);  // of 501: most of the path is plastic
}

// Densification turns a cycle that would dissipate for ever (plastic shakedown of a Mróz
// surface, range 2 q_a > 2 R⁰) into elastic shakedown: the surface grows until the cycle
// fits, R → q_a, and then nothing more happens. Closed form: each plastic half cycle adds
// ε_c = D |Δγ^p| and the radius approaches q_a geometrically; the final radius, read from
// the state after the last cycle, must be q_a to the integration error, and the last cycles
// dissipate nothing.
TEST(Densification, ShakesDownWhenTheSurfaceOutgrowsTheCycle) {
  sp::ModelParameters m;
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 1000.0;
  m.surfaces = {{1.0, 100.0, 0.0}, {50.0, 0.0, 0.0}};
  m.dilatancy = {0.5, 1e9};
  m.densification.hardening = 40.0;
  sp::LoadPath path;
  path.p = constant_stress(100.0);
  std::vector<double> t{0.0}, v{0.0};
  const int cycles = 60;
  for (int n = 0; n < cycles; ++n) {
    t.insert(t.end(), {n + 0.25, n + 0.75, n + 1.0});
    v.insert(v.end(), {1.5, -1.5, 0.0});
  }
  path.q = table(Control::stress, t, v);
  path.cycles = cycles;
  const auto r = sp::simulate_cvode(m, path, tight());
  ASSERT_TRUE(r.complete()) << r.message;
  const double radius = 1.0 * (1.0 + 40.0 * r.final_state.eps_c);
  // Each reversal yields at q_rev − 2R and slides to the other extreme: 2R approaches the
  // range 3 from below, the gap shrinking by 1/(1 + 2 h D c R⁰ ·…) per half cycle; after 60
  // cycles it is below 1e-9 of q_a.
  EXPECT_NEAR(radius, 1.5, 1e-8);
  EXPECT_LT(std::abs(col(r, "loop_dissipation")[cycles - 1]), 1e-9);
  EXPECT_GT(col(r, "loop_dissipation")[0], 1e-3);
}

// The overstress (Perzyna) viscosity, a single failure surface R = 1 with no hardening
// (c = ∞, a Bingham slider with a dashpot, in series with the elastic spring: the
// Maxwell-like body) under the sinusoidal DEM path q = A (1 − cos ωt), p = P0 + q. The
// plastic rate is γ̇^p = ⟨q − R⟩/η_v, so the energy dissipated per cycle is
//   W = (1/η_v) ∫_{q > R} q (q − R) dt = (1/(η_v ω)) ∫_{θ1}^{2π−θ1} q (q − R) dθ,
//   cos θ1 = 1 − R/A,
// closed form below: W ω = const, the loop area falls as 1/frequency. The plastic strain per
// cycle (1/η_v) ∫ (q − R)₊ dt is checked too. CVODE at rtol 1e-10: 1e-7 relative.
TEST(Viscosity, BinghamLoopAreaFallsAsOneOverFrequency) {
  sp::ModelParameters m;
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 100.0;
  m.surfaces = {{1.0, 0.0, 0.0}};
  m.viscosity = 500.0;
  const double p0 = 10.0, amplitude = 0.4;  // q_max = P0 Δσ / 2 = 2 = 2A, A = 1
  const double A = p0 * amplitude / 4.0, R = 1.0;
  const double th = std::acos(1.0 - R / A);
  auto primitive = [&](double x) {  // ∫ q (q − R) dθ with q = A (1 − cos θ)
    const double q1 = A * (x - std::sin(x));
    const double q2 = A * A * (1.5 * x - 2.0 * std::sin(x) + 0.25 * std::sin(2.0 * x));
    return q2 - R * q1;
  };
  auto strain_primitive = [&](double x) { return A * (x - std::sin(x)) - R * x; };
  for (double period : {10.0, 100.0, 1000.0}) {
    const double omega = 2.0 * M_PI / period;
    const double W = (primitive(2.0 * M_PI - th) - primitive(th)) / (m.viscosity * omega);
    const double dgamma =
        (strain_primitive(2.0 * M_PI - th) - strain_primitive(th)) / (m.viscosity * omega);
    const auto r =
        sp::simulate_cvode(m, sp::cyclic_biaxial_path(p0, amplitude, period, 3), tight());
    ASSERT_TRUE(r.complete()) << r.message;
    for (int n = 0; n < 3; ++n) {
      EXPECT_LT(rel(col(r, "dissipation")[n], W), 1e-7) << "period " << period;
      EXPECT_LT(rel(col(r, "loop_dissipation")[n], W), 1e-7) << "period " << period;
      EXPECT_LT(rel(col(r, "dgamma_dN")[n], dgamma), 1e-7) << "period " << period;
    }
  }
}

// As η_v → 0 the viscous loop of a hardening surface (R = 1, H = 100) tends to the
// rate-independent Prager loop of the same cycle, 4 R (q_a − R)/H, and the gap closes in
// proportion to η_v (the overstress is η_v γ̇ while the surface slides; first order). Three
// decades of η_v: the error falls by 10 ± 20 % a decade. The rate-independent run (η_v = 0)
// is the Prager loop itself, at every period (no rate dependence at all).
TEST(Viscosity, LoopTendsToTheRateIndependentOneAsViscosityVanishes) {
  sp::ModelParameters m;
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 1000.0;
  m.surfaces = {{1.0, 100.0, 0.0}};
  const double p0 = 10.0, amplitude = 0.6;  // q = P0 Δσ (1 − cos)/4 ∈ [0, 3]: q_a = 1.5
  const double prager = 4.0 * 1.0 * (1.5 - 1.0) / 100.0;
  for (double period : {1.0, 1000.0}) {
    const auto r = sp::simulate(m, sp::cyclic_biaxial_path(p0, amplitude, period, 3), tight());
    ASSERT_TRUE(r.complete()) << r.message;
    EXPECT_LT(rel(col(r, "loop_dissipation")[2], prager), 1e-8) << "period " << period;
  }
  std::vector<double> errors;
  for (double eta : {1e-2, 1e-3, 1e-4}) {
    auto vp = m;
    vp.viscosity = eta;
    const auto r = sp::simulate_cvode(vp, sp::cyclic_biaxial_path(p0, amplitude, 1.0, 3), tight());
    ASSERT_TRUE(r.complete()) << r.message;
    errors.push_back(std::abs(col(r, "loop_dissipation")[2] - prager));
  }
  for (std::size_t i = 1; i < errors.size(); ++i) {
    const double ratio = errors[i - 1] / errors[i];
    EXPECT_GT(ratio, 8.0) << "η_v step " << i;
    EXPECT_LT(ratio, 12.0) << "η_v step " << i;
  }
  EXPECT_LT(errors.back(), 1e-2 * prager);
}

// Recall fading and densification in the viscoplastic formulation: as η_v → 0 it tends to
// the rate-independent run, the gap closing in proportion to η_v (first order, as for the
// plain model: docs/plasticity.md §4). The fading AF surface of RecallFading.* and the
// densifying surface of Densification.* on their paths, γ_N at the last cycle; two decades
// of η_v, the error falling 8–12× a decade (first order; measured 10.0–10.5).
TEST(Viscosity, FadingAndDensificationTendToTheRateIndependentModel) {
  sp::ModelParameters dense;
  dense.elasticity.shear_modulus = dense.elasticity.bulk_modulus = 1000.0;
  dense.surfaces = {{1.0, 100.0, 0.0}, {50.0, 0.0, 0.0}};
  dense.dilatancy = {0.5, 1e9};
  dense.densification.hardening = 40.0;
  struct Case {
    const char* name;
    sp::ModelParameters model;
    sp::LoadPath path;
  };
  const std::vector<Case> cases = {
      {"fading", fading_surface(0.25, 0.0), one_sided_cycles(kQmax, kQmin, 10)},
      {"densification", dense, one_sided_cycles(4.0, -4.0, 5)}};
  for (const Case& c : cases) {
    const auto reference = sp::simulate_cvode(c.model, c.path, tight());
    ASSERT_TRUE(reference.complete()) << c.name << ": " << reference.message;
    const double target = col(reference, "gamma").back();
    std::vector<double> errors;
    for (double eta : {1e-3, 1e-4, 1e-5}) {
      auto vp = c.model;
      vp.viscosity = eta;
      const auto r = sp::simulate_cvode(vp, c.path, tight());
      ASSERT_TRUE(r.complete()) << c.name << ", η_v = " << eta << ": " << r.message;
      errors.push_back(std::abs(col(r, "gamma").back() - target));
      if (c.model.densification.on()) {
        // The radius grew by the same law: ε_c of the two runs agree to the same order.
        EXPECT_LT(std::abs(r.final_state.eps_c - reference.final_state.eps_c),
                  10.0 * errors.back() + 1e-9)
            << c.name;
      }
    }
    for (std::size_t i = 1; i < errors.size(); ++i) {
      const double ratio = errors[i - 1] / errors[i];
      std::cout << "  " << c.name << ": error ratio per decade of eta " << ratio << "\n";
      EXPECT_GT(ratio, 8.0) << c.name;
      EXPECT_LT(ratio, 12.0) << c.name;
    }
  }
}

// Model files: the new keys read and write back, are range-checked with the file and key
// named, and the terms are refused where they are not implemented.
TEST(OptionalTerms, ModelFileKeysAndValidation) {
  const std::string base = R"(
[elasticity]
shear_modulus = 100.0
[surfaces]
radius = [1.0, 2.0]
modulus = [10.0, 0.0]
recall = [0.5, 0.0]
[dilatancy]
rate = 0.2
)";
  const auto m = sp::parse_model(base +
                                     "[recall_fading]\nstrain = 0.1\nfloor = 0.3\n"
                                     "[densification]\nhardening = 5.0\n",
                                 "m.toml");
  EXPECT_EQ(m.recall_fading.strain, 0.1);
  EXPECT_EQ(m.recall_fading.floor, 0.3);
  EXPECT_EQ(m.densification.hardening, 5.0);
  const auto back = sp::parse_model(sp::to_toml(m), "back.toml");
  EXPECT_EQ(back.recall_fading.strain, 0.1);
  EXPECT_EQ(back.recall_fading.floor, 0.3);
  EXPECT_EQ(back.densification.hardening, 5.0);
  // Off: the written model has no trace of them (outputs unchanged).
  const auto plain = sp::parse_model(base, "plain.toml");
  EXPECT_EQ(sp::to_toml(plain).find("recall_fading"), std::string::npos);
  EXPECT_EQ(sp::to_toml(plain).find("densification"), std::string::npos);
  auto error_of = [&](const std::string& text) {
    try {
      sp::parse_model(text, "bad.toml");
    } catch (const shakedown::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(
      error_of(base + "[recall_fading]\nstrain = -1.0\n").find("bad.toml: recall_fading.strain"),
      std::string::npos);
  EXPECT_NE(error_of(base + "[recall_fading]\nstrain = 0.1\nfloor = 1.5\n").find("[0, 1]"),
            std::string::npos);
  EXPECT_NE(error_of(base + "[recall_fading]\nstrain = 0.1\nrate = 1.0\n")
                .find("unknown key recall_fading.rate"),
            std::string::npos);
  EXPECT_NE(error_of(base + "[densification]\nhardening = -2.0\n").find(">= 0"), std::string::npos);
  const std::string no_recall = R"(
[elasticity]
shear_modulus = 100.0
[surfaces]
radius = [1.0, 2.0]
modulus = [10.0, 0.0]
)";
  EXPECT_NE(error_of(no_recall + "[recall_fading]\nstrain = 0.1\n").find("needs recall"),
            std::string::npos);
  EXPECT_NE(error_of(no_recall + "[densification]\nhardening = 1.0\n").find("dilatancy.rate"),
            std::string::npos);
  // The exact integrator follows densification and fading, with dilatancy, under stress
  // control (tests/test_plasticity_densification_exact.cpp); a strain-controlled shear channel
  // it refuses with the reason.
  sp::LoadPath path = sp::cyclic_biaxial_path(10.0, 0.1, 1.0, 1);
  std::string why;
  EXPECT_TRUE(sp::exact_supports(m, path, &why)) << why;
  path.q.control = Control::strain;
  EXPECT_FALSE(sp::exact_supports(m, path, &why));
  EXPECT_NE(why.find("strain-controlled shear channel"), std::string::npos) << why;
}
