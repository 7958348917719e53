// The exact (event-driven, closed-form) integrator against the closed forms of docs/physics.md §3
// and against an independent parallel-Iwan implementation.
//
// Tolerances: the integrator has no discretisation error, only rounding, so results are
// compared at a relative 1e-12 (a few hundred ulps: a run sums ~1e2–1e4 rounded terms)
// unless stated. Values given with fewer digits (the brief's 0.0076214, 3.740338) are
// compared to half a unit of their last digit.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

using namespace shakedown;
using namespace shakedown::plasticity;

namespace {

constexpr double kRel = 1e-12;

// --- models -----------------------------------------------------------------------------

/// The Iwan system k = [100, 50, 25], ε_y = [0.01, 0.02, 0.04] as a Mróz model:
/// G = 175, radii F(ε_y) = 1.75, 2.5, 3.0, the outermost a failure surface.
ModelParameters iwan_model() {
  return mroz_from_iwan({100.0, 50.0, 25.0}, {0.01, 0.02, 0.04});
}

/// F(ε) = Σ k_i min(ε, ε_yi) for ε ≥ 0 (odd extension below).
double backbone(double eps) {
  const double k[] = {100.0, 50.0, 25.0}, ey[] = {0.01, 0.02, 0.04};
  double f = 0.0;
  for (int i = 0; i < 3; ++i) f += k[i] * std::min(std::abs(eps), ey[i]);
  return std::copysign(f, eps);
}

ModelParameters one_surface(double radius, double modulus, double recall, double shear) {
  ModelParameters m;
  m.name = "one surface";
  m.elasticity.shear_modulus = shear;
  m.elasticity.bulk_modulus = shear;
  m.surfaces = {{radius, modulus, recall}};
  return m;
}

ModelParameters nested(const std::vector<double>& radii, const std::vector<double>& moduli,
                       const std::vector<double>& recall, double shear, double bulk) {
  ModelParameters m;
  m.elasticity.shear_modulus = shear;
  m.elasticity.bulk_modulus = bulk;
  for (std::size_t k = 0; k < radii.size(); ++k)
    m.surfaces.push_back({radii[k], moduli[k], recall.empty() ? 0.0 : recall[k]});
  return m;
}

// --- paths ------------------------------------------------------------------------------

Channel constant_pressure(double p) {
  return {Control::stress, Channel::Kind::cosine, p, 0.0, 1.0, {}, {}};
}

LoadPath table_path(Control control, std::vector<double> times, std::vector<double> values,
                    double period, int cycles, double p = 1.0) {
  LoadPath path;
  path.p = constant_pressure(p);
  path.q = {control, Channel::Kind::table, 0.0, 0.0, 1.0, std::move(times), std::move(values)};
  path.period = period;
  path.cycles = cycles;
  return path;
}

/// q: 0 → q_max at T/2, then q_min at T, q_max at 3T/2, …: cycle N ≥ 2 is the closed
/// stress cycle q_min → q_max → q_min; cycle 1 holds the first loading.
LoadPath stress_cycles(double q_min, double q_max, int cycles, double p = 1.0) {
  std::vector<double> t, v;
  for (int i = 0; i <= 2 * cycles; ++i) {
    t.push_back(0.5 * i);
    v.push_back(i == 0 ? 0.0 : (i % 2 == 1 ? q_max : q_min));
  }
  return table_path(Control::stress, t, v, 1.0, cycles, p);
}

/// γ: 0 at t = 0, ±ε_a at t = 1/4 + k/2 alternately: every cycle N ≥ 2 is a closed strain
/// cycle 0 → ε_a → −ε_a → 0.
LoadPath strain_cycles(double amplitude, int cycles) {
  std::vector<double> t{0.0}, v{0.0};
  for (int k = 0; k <= 2 * cycles; ++k) {
    t.push_back(0.25 + 0.5 * k);
    v.push_back(k % 2 == 0 ? amplitude : -amplitude);
  }
  return table_path(Control::strain, t, v, 1.0, cycles);
}

IntegrationOptions exact(int samples_per_cycle) {
  IntegrationOptions o;
  o.integrator = Integrator::exact;
  o.samples_per_cycle = samples_per_cycle;
  return o;
}

/// Row of the history whose time is closest to t.
std::size_t row_at(const Response& r, double t) {
  const auto& times = r.history.values("t");
  std::size_t best = 0;
  for (std::size_t i = 0; i < times.size(); ++i)
    if (std::abs(times[i] - t) < std::abs(times[best] - t)) best = i;
  EXPECT_NEAR(times[best], t, 1e-9) << "no history row at t = " << t;
  return best;
}

double at(const Response& r, const std::string& column, double t) {
  return r.history.values(column)[row_at(r, t)];
}

void expect_finite(const Table& table, const std::vector<std::string>& allowed_nan = {}) {
  for (const Column& c : table.columns()) {
    if (std::find(allowed_nan.begin(), allowed_nan.end(), c.name) != allowed_nan.end()) continue;
    for (std::size_t i = 0; i < c.values.size(); ++i)
      ASSERT_TRUE(std::isfinite(c.values[i]))
          << table.name() << "." << c.name << "[" << i << "] = " << c.values[i];
  }
}

/// Everything a run returns is finite (the per-cycle resilient modulus and Λ are NaN by
/// definition when the cycle has no resilient strain or no loading work).
void expect_finite(const Response& r) {
  expect_finite(r.history);
  expect_finite(r.cycles, {"resilient_modulus", "Lambda"});
  const State& s = r.final_state;
  for (double v : {s.p, s.q, s.gamma, s.eps_v, s.gamma_p, s.work_dev, s.work_total, s.plastic_work,
                   s.dissipation, s.stored_energy})
    EXPECT_TRUE(std::isfinite(v));
  for (double a : s.backstress) EXPECT_TRUE(std::isfinite(a));
}

double rel_err(double a, double b) {
  return std::abs(a - b) / std::max(std::abs(b), 1e-300);
}

/// An independent parallel Iwan system, strain-driven: element i carries
/// σ_i = clamp(σ_i + k_i Δε, ±k_i ε_yi); σ = Σ σ_i. Exact for monotone increments.
struct ParallelIwan {
  std::vector<double> k, ey, sigma;
  ParallelIwan(std::vector<double> stiffness, std::vector<double> yield)
      : k(std::move(stiffness)), ey(std::move(yield)), sigma(k.size(), 0.0) {}
  double strain = 0.0;
  double move_to(double eps) {
    double total = 0.0;
    for (std::size_t i = 0; i < k.size(); ++i) {
      const double limit = k[i] * ey[i];
      sigma[i] = std::clamp(sigma[i] + k[i] * (eps - strain), -limit, limit);
      total += sigma[i];
    }
    strain = eps;
    return total;
  }
};

}  // namespace

// --- Iwan / Masing ----------------------------------------------------------------------

TEST(ExactIwan, MonotoneBackboneIsTheIwanCurve) {
  const ModelParameters m = iwan_model();
  ASSERT_EQ(m.size(), 3);
  EXPECT_DOUBLE_EQ(m.elasticity.shear_modulus, 175.0);
  EXPECT_DOUBLE_EQ(m.surfaces[0].radius, 1.75);
  EXPECT_DOUBLE_EQ(m.surfaces[1].radius, 2.5);
  EXPECT_DOUBLE_EQ(m.surfaces[2].radius, 3.0);
  // γ = 0.06 t on t ∈ [0, 1]; 600 samples: γ = 1e-4 per sample.
  const Response r =
      simulate_exact(m, table_path(Control::strain, {0.0, 1.0}, {0.0, 0.06}, 1.0, 1), exact(600));
  ASSERT_TRUE(r.complete()) << r.message;
  const double expected[][2] = {{0.01, 1.75}, {0.02, 2.5}, {0.03, 2.75},
                                {0.04, 3.0},  {0.05, 3.0}, {0.06, 3.0}};
  for (const auto& [eps, f] : expected)
    EXPECT_NEAR(at(r, "q", eps / 0.06), f, kRel * f) << "eps = " << eps;
  const auto& g = r.history.values("gamma");
  const auto& q = r.history.values("q");
  double worst = 0.0;
  for (std::size_t i = 0; i < g.size(); ++i)
    worst = std::max(worst, std::abs(q[i] - backbone(g[i])));
  EXPECT_LT(worst, kRel * 3.0);
  std::cout << "[ measured ] backbone max |q - F(gamma)| = " << worst << "\n";
}

TEST(ExactIwan, RandomStrainPathsMatchAParallelIwanSystem) {
  const ModelParameters m = iwan_model();
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> strain(-0.06, 0.06), dt(0.3, 1.7);
  double worst = 0.0;
  for (int trial = 0; trial < 5; ++trial) {
    // Knots at irregular times, many reversals, amplitudes across all three yield strains.
    std::vector<double> t{0.0}, v{0.0};
    while (t.back() < 40.0) {
      t.push_back(t.back() + dt(rng));
      v.push_back(strain(rng) * (trial == 0 ? 0.3 : 1.0));
    }
    const LoadPath path = table_path(Control::strain, t, v, 1.0, 40);
    const Response r = simulate_exact(m, path, exact(13));
    ASSERT_TRUE(r.complete()) << r.message;
    // The reference walks the same knots and sample times in time order.
    ParallelIwan iwan({100.0, 50.0, 25.0}, {0.01, 0.02, 0.04});
    const auto& times = r.history.values("t");
    const auto& q = r.history.values("q");
    const auto& g = r.history.values("gamma");
    std::size_t knot = 1;
    for (std::size_t i = 0; i < times.size(); ++i) {
      while (knot < t.size() && t[knot] < times[i]) iwan.move_to(v[knot++]);
      const double sigma = iwan.move_to(path.q.value(times[i]));
      EXPECT_EQ(g[i], path.q.value(times[i]));
      worst = std::max(worst, std::abs(q[i] - sigma) / 3.0);
    }
  }
  EXPECT_LT(worst, 1e-10);
  std::cout << "[ measured ] Iwan reference max |q - sigma| / 3 = " << worst << "\n";
}

TEST(ExactIwan, MasingUnloading) {
  // Load to ε_a = 0.03 at t = 1, unload to −0.03 at t = 3: σ = σ_r − 2 F((ε_r − ε)/2).
  const Response r = simulate_exact(
      iwan_model(), table_path(Control::strain, {0.0, 1.0, 3.0}, {0.0, 0.03, -0.03}, 1.0, 3),
      exact(20));
  ASSERT_TRUE(r.complete()) << r.message;
  EXPECT_NEAR(at(r, "q", 1.0), 2.75, kRel * 2.75);
  EXPECT_NEAR(at(r, "q", 2.0), -1.5, kRel * 1.5);
  EXPECT_NEAR(at(r, "q", 3.0), -2.75, kRel * 2.75);
  const auto& t = r.history.values("t");
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < 1.0) continue;
    const double eps = r.history.values("gamma")[i];
    EXPECT_NEAR(r.history.values("q")[i], 2.75 - 2.0 * backbone((0.03 - eps) / 2.0), kRel * 3.0)
        << "t = " << t[i];
  }
}

TEST(ExactIwan, MasingLoopEnergies) {
  // W = Σ 4 k_i ε_yi (ε_a − ε_yi)_+ ; the loop at 0.05 slides on the failure surface.
  const double amplitude[] = {0.005, 0.015, 0.03, 0.05};
  const double energy[] = {0.0, 0.02, 0.12, 0.32};
  for (int i = 0; i < 4; ++i) {
    const Response r = simulate_exact(iwan_model(), strain_cycles(amplitude[i], 4), exact(0));
    ASSERT_TRUE(r.complete()) << r.message;
    const auto& w = r.cycles.values("loop_dissipation");
    ASSERT_EQ(w.size(), 4u);
    for (int n = 1; n < 4; ++n)
      EXPECT_NEAR(w[n], energy[i], 1e-12 * 0.32)
          << "eps_a = " << amplitude[i] << " cycle " << n + 1;
    // The loop's dissipation is all plastic work; the backstress energy returns.
    const auto& residual = r.cycles.values("energy_residual");
    for (double e : residual) EXPECT_NEAR(e, 0.0, 1e-14);
  }
}

// --- Prager -----------------------------------------------------------------------------

TEST(ExactPrager, StrainDrivenYieldAndReyield) {
  // R = 200, H = 1e4, G = 2e5: E_t = G H / (G + H). ε = 1e-3 t up to t = 10, then back.
  const ModelParameters m = one_surface(200.0, 1e4, 0.0, 2e5);
  const Response r = simulate_exact(
      m, table_path(Control::strain, {0.0, 10.0, 20.0}, {0.0, 0.01, 0.0}, 1.0, 20), exact(100));
  ASSERT_TRUE(r.complete()) << r.message;
  const double et = 2e5 * 1e4 / (2e5 + 1e4);
  EXPECT_EQ(at(r, "gamma_p", 0.99), 0.0);
  EXPECT_NEAR(at(r, "gamma_p", 1.0), 0.0, 1e-18);  // yield exactly at ε = R/G = 1e-3
  EXPECT_NEAR(at(r, "q", 1.0), 200.0, kRel * 200.0);
  EXPECT_NEAR(at(r, "gamma_p", 1.01), et * 1e-5 / 1e4, kRel * et * 1e-9);
  EXPECT_NEAR(at(r, "q", 10.0), 285.7142857142857, kRel * 285.7);
  EXPECT_NEAR(at(r, "q", 10.0), 200.0 + et * 0.009, kRel * 285.7);
  // Reversal: elastic over 2R = 400, re-yield at ε = 0.01 − 400/G = 0.008 (t = 12).
  const double gp_peak = at(r, "gamma_p", 10.0);
  EXPECT_NEAR(at(r, "gamma_p", 11.99), gp_peak, 1e-17);
  EXPECT_NEAR(at(r, "gamma_p", 12.0), gp_peak, 1e-17);
  EXPECT_NEAR(at(r, "q", 12.0), 285.7142857142857 - 400.0, kRel * 285.7);
  EXPECT_NEAR(at(r, "gamma_p", 12.01), gp_peak - et * 1e-5 / 1e4, kRel * et * 1e-9);
  EXPECT_EQ(at(r, "active_surfaces", 11.0), 0.0);
  EXPECT_EQ(at(r, "active_surfaces", 13.0), 1.0);
  EXPECT_EQ(at(r, "flow_direction", 13.0), -1.0);
}

TEST(ExactPrager, StressCyclesCloseWithTheClosedFormLoop) {
  // Loop energy 4 k (σ_a − k) / H = 4·200·100/1e4 = 8, plastic strain range 2(σ_a − k)/H,
  // the same for the one-sided cycle [−200, 400] (Prager translates, no ratcheting).
  const ModelParameters m = one_surface(200.0, 1e4, 0.0, 2e5);
  for (auto [lo, hi] : {std::pair{-300.0, 300.0}, std::pair{-200.0, 400.0}}) {
    const Response r = simulate_exact(m, stress_cycles(lo, hi, 6), exact(4));
    ASSERT_TRUE(r.complete()) << r.message;
    const auto& w = r.cycles.values("loop_dissipation");
    const auto& dg = r.cycles.values("dgamma_dN");
    EXPECT_NEAR(at(r, "gamma_p", 0.5), (hi - 200.0) / 1e4, kRel * hi / 1e4);  // first loading
    for (std::size_t n = 1; n < w.size(); ++n) {
      EXPECT_NEAR(w[n], 8.0, kRel * 8.0) << lo << ".." << hi << " cycle " << n + 1;
      EXPECT_NEAR(dg[n], 0.0, 1e-16);
    }
    const double range = at(r, "gamma_p", 2.5) - at(r, "gamma_p", 3.0);
    EXPECT_NEAR(range, 2.0 * 100.0 / 1e4, kRel * 0.02);
  }
}

// --- Armstrong–Frederick ----------------------------------------------------------------

namespace {
constexpr double kAfRadius = 200.0, kAfModulus = 2e4, kAfRecall = 100.0, kAfShear = 2e5;
ModelParameters af_model() {
  return one_surface(kAfRadius, kAfModulus, kAfRecall, kAfShear);
}

/// ∮ x dγ^p of the steady AF cycle, by composite 8-point Gauss–Legendre quadrature of
/// dγ^p = dX / (C − ζ s X) along X = x − s R (independent of the integrator's closed forms).
double af_loop_quadrature(double q_min, double q_max) {
  const double gx[] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                       0.9602898564975363};
  const double gw[] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                       0.1012285362903763};
  auto leg = [&](double x0, double x1, int s) {
    // x from x0 to x1 while sliding in direction s: X = x − s R.
    double sum = 0.0;
    const int panels = 400;
    for (int p = 0; p < panels; ++p) {
      const double a = x0 + (x1 - x0) * p / panels, b = x0 + (x1 - x0) * (p + 1) / panels;
      const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
      for (int i = 0; i < 4; ++i)
        for (int sign : {-1, 1}) {
          const double x = mid + sign * gx[i] * half, X = x - s * kAfRadius;
          sum += gw[i] * half * x / (kAfModulus - kAfRecall * s * X);
        }
    }
    return sum;
  };
  return leg(q_min + 2.0 * kAfRadius, q_max, 1) + leg(q_max - 2.0 * kAfRadius, q_min, -1);
}
}  // namespace

TEST(ExactArmstrongFrederick, SteadyRatchetingRateAndLoop) {
  const double q_min = -150.0, q_max = 350.0;
  const Response r = simulate_exact(af_model(), stress_cycles(q_min, q_max, 10), exact(4));
  ASSERT_TRUE(r.complete()) << r.message;
  const double c = kAfModulus / kAfRecall, xa = q_min + kAfRadius, xb = q_max - kAfRadius;
  const double rate = std::log((c * c - xa * xa) / (c * c - xb * xb)) / kAfRecall;
  EXPECT_NEAR(rate, 0.0076214, 0.5e-7);
  const double loop = af_loop_quadrature(q_min, q_max);
  EXPECT_NEAR(loop, 3.740338, 0.5e-6);
  const auto& dg = r.cycles.values("dgamma_dN");
  const auto& w = r.cycles.values("loop_dissipation");
  double worst_rate = 0.0, worst_loop = 0.0;
  for (std::size_t n = 1; n < dg.size(); ++n) {
    worst_rate = std::max(worst_rate, rel_err(dg[n], rate));
    worst_loop = std::max(worst_loop, rel_err(w[n], loop));
  }
  // The rate is a difference of γ_N ~ 0.08 values: 1e-12 of γ relative to 0.0076.
  EXPECT_LT(worst_rate, 1e-11);
  EXPECT_LT(worst_loop, 1e-11);  // the quadrature is good to ~1e-14
  std::cout << "[ measured ] AF ratcheting rel. error " << worst_rate << ", loop rel. error "
            << worst_loop << "\n";
}

TEST(ExactArmstrongFrederick, StrainControlInvertsTheClosedForm) {
  // Virgin monotone loading: γ = q/G + (1/ζ) ln[1 / (1 − κ (q − R))] for q > R, κ = ζ/C.
  const Response r = simulate_exact(
      af_model(), table_path(Control::strain, {0.0, 1.0}, {0.0, 0.05}, 1.0, 1), exact(50));
  ASSERT_TRUE(r.complete()) << r.message;
  const double kappa = kAfRecall / kAfModulus;
  const auto& q = r.history.values("q");
  const auto& g = r.history.values("gamma");
  double worst = 0.0;
  for (std::size_t i = 1; i < q.size(); ++i) {
    const double gp = q[i] > kAfRadius ? -std::log1p(-kappa * (q[i] - kAfRadius)) / kAfRecall : 0;
    worst = std::max(worst, rel_err(q[i] / kAfShear + gp, g[i]));
  }
  EXPECT_LT(worst, kRel);
  EXPECT_GT(q.back(), 390.0);  // close to saturation at R + C/ζ = 400
  EXPECT_LT(q.back(), 400.0);
}

TEST(ExactArmstrongFrederick, StrainAndStressControlAgreeAtTheKnots) {
  // The state at a knot depends only on the extremes of x before it, so a strain-controlled
  // run through the γ a stress-controlled run produced at its knots lands on the same q.
  ModelParameters m = nested({50.0, 120.0, 200.0}, {3e4, 1.5e4, 8e3}, {40.0, 0.0, 15.0}, 1e5, 1e5);
  const LoadPath stress = stress_cycles(-120.0, 260.0, 6);
  const Response a = simulate_exact(m, stress, exact(2));
  ASSERT_TRUE(a.complete()) << a.message;
  std::vector<double> t, gamma;
  for (double knot : stress.q.times) {
    t.push_back(knot);
    gamma.push_back(at(a, "gamma", knot));
  }
  const Response b = simulate_exact(m, table_path(Control::strain, t, gamma, 1.0, 6), exact(2));
  ASSERT_TRUE(b.complete()) << b.message;
  double worst = 0.0;
  for (double knot : stress.q.times) {
    worst = std::max(worst, std::abs(at(b, "q", knot) - at(a, "q", knot)) / 260.0);
    EXPECT_NEAR(at(b, "plastic_work", knot), at(a, "plastic_work", knot),
                1e-10 * std::abs(at(a, "plastic_work", knot)) + 1e-12);
  }
  EXPECT_LT(worst, 1e-10);  // γ → q amplifies rounding by the ratio of the slopes
  std::cout << "[ measured ] strain vs stress control max |dq|/q = " << worst << "\n";
}

TEST(ExactArmstrongFrederick, SaturationIsACollapseWithFiniteTables) {
  for (double q_max : {400.0, 450.0}) {
    const Response r = simulate_exact(af_model(), stress_cycles(-150.0, q_max, 5), exact(20));
    EXPECT_EQ(r.status, RunStatus::collapse) << r.message;
    EXPECT_NE(r.message.find("collapse"), std::string::npos) << r.message;
    EXPECT_EQ(r.cycles_done, 0);
    expect_finite(r);
    EXPECT_LT(r.final_state.q, 400.0);
    EXPECT_GT(r.final_state.q, 399.0);
  }
}

// --- energy -----------------------------------------------------------------------------

TEST(ExactEnergy, PlasticWorkIsDissipationPlusStoredEnergyEveryCycle) {
  // Nested surfaces with mixed recall on the DEM path (stress form, p varying) and on a
  // two-sided cycle in the ratio form; Σ c_j α_j²/2 is recomputed from the backstresses.
  struct Case {
    ModelParameters model;
    LoadPath path;
  };
  ModelParameters ratio =
      nested({0.1, 0.2, 0.3, 0.5}, {60.0, 30.0, 10.0, 4.0}, {0.0, 20.0, 5.0, 1.0}, 1e4, 2e4);
  ratio.form = SurfaceForm::stress_ratio;
  std::vector<Case> cases = {
      {nested({50.0, 100.0, 150.0, 200.0}, {4e4, 2e4, 1e4, 5e3}, {0.0, 50.0, 100.0, 20.0}, 1e5,
              2e5),
       cyclic_biaxial_path(1000.0, 0.5, 1.0, 12)},
      {ratio, stress_cycles(-40.0, 70.0, 12, 100.0)},
  };
  for (const Case& c : cases) {
    const Response r = simulate_exact(c.model, c.path, exact(4));
    ASSERT_TRUE(r.complete()) << r.message;
    const Material material(c.model);
    const double scale = c.model.form == SurfaceForm::stress ? 1.0 : 100.0;
    auto psi = [&](double t) {
      double e = 0.0;
      for (int j = 0; j < c.model.size(); ++j) {
        const double a = at(r, "alpha_" + std::to_string(j + 1), t);
        e += 0.5 * material.compliance[j] * a * a;
      }
      return scale * e;
    };
    const auto& plastic = r.cycles.values("plastic_work");
    const auto& dissipation = r.cycles.values("dissipation");
    double worst = 0.0;
    for (std::size_t n = 0; n < plastic.size(); ++n) {
      const double stored = psi(n + 1.0) - psi(static_cast<double>(n));
      EXPECT_GT(dissipation[n], 0.0);
      worst = std::max(worst, std::abs(dissipation[n] - (plastic[n] - stored)) / plastic[n]);
    }
    EXPECT_LT(worst, 1e-11);
    EXPECT_NEAR(r.final_state.stored_energy, psi(12.0), 1e-12 * psi(12.0));
    std::cout << "[ measured ] energy balance max rel. residual " << worst << "\n";
  }
}

TEST(ExactEnergy, RatioFormAtConstantPressureIsTheScaledStressForm) {
  // η = q/p with radii m and moduli H ⇔ stress form with radii p m and moduli p H.
  const double p = 250.0;
  ModelParameters ratio = nested({0.1, 0.25, 0.4}, {80.0, 20.0, 5.0}, {0.0, 30.0, 2.0}, 3e4, 5e4);
  ratio.form = SurfaceForm::stress_ratio;
  ModelParameters stress = ratio;
  stress.form = SurfaceForm::stress;
  for (Surface& s : stress.surfaces) {
    s.radius *= p;
    s.modulus *= p;  // c_q = c_η / p, α_q = p α_η: ζ c α and c dα are unchanged
  }
  const Response a = simulate_exact(ratio, stress_cycles(-60.0, 90.0, 5, p), exact(8));
  const Response b = simulate_exact(stress, stress_cycles(-60.0, 90.0, 5, p), exact(8));
  ASSERT_TRUE(a.complete() && b.complete());
  for (const char* column : {"gamma", "plastic_work", "dissipation", "stored_energy"}) {
    const auto& x = a.history.values(column);
    const auto& y = b.history.values(column);
    for (std::size_t i = 0; i < x.size(); ++i)
      EXPECT_NEAR(x[i], y[i], 1e-11 * (std::abs(y[i]) + 1e-6)) << column << " row " << i;
  }
}

// --- extremes ---------------------------------------------------------------------------

TEST(ExactExtremes, ModuliSpanningTwelveDecades) {
  // 13 surfaces, H from 1e6 down to 1e-6; virgin monotone loading has the closed form
  // γ^p = Σ_j c_j (q − R_j)_+.
  std::vector<double> radii, moduli;
  for (int k = 0; k <= 12; ++k) {
    radii.push_back(1.0 + k);
    moduli.push_back(1e6 * std::pow(10.0, -k));
  }
  const ModelParameters m = nested(radii, moduli, {}, 1e8, 1e8);
  const std::vector<double> c = element_compliances(m);
  IntegrationOptions o = exact(27);
  o.collapse_strain = 1e9;  // the softest element alone makes γ^p ~ 1e6
  const Response r = simulate_exact(
      m, table_path(Control::stress, {0.0, 1.0, 2.0}, {0.0, 13.5, -13.5}, 1.0, 2), o);
  ASSERT_TRUE(r.complete()) << r.message;
  expect_finite(r);
  const auto& t = r.history.values("t");
  const auto& q = r.history.values("q");
  const auto& gp = r.history.values("gamma_p");
  for (std::size_t i = 0; i < t.size() && t[i] <= 1.0; ++i) {
    double expected = 0.0;
    for (int j = 0; j < 13; ++j) expected += c[j] * std::max(0.0, q[i] - radii[j]);
    EXPECT_NEAR(gp[i], expected, kRel * expected + 1e-300) << "q = " << q[i];
  }
  // Masing after the reversal over Δq = 27: twice the virgin plastic strain at q = 13.5.
  double half = 0.0;
  for (int j = 0; j < 13; ++j) half += c[j] * std::max(0.0, 13.5 - radii[j]);
  EXPECT_NEAR(at(r, "gamma_p", 1.0) - at(r, "gamma_p", 2.0), 2.0 * half, 1e-12 * half);
}

TEST(ExactExtremes, OneAndFiftySurfacesOnTheDemPath) {
  for (int n : {1, 50}) {
    std::vector<double> radii, moduli, recall;
    for (int k = 0; k < n; ++k) {
      radii.push_back(1e-5 * (k + 1));
      moduli.push_back(0.5 / (k + 1));
      recall.push_back(k % 3 == 0 ? 0.0 : 1e3);
    }
    const ModelParameters m = nested(radii, moduli, recall, 0.5, 1.0);
    const Response r = simulate_exact(m, cyclic_biaxial_path(6e-4, 0.2, 1000.0, 30), exact(16));
    ASSERT_TRUE(r.complete()) << r.message;
    expect_finite(r);
    ASSERT_EQ(r.cycles.rows(), 30u);
    const auto& residual = r.cycles.values("energy_residual");
    const auto& plastic = r.cycles.values("plastic_work");
    for (std::size_t k = 0; k < residual.size(); ++k)
      EXPECT_NEAR(residual[k], 0.0, 1e-11 * plastic[k]);
  }
}

TEST(ExactExtremes, LoadingExactlyToTheFailureSurface) {
  // Iwan model: failure surface at q = 3. Peaking exactly there is carried (finite strain),
  // just beyond it is incremental collapse.
  const ModelParameters m = iwan_model();
  const Response touch = simulate_exact(
      m, table_path(Control::stress, {0.0, 1.0, 2.0}, {0.0, 3.0, 0.0}, 1.0, 2), exact(10));
  ASSERT_TRUE(touch.complete()) << touch.message;
  expect_finite(touch);
  // Virgin loading to q = 3: γ = F⁻¹(3) is not unique (flat branch): the model gives the
  // strain at the kink, ε = 0.04.
  EXPECT_NEAR(at(touch, "gamma", 1.0), 0.04, kRel * 0.04);
  const Response beyond = simulate_exact(
      m, table_path(Control::stress, {0.0, 1.0, 2.0}, {0.0, 3.0 * (1 + 1e-9), 0.0}, 1.0, 2),
      exact(10));
  EXPECT_EQ(beyond.status, RunStatus::collapse);
  EXPECT_NE(beyond.message.find("failure surface"), std::string::npos) << beyond.message;
  expect_finite(beyond);
  EXPECT_NEAR(beyond.final_state.q, 3.0, 1e-12);
  // The DEM path peaking exactly on the failure surface, cycle after cycle.
  ModelParameters dem = nested({1e-5, 2e-5, 6e-5}, {1.0, 0.5, 0.0}, {}, 1.0, 1.0);
  const LoadPath path = cyclic_biaxial_path(6e-4, 0.2, 1.0, 5);  // q_max = 6e-5
  const Response r = simulate_exact(dem, path, exact(8));
  ASSERT_TRUE(r.complete()) << r.message;
  expect_finite(r);
}

TEST(ExactExtremes, TinyAmplitudeRespondsLinearly) {
  // Δσ = 1e-8 on the DEM path: q_max = 3e-12 ≪ R_1, elastic: the response is exactly
  // proportional to the amplitude.
  const ModelParameters m = nested({1e-6, 1e-5}, {1.0, 0.1}, {0.0, 10.0}, 0.7, 1.3);
  auto resilient = [&](double amplitude) {
    const Response r = simulate_exact(m, cyclic_biaxial_path(6e-4, amplitude, 1000.0, 3), exact(0));
    EXPECT_TRUE(r.complete()) << r.message;
    expect_finite(r);
    EXPECT_EQ(r.final_state.gamma_p, 0.0);
    return r.cycles.values("resilient_strain")[2];
  };
  const double a = resilient(1e-8), b = resilient(2e-8);
  EXPECT_NEAR(a, 6e-4 * 1e-8 / 2 / 0.7, 1e-12 * a);
  EXPECT_NEAR(b / a, 2.0, 1e-9);
}

TEST(ExactExtremes, CollapseStrainEndsTheRunAtTheCrossing) {
  // Prager with a soft modulus: γ reaches collapse_strain = 0.5 on the first loading.
  const ModelParameters m = one_surface(1.0, 10.0, 0.0, 1e3);
  const Response r = simulate_exact(m, stress_cycles(-10.0, 10.0, 3), exact(10));
  EXPECT_EQ(r.status, RunStatus::collapse);
  EXPECT_NE(r.message.find("collapse strain"), std::string::npos) << r.message;
  expect_finite(r);
  EXPECT_NEAR(r.final_state.gamma, 0.5, 1e-12);
}

// --- shakedown on the DEM path ----------------------------------------------------------

TEST(ExactShakedown, MrozOnTheDemPath) {
  // q cycles between 0 and P0Δσ/2 from the virgin state. Mróz (no recall) never ratchets:
  //   q_max ≤ R_1        no plastic strain at all;
  //   R_1 < q_max ≤ 2R_1  plastic strain in the first loading only (elastic shakedown);
  //   q_max > 2R_1       closed dissipative loops from cycle 2 on (plastic shakedown).
  const double p0 = 1.0, r1 = 0.01;
  const ModelParameters m = nested({r1, 0.03, 0.08}, {5.0, 1.0, 0.2}, {}, 50.0, 80.0);
  for (double q_max : {0.5 * r1, r1, 1.5 * r1, 2.0 * r1, 3.0 * r1, 9.0 * r1}) {
    const double amplitude = 2.0 * q_max / p0;
    const Response r = simulate_exact(m, cyclic_biaxial_path(p0, amplitude, 1.0, 6), exact(0));
    ASSERT_TRUE(r.complete()) << r.message;
    const auto& dg = r.cycles.values("dgamma_dN");
    const auto& w = r.cycles.values("loop_dissipation");
    const auto& dissipation = r.cycles.values("dissipation");
    if (q_max <= r1) {
      EXPECT_EQ(r.final_state.gamma_p, 0.0) << q_max;
      EXPECT_EQ(r.final_state.dissipation, 0.0) << q_max;
    } else {
      EXPECT_GT(dg[0], 0.0) << q_max;
    }
    for (std::size_t n = 1; n < dg.size(); ++n) {
      EXPECT_NEAR(dg[n], 0.0, 1e-15) << "q_max " << q_max << " cycle " << n + 1;
      if (q_max <= 2.0 * r1) {
        EXPECT_EQ(dissipation[n], 0.0) << q_max;
        EXPECT_NEAR(w[n], 0.0, 1e-15) << q_max;
      } else {
        EXPECT_GT(w[n], 0.0);
        EXPECT_NEAR(w[n], w[1], kRel * w[1]) << q_max;
      }
    }
  }
}

// --- scope and control ------------------------------------------------------------------

TEST(ExactScope, UnsupportedFeaturesAreNamed) {
  const LoadPath dem = cyclic_biaxial_path(1.0, 0.1, 1.0, 2);
  ModelParameters base = nested({0.01, 0.02}, {10.0, 1.0}, {}, 100.0, 100.0);
  std::string why;
  EXPECT_TRUE(exact_supports(base, dem, &why)) << why;
  // The terms the quadrature mode covers, on the DEM path.
  {
    ModelParameters m = base;
    m.elasticity.exponent = 0.5;
    m.dilatancy.rate = 0.1;
    EXPECT_TRUE(exact_supports(m, dem, &why)) << why;
    m.form = SurfaceForm::stress_ratio;
    EXPECT_TRUE(exact_supports(m, dem, &why)) << why;
    // And with them densification and recall fading (exact_densification.cpp).
    m.densification.hardening = 1.0;
    m.surfaces[0].recall = 1.0;
    m.recall_fading.strain = 0.1;
    EXPECT_TRUE(exact_supports(m, dem, &why)) << why;
  }
  struct Case {
    ModelParameters model;
    LoadPath path;
    std::string feature;
  };
  std::vector<Case> cases;
  {
    ModelParameters m = base;
    m.viscosity = 1.0;
    cases.push_back({m, dem, "viscosity"});
  }
  {
    ModelParameters m = base;
    m.elasticity.exponent = 0.5;
    cases.push_back({m, strain_cycles(0.01, 1), "strain-controlled shear"});
  }
  {
    ModelParameters m = base;
    m.dilatancy.rate = 0.1;
    LoadPath path = dem;
    path.p.base = -0.5;
    cases.push_back({m, path, "p = -0.5 <= 0"});
  }
  {
    ModelParameters m = base;
    m.form = SurfaceForm::stress_ratio;
    LoadPath path = dem;
    path.q = {Control::stress, Channel::Kind::table, 0, 0, 1, {0.0, 1.0, 2.0}, {0.0, 0.1, 0.0}};
    cases.push_back({m, path, "straight segment"});
  }
  {
    // Densification (with the dilatancy it needs) follows stress-controlled paths only.
    ModelParameters m = base;
    m.dilatancy.rate = 0.1;
    m.densification.hardening = 1.0;
    cases.push_back({m, strain_cycles(0.01, 1), "strain-controlled shear"});
  }
  {
    LoadPath path = dem;
    path.p.control = Control::strain;
    cases.push_back({base, path, "eps_v"});
  }
  for (const Case& c : cases) {
    EXPECT_FALSE(exact_supports(c.model, c.path, &why)) << c.feature;
    EXPECT_NE(why.find(c.feature), std::string::npos) << why;
    try {
      simulate_exact(c.model, c.path, exact(0));
      ADD_FAILURE() << "no Error for " << c.feature;
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(c.feature), std::string::npos) << what;
      EXPECT_NE(what.find("cvode-bdf"), std::string::npos) << what;
    }
  }
}

// --- the quadrature mode against CVODE --------------------------------------------------

// Where p(t) enters (pressure-dependent moduli, dilatancy, the stress-ratio form on the DEM
// path, where p = P0 + q varies), the exact integrator integrates the p-dependent parts by
// Gauss–Legendre quadrature between engagements (docs/plasticity.md §5). Against CVODE BDF at
// rtol 1e-10 and 1e-12: the difference must be at CVODE's own error — a few hundred rtol, so
// 1e-7 at rtol 1e-10 — and must shrink with CVODE's rtol (to 1e-9 at rtol 1e-12), which shows
// that what is left is CVODE's error, not the quadrature's. Per-cycle γ_N, ε_v,N, the loop
// dissipation, the dissipation and the plastic work of each cycle, relative to the largest
// of the run (the loop measures of early cycles can be small), strains at least against the
// cycle's elastic volumetric range.
TEST(ExactQuadrature, AgreesWithCvodeOnPressureDependentDilatantAndRatioPaths) {
  std::vector<double> radii, moduli, ratio_radii;
  for (int j = 1; j <= 10; ++j) {
    radii.push_back(0.02 * j);
    ratio_radii.push_back(0.015 * j);
    moduli.push_back(10.0 / j);
  }
  struct Case {
    std::string name;
    ModelParameters model;
  };
  std::vector<Case> cases;
  {
    ModelParameters m = nested(radii, moduli, std::vector<double>(10, 0.5), 10.0, 20.0);
    m.elasticity.exponent = 0.5;
    m.elasticity.reference_pressure = 1.0;
    cases.push_back({"pressure-dependent moduli", m});
  }
  {
    ModelParameters m = nested(radii, moduli, std::vector<double>(10, 0.5), 10.0, 20.0);
    m.dilatancy = {0.3, 0.15};  // η = q/p up to 0.2: compaction, then dilation above 0.15
    cases.push_back({"dilatancy", m});
  }
  {
    ModelParameters m = nested(ratio_radii, moduli, std::vector<double>(10, 0.5), 10.0, 20.0);
    m.form = SurfaceForm::stress_ratio;
    cases.push_back({"stress ratio", m});
  }
  {
    ModelParameters m = nested(ratio_radii, moduli, std::vector<double>(10, 0.5), 10.0, 20.0);
    m.form = SurfaceForm::stress_ratio;
    m.elasticity.exponent = 0.7;
    m.dilatancy = {0.3, 0.15};
    cases.push_back({"all three", m});
  }
  {
    // The ratio form at constant p with pressure-dependent moduli (the closed forms times p,
    // the elastic part by quadrature), on its own path below.
    ModelParameters m = nested(ratio_radii, moduli, std::vector<double>(10, 0.5), 10.0, 20.0);
    m.form = SurfaceForm::stress_ratio;
    m.elasticity.exponent = 0.5;
    m.elasticity.reference_pressure = 0.5;
    cases.push_back({"stress ratio at constant p", m});
  }
  const LoadPath dem_path = cyclic_biaxial_path(1.0, 0.5, 1.0, 10);
  LoadPath constant_p = dem_path;
  constant_p.p.range = 0.0;
  constant_p.p.base = 1.25;
  const std::vector<std::string> measures = {"gamma", "eps_v", "loop_dissipation", "dissipation",
                                             "plastic_work"};
  for (const Case& c : cases) {
    const LoadPath& path = c.name == "stress ratio at constant p" ? constant_p : dem_path;
    std::string why;
    ASSERT_TRUE(exact_supports(c.model, path, &why)) << c.name << ": " << why;
    const Response e = simulate_exact(c.model, path, exact(0));
    ASSERT_TRUE(e.complete()) << c.name << ": " << e.message;
    for (double rtol : {1e-10, 1e-12}) {
      IntegrationOptions o;
      o.integrator = Integrator::cvode_bdf;
      o.relative_tolerance = rtol;
      o.absolute_tolerance = rtol * 1e-4;
      o.samples_per_cycle = 0;
      const Response v = simulate_cvode(c.model, path, o);
      ASSERT_TRUE(v.complete()) << c.name << ": " << v.message;
      double worst = 0.0;
      for (const std::string& name : measures) {
        const auto& a = e.cycles.values(name);
        const auto& b = v.cycles.values(name);
        double scale = 0.0;
        for (double x : b) scale = std::max(scale, std::abs(x));
        // ε_v,N is 0 at the cycle ends without dilatancy (p is back at P0): strains are
        // compared against the elastic strain range of the cycle, Δp/K = 0.25/20, at least.
        if (name == "gamma" || name == "eps_v") scale = std::max(scale, 0.25 / 20.0);
        for (std::size_t n = 0; n < a.size(); ++n)
          worst = std::max(worst, std::abs(a[n] - b[n]) / scale);
      }
      std::cout << "  " << c.name << ", CVODE rtol " << rtol << ": largest relative difference "
                << worst << "\n";
      EXPECT_LT(worst, rtol == 1e-10 ? 1e-7 : 1e-9) << c.name << " at rtol " << rtol;
    }
    // The energy balance closes to the quadrature's rounding.
    for (double residual : e.cycles.values("energy_residual"))
      EXPECT_LT(std::abs(residual), 1e-12 * std::abs(e.cycles.values("plastic_work")[9])) << c.name;
  }
}

// Every combination of the p-dependent terms (stress / ratio form × moduli constant or
// ∝ p^0.6 × dilatancy off / on) on a table path whose p and q have knots at different times
// and whose q changes sign (η = 0 inside pieces: the kink of D), against CVODE BDF at rtol
// 1e-10: the difference is CVODE's error, a few hundred rtol (1e-7 of the run's scale).
TEST(ExactQuadrature, TablePathsEveryCombination) {
  LoadPath path;
  path.p = {Control::stress,
            Channel::Kind::table,
            0,
            0,
            1,
            {0.0, 0.3, 0.7, 1.0, 1.6, 2.0},
            {1.0, 1.3, 0.9, 1.1, 1.4, 1.0}};
  path.q = {Control::stress,           Channel::Kind::table,         0, 0, 1,
            {0.0, 0.5, 1.2, 1.5, 2.0}, {0.0, 0.22, -0.15, 0.05, 0.2}};
  path.period = 1.0;
  path.cycles = 2;
  int runs = 0;
  for (SurfaceForm form : {SurfaceForm::stress, SurfaceForm::stress_ratio})
    for (double exponent : {0.0, 0.6})
      for (double dilatancy : {0.0, 0.4}) {
        if (exponent == 0.0 && dilatancy == 0.0 && form == SurfaceForm::stress) continue;
        ModelParameters m =
            nested({0.03, 0.06, 0.1, 0.4}, {20.0, 8.0, 2.0, 0.0}, {1.0, 0.5, 0.2, 0.0}, 10.0, 20.0);
        m.form = form;
        m.elasticity.exponent = exponent;
        m.dilatancy = {dilatancy, 0.1};
        std::string why;
        ASSERT_TRUE(exact_supports(m, path, &why)) << why;
        const Response e = simulate_exact(m, path, exact(20));
        IntegrationOptions o;
        o.integrator = Integrator::cvode_bdf;
        o.relative_tolerance = 1e-10;
        o.absolute_tolerance = 1e-14;
        o.samples_per_cycle = 20;
        const Response v = simulate_cvode(m, path, o);
        ASSERT_TRUE(e.complete()) << e.message;
        ASSERT_TRUE(v.complete()) << v.message;
        for (const char* name :
             {"gamma", "eps_v", "plastic_work", "dissipation", "stored_energy"}) {
          const auto& a = e.history.values(name);
          const auto& b = v.history.values(name);
          ASSERT_EQ(a.size(), b.size());
          double scale = 1e-2;  // strains: at least the elastic strain range 0.2/20
          for (double x : b) scale = std::max(scale, std::abs(x));
          for (std::size_t i = 0; i < a.size(); ++i)
            EXPECT_LT(std::abs(a[i] - b[i]), 1e-7 * scale)
                << name << " at row " << i << ", form " << static_cast<int>(form) << ", exponent "
                << exponent << ", dilatancy " << dilatancy;
        }
        ++runs;
      }
  EXPECT_EQ(runs, 7);
}

TEST(ExactScope, InterruptStopsAtTheNextStopTime) {
  std::atomic<bool> stop{true};
  IntegrationOptions o = exact(10);
  o.interrupt = &stop;
  const Response r = simulate_exact(iwan_model(), strain_cycles(0.03, 5), o);
  EXPECT_EQ(r.status, RunStatus::interrupted);
  EXPECT_EQ(r.cycles_done, 0);
  EXPECT_EQ(r.history.rows(), 2u);  // t = 0 and the first sample
}

// The calibration workload (200 cycles, 10 surfaces, DEM path, no history): one closed-form
// update per half cycle (401 increments) and the engagements and reversals counted. Its run
// time is measured by bench_model_cycles (run/exact), not here.
TEST(ExactScope, StatisticsOfTheCalibrationWorkload) {
  std::vector<double> radii, moduli;
  for (int k = 0; k < 10; ++k) {
    radii.push_back(2e-6 * (k + 1));
    moduli.push_back(0.1 / (k + 1));
  }
  const ModelParameters m = nested(radii, moduli, {}, 0.5, 1.0);
  const LoadPath path = cyclic_biaxial_path(6e-4, 0.1, 1000.0, 200);
  const Response r = simulate_exact(m, path, exact(0));
  ASSERT_TRUE(r.complete()) << r.message;
  EXPECT_EQ(r.cycles.rows(), 200u);
  EXPECT_EQ(r.steps, 401);  // t = 0 and every half cycle
  // Events: the first loading to q_max = 3e-5 engages all ten (R_k = 2e-6 k ≤ 2e-5); each
  // later half cycle is one reversal and the engagement of the k with 2 R_k < 3e-5 (k ≤ 7):
  // 10 + 399 · (1 + 7) = 3202.
  EXPECT_EQ(r.events, 3202);
}
