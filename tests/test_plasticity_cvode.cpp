// simulate_cvode against closed forms (docs/physics.md §3) and against simulate_exact.
//
// Tolerances: the rate-independent runs use rtol = 1e-10 (atol 1e-14 on strains); the
// solution there is a quadrature of smooth functions between located events, so CVODE's
// global error stays within a few hundred rtol — the 1e-8 relative checks leave that
// margin. Looser bounds are explained where they are used.

#include <gtest/gtest.h>

#include <nvector/nvector_serial.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sundials/sundials_context.hpp>

#include <atomic>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "plasticity/detail/cvode_formulation.hpp"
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

// q cycles 0 → q_max → q_min → … : first rise over half a period, then full cycles
// q_min → q_max → q_min (so every cycle from the second on starts and ends at q_min).
sp::LoadPath one_sided_cycles(double q_max, double q_min, int cycles, double p = 1.0) {
  std::vector<double> t{0.0}, v{0.0};
  for (int n = 0; n < cycles; ++n) {
    t.push_back(n + 0.5);
    v.push_back(q_max);
    t.push_back(n + 1.0);
    v.push_back(q_min);
  }
  sp::LoadPath path;
  path.p = constant_stress(p);
  path.q = table(Control::stress, t, v);
  path.period = 1.0;
  path.cycles = cycles;
  return path;
}

// q: 0 → +a → −a → 0 each cycle (symmetric, every cycle starts and ends at q = 0 rising).
sp::LoadPath symmetric_cycles(double amplitude, int cycles) {
  std::vector<double> t{0.0}, v{0.0};
  for (int n = 0; n < cycles; ++n) {
    t.insert(t.end(), {n + 0.25, n + 0.75, n + 1.0});
    v.insert(v.end(), {amplitude, -amplitude, 0.0});
  }
  sp::LoadPath path;
  path.p = constant_stress(1.0);
  path.q = table(Control::stress, t, v);
  path.period = 1.0;
  path.cycles = cycles;
  return path;
}

sp::ModelParameters single_surface(double radius, double modulus, double recall, double shear) {
  sp::ModelParameters m;
  m.elasticity.bulk_modulus = shear;
  m.elasticity.shear_modulus = shear;
  m.surfaces = {{radius, modulus, recall}};
  return m;
}

// Ten surfaces R_j = 0.02 j, 1/H_j = j/10 (every element compliance 0.1), recall 0.5:
// saturation at R_j + 1/(ζ c) = R_j + 20, far above the DEM path's q_max = 0.25.
sp::ModelParameters ten_surfaces(double recall = 0.5) {
  sp::ModelParameters m;
  m.elasticity.bulk_modulus = 20.0;
  m.elasticity.shear_modulus = 10.0;
  for (int j = 1; j <= 10; ++j) m.surfaces.push_back({0.02 * j, 10.0 / j, recall});
  return m;
}

sp::IntegrationOptions tight(Integrator integrator, int samples = 0) {
  sp::IntegrationOptions o;
  o.integrator = integrator;
  o.relative_tolerance = 1e-12;
  o.absolute_tolerance = 1e-16;
  o.samples_per_cycle = samples;
  return o;
}

const std::vector<double>& col(const sp::Response& r, const std::string& name) {
  return r.cycles.values(name);
}

double rel(double a, double b) {
  return std::abs(a - b) / std::max(std::abs(b), 1e-300);
}

bool all_finite(const shakedown::Table& t) {
  for (const auto& c : t.columns())
    for (double v : c.values)
      if (std::isnan(v) && c.name != "resilient_modulus" && c.name != "Lambda") return false;
  return true;
}

class BothIntegrators : public ::testing::TestWithParam<Integrator> {};

// The Jacobian of f's right side at (t, y) by central differences, step h = 1e-6 max(|y_k|,
// 0.1): truncation O(h²) and rounding O(ε/h), both far below the 1e-6 of a row's scale the
// tests compare at. False if the right side fails at a perturbed state.
template <typename Formulation>
bool central_differences(Formulation& f, double t, double* y, int n,
                         std::vector<std::vector<double>>* numeric) {
  std::vector<double> plus(n), minus(n);
  numeric->assign(n, std::vector<double>(n, 0.0));
  for (int k = 0; k < n; ++k) {
    const double h = 1e-6 * std::max(std::abs(y[k]), 0.1);
    const double keep = y[k];
    y[k] = keep + h;
    const bool ok = f.rhs(t, y, plus.data()) == 0;
    y[k] = keep - h;
    const bool ok_minus = f.rhs(t, y, minus.data()) == 0;
    y[k] = keep;
    if (!ok || !ok_minus) return false;
    for (int i = 0; i < n; ++i) (*numeric)[i][k] = (plus[i] - minus[i]) / (2.0 * h);
  }
  return true;
}

}  // namespace

// Prager (linear kinematic), σ ∈ [−300, 300], R = 200, H = 1e4: loop energy
// 4 R (σ_a − R) / H = 8.0 every cycle after the first, no ratcheting, plastic strain range
// 2 (σ_a − R) / H = 0.02.
TEST_P(BothIntegrators, PragerSymmetricCycles) {
  const auto model = single_surface(200.0, 1e4, 0.0, 2e5);
  const auto path = symmetric_cycles(300.0, 4);
  const auto r = sp::simulate_cvode(model, path, tight(GetParam()));
  ASSERT_TRUE(r.complete()) << r.message;
  ASSERT_EQ(r.cycles_done, 4);
  for (int n = 1; n < 4; ++n) {
    EXPECT_LT(rel(col(r, "loop_dissipation")[n], 8.0), 1e-8) << "cycle " << n + 1;
    // γ_N repeats: |Δγ| against the plastic strain range 0.02 at 1e-8 relative.
    EXPECT_LT(std::abs(col(r, "dgamma_dN")[n]), 2e-10) << "cycle " << n + 1;
    EXPECT_LT(std::abs(col(r, "energy_residual")[n]), 1e-8 * 8.0);
  }
  // Stored energy with ψ = c α²/2: the backstress returns, so no change per closed cycle.
  EXPECT_LT(std::abs(col(r, "stored_energy_change")[3]), 1e-8 * 8.0);
}

// Armstrong–Frederick, R = 200, H = 2e4, ζ = 100, σ ∈ [−150, 350]: steady ratcheting
// (1/ζ) ln[(c² − X_a²)/(c² − X_b²)] = 0.0076214 per cycle, loop energy 3.740338 (c = 200,
// X_a = 50, X_b = 150); the cycle is periodic from the second on.
TEST_P(BothIntegrators, ArmstrongFrederickRatcheting) {
  const auto model = single_surface(200.0, 2e4, 100.0, 2e5);
  const auto path = one_sided_cycles(350.0, -150.0, 4);
  const auto r = sp::simulate_cvode(model, path, tight(GetParam()));
  ASSERT_TRUE(r.complete()) << r.message;
  const double ratchet = 0.01 * std::log((40000.0 - 2500.0) / (40000.0 - 22500.0));
  // Closed-form loop energy ∫_{Xa}^{Xb} [(X + k)/(C − ζX) − (X − k)/(C + ζX)] dX.
  const double C = 2e4, z = 100.0, k = 200.0, Xa = 50.0, Xb = 150.0;
  auto F = [&](double X) {
    return -X / z - (C / z + k) / z * std::log(C - z * X) - X / z +
           (C / z + k) / z * std::log(C + z * X);
  };
  const double loop = F(Xb) - F(Xa);
  EXPECT_NEAR(loop, 3.740338, 5e-7);  // the figure quoted above, to its 7 digits
  for (int n = 1; n < 4; ++n) {
    EXPECT_LT(rel(col(r, "dgamma_dN")[n], ratchet), 1e-8) << "cycle " << n + 1;
    EXPECT_LT(rel(col(r, "loop_dissipation")[n], loop), 1e-8) << "cycle " << n + 1;
  }
}

// Iwan system k = {100, 50, 25}, ε_y = {0.01, 0.02, 0.04} under strain control: backbone
// F(ε) = Σ k_i min(ε, ε_y,i) = 1.75, 2.5, 2.75, 3.0 at ε = 0.01 … 0.04, perfectly plastic
// at 3.0 beyond (failure surface under strain control), then Masing on reversal:
// σ = σ_r − 2 F((ε_r − ε)/2).
TEST_P(BothIntegrators, IwanStrainControlledBackboneAndMasing) {
  const auto model = sp::mroz_from_iwan({100.0, 50.0, 25.0}, {0.01, 0.02, 0.04});
  sp::LoadPath path;
  path.p = constant_stress(1.0);
  // γ: 0 → 0.05 over t ∈ [0, 1], then back to −0.05 at t = 3.
  path.q = table(Control::strain, {0.0, 1.0, 3.0}, {0.0, 0.05, -0.05});
  path.period = 3.0;
  path.cycles = 1;
  const auto r = sp::simulate_cvode(model, path, tight(GetParam(), 60));
  ASSERT_TRUE(r.complete()) << r.message;
  const auto& t = r.history.values("t");
  const auto& gamma = r.history.values("gamma");
  const auto& q = r.history.values("q");
  auto F = [](double e) {
    return 100 * std::min(e, 0.01) + 50 * std::min(e, 0.02) + 25 * std::min(e, 0.04);
  };
  int checked = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double expected = t[i] <= 1.0 ? F(gamma[i]) : 3.0 - 2.0 * F((0.05 - gamma[i]) / 2.0);
    EXPECT_NEAR(q[i], expected, 1e-8 * 3.0) << "t = " << t[i] << ", γ = " << gamma[i];
    ++checked;
  }
  EXPECT_EQ(checked, 61);
  // The named backbone points (samples every 0.05 in t = 0.0025 in γ).
  EXPECT_NEAR(q[4], 1.75, 3e-8);
  EXPECT_NEAR(q[8], 2.5, 3e-8);
  EXPECT_NEAR(q[12], 2.75, 3e-8);
  EXPECT_NEAR(q[16], 3.0, 3e-8);
  EXPECT_NEAR(q[20], 3.0, 3e-8);  // on the failure surface
}

// Ten surfaces with recall on the DEM path: γ_N and the loop dissipation of every cycle
// against the exact event-driven integrator.
TEST_P(BothIntegrators, TenSurfacesDemPathMatchesExact) {
  const auto model = ten_surfaces();
  const auto path = sp::cyclic_biaxial_path(1.0, 0.5, 1.0, 10);
  const auto r = sp::simulate_cvode(model, path, tight(GetParam()));
  auto xo = tight(Integrator::exact);
  const auto e = sp::simulate_exact(model, path, xo);
  ASSERT_TRUE(r.complete()) << r.message;
  ASSERT_TRUE(e.complete()) << e.message;
  ASSERT_EQ(r.cycles_done, 10);
  for (int n = 0; n < 10; ++n) {
    EXPECT_LT(rel(col(r, "gamma")[n], col(e, "gamma")[n]), 1e-8) << "cycle " << n + 1;
    EXPECT_LT(rel(col(r, "loop_dissipation")[n], col(e, "loop_dissipation")[n]), 1e-8)
        << "cycle " << n + 1;
  }
  // The run ratchets (recall): the last rate is well above the integration error.
  EXPECT_GT(col(r, "dgamma_dN")[9], 1e-5);
}

// In a periodic steady cycle the backstresses return to where they were, so the stored
// energy does not change and the dissipation (integrated from its own rate) equals the
// loop area ∮ q dγ (integrated from q γ̇; the elastic part of a closed stress cycle is 0 at
// constant moduli). Stress form with recall (ratcheting, but α periodic) and the
// stress-ratio form on the DEM path, where p varies with q: ψ = p Σ c α²/2 must be a
// state function for this to hold.
TEST_P(BothIntegrators, SteadyCycleDissipationIsTheLoopArea) {
  sp::ModelParameters ratio;
  ratio.form = sp::SurfaceForm::stress_ratio;
  ratio.elasticity.shear_modulus = ratio.elasticity.bulk_modulus = 100.0;
  ratio.surfaces = {{0.05, 20.0, 0.0}, {0.2, 5.0, 0.0}, {0.5, 0.0, 0.0}};
  const auto path = sp::cyclic_biaxial_path(1.0, 0.8, 1.0, 4);
  for (const sp::ModelParameters& model : {ten_surfaces(), ratio}) {
    const auto r = sp::simulate_cvode(model, path, tight(GetParam()));
    ASSERT_TRUE(r.complete()) << r.message;
    for (int n = 1; n < 4; ++n) {
      const double loop = col(r, "loop_dissipation")[n];
      ASSERT_GT(loop, 0.0);
      EXPECT_LT(std::abs(col(r, "stored_energy_change")[n]), 1e-8 * loop) << "cycle " << n + 1;
      EXPECT_LT(rel(col(r, "dissipation")[n], loop), 1e-8) << "cycle " << n + 1;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Cvode, BothIntegrators,
                         ::testing::Values(Integrator::cvode_bdf, Integrator::cvode_adams),
                         [](const auto& info) {
                           return info.param == Integrator::cvode_bdf ? std::string("bdf")
                                                                      : std::string("adams");
                         });

// Viscoplastic (Perzyna) → rate independent as η_v → 0. While the stress point moves, the
// overstress is η_v γ̇_j, so γ lags the rate-independent answer at first order in η_v
// (measured at the quarter cycle, mid-loading). At the cycle end the lag has relaxed:
// the cosine path reverses with ẋ → 0, the remaining error is second order (measured
// too, so that both claims are tested).
TEST(CvodeViscoplastic, ConvergesToRateIndependent) {
  sp::ModelParameters model;
  model.elasticity.bulk_modulus = 20.0;
  model.elasticity.shear_modulus = 10.0;
  model.surfaces = {{0.05, 5.0, 1.0}, {0.10, 2.0, 1.0}, {0.15, 1.0, 0.0}};
  const auto path = sp::cyclic_biaxial_path(1.0, 0.5, 1.0, 3);
  const auto reference = sp::simulate_exact(model, path, tight(Integrator::exact, 4));
  ASSERT_TRUE(reference.complete());
  // history rows: t = 0, 0.25, 0.5, …; row 9 is t = 2.25 (third cycle, mid-rise).
  const double mid_ref = reference.history.values("gamma")[9];
  const double end_ref = col(reference, "gamma")[2];
  std::vector<double> etas, mid_errors, end_errors;
  for (double eta : {1e-2, 1e-3, 1e-4, 1e-5, 1e-6}) {
    auto vp = model;
    vp.viscosity = eta;
    auto o = tight(Integrator::cvode_bdf, 4);
    o.relative_tolerance = 1e-11;
    o.absolute_tolerance = 1e-15;
    const auto r = sp::simulate_cvode(vp, path, o);
    ASSERT_TRUE(r.complete()) << "η_v = " << eta << ": " << r.message;
    ASSERT_NEAR(r.history.values("t")[9], 2.25, 1e-12);
    etas.push_back(eta);
    mid_errors.push_back(std::abs(r.history.values("gamma")[9] - mid_ref));
    end_errors.push_back(std::abs(col(r, "gamma")[2] - end_ref));
    std::cout << "  η_v = " << eta << ": |Δγ(t = 2.25)| = " << mid_errors.back()
              << ", |Δγ_3| = " << end_errors.back() << "  (steps " << r.steps << ", events "
              << r.events << ", " << r.wall_seconds * 1e3 << " ms)\n";
  }
  auto order = [&](const std::vector<double>& e, std::size_t i) {
    return std::log(e[i - 1] / e[i]) / std::log(etas[i - 1] / etas[i]);
  };
  // Mid-loading: first order over four decades (error 1e-3 … 1e-7, far above the
  // integration error ~1e-11). Band ±0.1: the O(η²) term shifts the largest-η pair only.
  for (std::size_t i = 1; i < etas.size(); ++i) {
    std::cout << "  order (mid-loading) " << etas[i - 1] << " → " << etas[i] << ": "
              << order(mid_errors, i) << "\n";
    EXPECT_NEAR(order(mid_errors, i), 1.0, 0.1)
        << "between η_v = " << etas[i - 1] << " and " << etas[i];
  }
  // Cycle end: second order while the error is above the integration floor (first 3 decades).
  for (std::size_t i = 1; i < 3; ++i) {
    std::cout << "  order (cycle end) " << etas[i - 1] << " → " << etas[i] << ": "
              << order(end_errors, i) << "\n";
    EXPECT_NEAR(order(end_errors, i), 2.0, 0.3);
  }
  // Four decades of η_v, four decades of error.
  EXPECT_LT(mid_errors.back(), 2e-4 * mid_errors.front());
}

// The analytic Jacobian of the viscoplastic formulation (what BDF's Newton iteration uses)
// against central differences of its own rate function, column by column, in a state where
// two elements are overstressed (one with recall), one is inside its surface and the failure
// surface is not reached; ratio form with pressure-dependent moduli, dilatancy, recall fading
// and densification (docs/plasticity.md §2, §3), so every term of the Jacobian is non-zero
// somewhere. Both channels strain-controlled (p and q are
// states) and both stress-controlled (the γ and ε_v rows carry G(p)'s derivative). The rows
// of the five energy integrals are left at zero by design (they feed nothing back) and are
// not compared. Differences with h = 1e-6 of the component's scale: truncation ~h² = 1e-12,
// rounding ~ε/h ≈ 2e-10 of the row's largest entry; a wrong or missing term is of the order
// of the entry itself, so 1e-6 of the row's largest entry separates the two.
TEST(CvodeViscoplastic, AnalyticJacobianMatchesDifferences) {
  sp::ModelParameters m;
  m.form = sp::SurfaceForm::stress_ratio;
  m.elasticity = {20.0, 10.0, 1.0, 0.5};
  m.surfaces = {{0.05, 50.0, 2.0}, {0.1, 20.0, 1.0}, {0.2, 5.0, 0.5}, {0.6, 0.0, 0.0}};
  m.dilatancy = {0.3, 0.5};
  m.viscosity = 1e-3;
  m.recall_fading = {0.05, 0.2};    // κ: one more state, in the α rows
  m.densification.hardening = 3.0;  // ε_c: one more state, in every flow row
  sp::validate(m);
  sundials::Context ctx;
  for (Control control : {Control::strain, Control::stress}) {
    sp::LoadPath path;
    const std::vector<double> p_values =
        control == Control::strain ? std::vector<double>{0.0, 0.01} : std::vector<double>{1.0, 1.2};
    const std::vector<double> q_values =
        control == Control::strain ? std::vector<double>{0.0, 0.02} : std::vector<double>{0.0, 0.5};
    path.p = table(control, {0.0, 1.0}, p_values);
    path.q = table(control, {0.0, 1.0}, q_values);
    sp::IntegrationOptions o = tight(Integrator::cvode_bdf);
    sp::cvode::Viscoplastic f(m, path, o);
    const int n = f.size();
    N_Vector yv = N_VNew_Serial(n, ctx);
    double* y = N_VGetArrayPointer(yv);
    for (int i = 0; i < n; ++i) y[i] = 1e-3 * (i + 1);  // cumulative slots: any values
    const double t = 0.4;
    // The stress point: p = 1, q = 0.3 (x = 0.3) when they are states; the path gives
    // p = 1.08, q = 0.2 (x = 0.185) otherwise. Centres: |x − α_1| > R_1, |x − α_2| > R_2,
    // |x − α_3| < R_3, failure element at 0.
    const int ip = sp::cvode::kFixedSlots, iq = ip + 1;
    double x = 0.0;
    if (control == Control::strain) {
      y[ip] = 1.0;
      y[iq] = 0.3;
      x = 0.3;
    } else {
      x = path.q.value(t) / path.p.value(t);
    }
    const double alpha[] = {x - 0.1, x + 0.16, x - 0.05, 0.0};
    for (int j = 0; j < 4; ++j) y[f.backstress_slot(j)] = alpha[j];
    SUNMatrix J = SUNDenseMatrix(n, n, ctx);
    f.analytic_jacobian(t, y, J);
    std::vector<std::vector<double>> numeric;
    ASSERT_TRUE(central_differences(f, t, y, n, &numeric));
    int compared = 0;
    for (int i = 0; i < n; ++i) {
      if (i >= sp::cvode::kWorkDev && i <= sp::cvode::kStored) continue;
      double row_scale = 0.0;
      for (int k = 0; k < n; ++k) row_scale = std::max(row_scale, std::abs(numeric[i][k]));
      for (int k = 0; k < n; ++k) {
        EXPECT_NEAR(SM_ELEMENT_D(J, i, k), numeric[i][k], 1e-6 * row_scale + 1e-300)
            << (control == Control::strain ? "strain" : "stress") << " control, row " << i
            << ", column " << k;
        if (numeric[i][k] != 0.0) ++compared;
      }
    }
    // Non-zero entries compared: the backstress columns (and p, q under strain control).
    EXPECT_GE(compared, 10);
    SUNMatDestroy(J);
    N_VDestroy(yv);
  }
}

// The same check with a threshold on the recall and its memory (docs/plasticity.md §7): the
// threshold states are in the α rows (dα̇/da beyond the threshold) and have rows of their own
// while they grow. Element 1 is beyond its threshold and moving outward (its threshold
// grows), element 2 inside it (dead zone: no recall term), element 3 beyond it but moving
// inward (no growth); thresholds below their caps. Stress ratio form, fading and
// densification on as above, so that every column of the threshold rows is exercised.
TEST(CvodeViscoplastic, AnalyticJacobianMatchesDifferencesWithAThresholdAndMemory) {
  sp::ModelParameters m;
  m.form = sp::SurfaceForm::stress_ratio;
  m.elasticity = {20.0, 10.0, 1.0, 0.5};
  m.surfaces = {{0.05, 50.0, 2.0}, {0.1, 20.0, 1.0}, {0.2, 5.0, 0.5}, {0.6, 0.0, 0.0}};
  m.dilatancy = {0.3, 0.5};
  m.viscosity = 1e-3;
  m.recall_fading = {0.05, 0.2};
  m.densification.hardening = 3.0;
  m.recall_threshold = {0.4, 0.5, 0.2};  // caps a_j = 0.4 (0.6 − R_j): 0.22, 0.2, 0.16
  sp::validate(m);
  sundials::Context ctx;
  for (Control control : {Control::strain, Control::stress}) {
    sp::LoadPath path;
    const std::vector<double> p_values =
        control == Control::strain ? std::vector<double>{0.0, 0.01} : std::vector<double>{1.0, 1.2};
    const std::vector<double> q_values =
        control == Control::strain ? std::vector<double>{0.0, 0.02} : std::vector<double>{0.0, 0.5};
    path.p = table(control, {0.0, 1.0}, p_values);
    path.q = table(control, {0.0, 1.0}, q_values);
    sp::IntegrationOptions o = tight(Integrator::cvode_bdf);
    sp::cvode::Viscoplastic f(m, path, o);
    const int n = f.size();
    N_Vector yv = N_VNew_Serial(n, ctx);
    double* y = N_VGetArrayPointer(yv);
    for (int i = 0; i < n; ++i) y[i] = 1e-3 * (i + 1);
    const double t = 0.4;
    const int ip = sp::cvode::kFixedSlots, iq = ip + 1;
    double x = 0.0;
    if (control == Control::strain) {
      y[ip] = 1.0;
      y[iq] = 0.3;
      x = 0.3;
    } else {
      x = path.q.value(t) / path.p.value(t);
    }
    // α_1 = 0.15 below x − R_1: overstressed upward, beyond its threshold 0.1 (growing);
    // α_2 = 0.05 inside its threshold 0.15 and overstressed (x − α_2 > R_2 when x ≥ 0.16...
    // a small x gives |x − α_2| ≤ R_2: then it is elastic, still no recall term);
    // α_3 = −0.18 beyond its threshold 0.1 and pulled back towards x (moving inward).
    const double alpha[] = {std::min(0.15, x - 0.06), 0.05, -0.18, 0.0};
    const double threshold[] = {0.1, 0.15, 0.1, 0.0};
    for (int j = 0; j < 4; ++j) {
      y[f.backstress_slot(j)] = alpha[j];
      y[f.threshold_slot(j)] = threshold[j];
    }
    SUNMatrix J = SUNDenseMatrix(n, n, ctx);
    f.analytic_jacobian(t, y, J);
    std::vector<std::vector<double>> numeric;
    ASSERT_TRUE(central_differences(f, t, y, n, &numeric));
    int threshold_entries = 0;
    for (int i = 0; i < n; ++i) {
      if (i >= sp::cvode::kWorkDev && i <= sp::cvode::kStored) continue;
      double row_scale = 0.0;
      for (int k = 0; k < n; ++k) row_scale = std::max(row_scale, std::abs(numeric[i][k]));
      for (int k = 0; k < n; ++k) {
        EXPECT_NEAR(SM_ELEMENT_D(J, i, k), numeric[i][k], 1e-6 * row_scale + 1e-300)
            << (control == Control::strain ? "strain" : "stress") << " control, row " << i
            << ", column " << k;
        if (numeric[i][k] != 0.0 && (i >= f.threshold_slot(0) || k >= f.threshold_slot(0)))
          ++threshold_entries;
      }
    }
    // Element 1's threshold row and the dα_1/da_1 entry, at least.
    EXPECT_GE(threshold_entries, 3);
    SUNMatDestroy(J);
    N_VDestroy(yv);
  }
}

// The calibration workload: 200 cycles of the DEM path, ten surfaces with recall, cycles
// table only (its cost is measured by bench_model_cycles); asserts the accuracy of the
// long run against the exact integrator: the cumulative strains and energies are
// integrated as increments per segment, so the error stays at a few tens of rtol over
// 2700 events instead of growing with them.
TEST(CvodeAccuracy, TwoHundredCyclesTenSurfaces) {
  const auto model = ten_surfaces();
  const auto path = sp::cyclic_biaxial_path(1.0, 0.5, 1.0, 200);
  const auto exact = sp::simulate_exact(model, path, tight(Integrator::exact));
  ASSERT_TRUE(exact.complete()) << exact.message;
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams})
    for (double rtol : {1e-6, 1e-8}) {
      sp::IntegrationOptions o;
      o.integrator = integrator;
      o.relative_tolerance = rtol;
      o.absolute_tolerance = 1e-12;
      o.samples_per_cycle = 0;
      const auto r = sp::simulate_cvode(model, path, o);
      ASSERT_TRUE(r.complete()) << r.message;
      const double err = rel(col(r, "gamma")[199], col(exact, "gamma")[199]);
      const double err_loop =
          rel(col(r, "loop_dissipation")[199], col(exact, "loop_dissipation")[199]);
      std::cout << "  " << sp::to_string(integrator) << " rtol " << rtol << ": steps " << r.steps
                << ", rhs " << r.rhs_evaluations << ", events " << r.events << ", rel. error γ_200 "
                << err << ", loop_200 " << err_loop << "\n";
      EXPECT_LT(err, 100 * rtol);
      EXPECT_LT(err_loop, 100 * rtol);
      EXPECT_GT(r.events, 200 * 2);  // every half cycle engages surfaces
    }
}

// plastic work = dissipation + stored-energy change, per cycle, with recall and
// dilatancy on (compaction: |η| ≤ 0.2 < M_d). The identity holds pointwise for the rates
// (model.hpp), so the per-cycle residual is integration error only: 1e-9 of the plastic
// work at rtol 1e-12. Both forms; the stored energy is not zero (recall moves α).
TEST(CvodeEnergy, PlasticWorkIsDissipationPlusStored) {
  for (auto form : {sp::SurfaceForm::stress, sp::SurfaceForm::stress_ratio}) {
    auto model = ten_surfaces();
    model.form = form;
    model.dilatancy = {0.2, 0.8};
    const auto path = sp::cyclic_biaxial_path(1.0, 0.5, 1.0, 5);
    const auto r = sp::simulate_cvode(model, path, tight(Integrator::cvode_bdf));
    ASSERT_TRUE(r.complete()) << r.message;
    for (int n = 0; n < 5; ++n) {
      const double w = col(r, "plastic_work")[n];
      EXPECT_GT(w, 1e-4);
      EXPECT_GT(col(r, "dissipation")[n], 0.0);
      EXPECT_LT(std::abs(col(r, "energy_residual")[n]), 1e-9 * w) << "cycle " << n + 1;
    }
    EXPECT_GT(col(r, "deps_v_dN")[4], 0.0);  // compacting
    // From the virgin state the backstresses move away from 0 and store energy; in the
    // steady cycles they return, so Δψ ≈ 0 there and the dissipation carries the balance.
    EXPECT_GT(col(r, "stored_energy_change")[0], 1e-2 * col(r, "plastic_work")[0]);
  }
}

// K, G ∝ (p/p_ref)^½ on the DEM path with a surface too large to yield: p = 1 + q,
// ε_v = ∫ dp/K(p) = (2/K0)(√p − 1), γ = ∫ dq/G(p) = (2/G0)(√(1 + q) − 1) (p_ref = 1).
TEST(CvodePressure, PressureDependentElasticityClosedForm) {
  for (auto form : {sp::SurfaceForm::stress, sp::SurfaceForm::stress_ratio}) {
    sp::ModelParameters model;
    model.form = form;
    model.elasticity = {50.0, 20.0, 1.0, 0.5};
    model.surfaces = {{0.9, 1.0, 0.0}};  // q ≤ 0.5, η ≤ 1/3: never reached
    const auto path = sp::cyclic_biaxial_path(1.0, 1.0, 1.0, 2);  // q ∈ [0, 0.5]
    const auto r = sp::simulate_cvode(model, path, tight(Integrator::cvode_bdf, 16));
    ASSERT_TRUE(r.complete()) << r.message;
    const auto& p = r.history.values("p");
    const auto& q = r.history.values("q");
    const auto& ev = r.history.values("eps_v");
    const auto& g = r.history.values("gamma");
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double ev_exact = 2.0 / 50.0 * (std::sqrt(p[i]) - 1.0);
      const double g_exact = 2.0 / 20.0 * (std::sqrt(1.0 + q[i]) - 1.0);
      EXPECT_NEAR(ev[i], ev_exact, 1e-9 * 0.01) << "row " << i;
      EXPECT_NEAR(g[i], g_exact, 1e-9 * 0.01) << "row " << i;
    }
    EXPECT_NEAR(q[8], 0.5, 1e-12);  // the half cycle was sampled: the test saw the peak
  }
}

// A p-only path (q = 0) with K ∝ (p/p_ref)^n, n = 0.3, p_ref = 2: p from 1 to 5 and back.
TEST(CvodePressure, PressureOnlyPath) {
  sp::ModelParameters model;
  model.elasticity = {80.0, 30.0, 2.0, 0.3};
  model.surfaces = {{0.1, 1.0, 0.0}};
  sp::LoadPath path;
  path.p = {Control::stress, sp::Channel::Kind::cosine, 1.0, 4.0, 1.0, {}, {}};
  path.q = constant_stress(0.0);
  path.period = 1.0;
  path.cycles = 1;
  const auto r = sp::simulate_cvode(model, path, tight(Integrator::cvode_bdf, 20));
  ASSERT_TRUE(r.complete()) << r.message;
  const auto& p = r.history.values("p");
  const auto& ev = r.history.values("eps_v");
  const double n = 0.3, pr = 2.0, K0 = 80.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double exact = std::pow(pr, n) / (K0 * (1 - n)) * (std::pow(p[i], 1 - n) - 1.0);
    EXPECT_NEAR(ev[i], exact, 1e-10 * 0.05) << "p = " << p[i];
  }
  EXPECT_NEAR(p[10], 5.0, 1e-12);
  EXPECT_EQ(r.history.values("gamma_p")[20], 0.0);
}

// Stress-ratio form at constant p equals the stress form with radii × p and moduli × p
// (recall and dilatancy unchanged: both act on γ^p and η), here with p = 2.
TEST(CvodeForms, StressRatioAtConstantPEqualsScaledStressForm) {
  const double p = 2.0;
  auto ratio = ten_surfaces();
  ratio.form = sp::SurfaceForm::stress_ratio;
  ratio.dilatancy = {0.2, 0.8};
  auto stress = ratio;
  stress.form = sp::SurfaceForm::stress;
  for (auto& s : stress.surfaces) {
    s.radius *= p;
    s.modulus *= p;
  }
  const auto path = one_sided_cycles(0.5, -0.1, 4, p);  // η ∈ [−0.05, 0.25]
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    const auto a = sp::simulate_cvode(ratio, path, tight(integrator));
    const auto b = sp::simulate_cvode(stress, path, tight(integrator));
    ASSERT_TRUE(a.complete() && b.complete()) << a.message << " / " << b.message;
    for (const char* name : {"gamma", "eps_v", "loop_dissipation", "dissipation",
                             "stored_energy_change", "plastic_work"})
      for (int n = 0; n < 4; ++n)
        EXPECT_LT(rel(col(a, name)[n], col(b, name)[n]), 1e-8) << name << " cycle " << n + 1;
    for (int j = 0; j < 10; ++j)
      EXPECT_NEAR(a.final_state.backstress[j] * p, b.final_state.backstress[j], 1e-9);
  }
}

// Dilatancy at constant p = 1, Prager (R = 0.1, H = 2), ζ = 0, d0 = 0.3, M_d = 0.5:
// q 0 → 0.4: ε_v^p = (d0/H)[(0.4 − 0.1) − (0.4² − 0.1²)/(2 M_d)] = 0.0225;
// q 0.4 → −0.4 (plastic below 0.2): (d0/H)[0.6 − (0.4² + 0.2²)/(2 M_d)] = 0.06 more.
TEST(CvodeDilatancy, ConstantPressureClosedForm) {
  sp::ModelParameters model;
  model.elasticity = {100.0, 100.0, 1.0, 0.0};
  model.surfaces = {{0.1, 2.0, 0.0}};
  model.dilatancy = {0.3, 0.5};
  sp::LoadPath path;
  path.p = constant_stress(1.0);
  path.q = table(Control::stress, {0.0, 1.0, 3.0}, {0.0, 0.4, -0.4});
  path.period = 3.0;
  path.cycles = 1;
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    const auto r = sp::simulate_cvode(model, path, tight(integrator, 3));
    ASSERT_TRUE(r.complete()) << r.message;
    const auto& evp = r.history.values("eps_v_p");
    const auto& ev = r.history.values("eps_v");
    EXPECT_LT(rel(evp[1], 0.0225), 1e-9);
    EXPECT_LT(rel(evp[3], 0.0825), 1e-9);
    EXPECT_LT(rel(ev[3], 0.0825), 1e-9);  // p constant: no elastic volume change
    EXPECT_LT(rel(r.history.values("gamma_p")[3], 0.15 - 0.3), 1e-9);
  }
}

// ---- extremes: finite results or a clear status, never NaN ---------------------------------

bool clear_outcome(const sp::Response& r) {
  if (!all_finite(r.cycles) || !all_finite(r.history)) return false;
  if (!std::isfinite(r.final_state.gamma) || !std::isfinite(r.final_state.q)) return false;
  if (r.complete()) return true;
  return r.message.find("t = ") != std::string::npos;
}

// Moduli over twelve decades (G = 1e6, H = 1e6 … 1e-6). With q_max = 0.1 only the three
// stiffest surfaces yield: compare with the exact integrator. With q_max = 0.25 the soft
// surfaces engage and the strain passes collapse_strain: a collapse, with its time.
TEST(CvodeExtremes, ModuliOverTwelveDecades) {
  sp::ModelParameters model;
  model.elasticity = {1e6, 1e6, 1.0, 0.0};
  for (int j = 0; j <= 6; ++j)
    model.surfaces.push_back({0.03 * (j + 1), std::pow(10.0, 6 - 2 * j), 0.0});
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    const auto small = sp::cyclic_biaxial_path(1.0, 0.2, 1.0, 3);
    const auto r = sp::simulate_cvode(model, small, tight(integrator));
    const auto e = sp::simulate_exact(model, small, tight(Integrator::exact));
    ASSERT_TRUE(r.complete()) << r.message;
    for (int n = 0; n < 3; ++n)
      EXPECT_LT(rel(col(r, "gamma")[n], col(e, "gamma")[n]), 1e-8) << "cycle " << n + 1;
    const auto large = sp::cyclic_biaxial_path(1.0, 0.5, 1.0, 3);
    const auto c = sp::simulate_cvode(model, large, tight(integrator));
    EXPECT_EQ(c.status, sp::RunStatus::collapse) << c.message;
    EXPECT_TRUE(clear_outcome(c)) << c.message;
    EXPECT_NEAR(std::abs(c.final_state.gamma), 0.5, 1e-6);
  }
}

// One surface and fifty surfaces (with recall) on the DEM path, against the exact
// integrator.
TEST(CvodeExtremes, OneAndFiftySurfaces) {
  std::vector<sp::ModelParameters> models;
  models.push_back(single_surface(0.1, 2.0, 1.0, 10.0));
  sp::ModelParameters fifty;
  fifty.elasticity = {20.0, 10.0, 1.0, 0.0};
  for (int j = 1; j <= 50; ++j) fifty.surfaces.push_back({0.004 * j, 50.0 / j, 0.5});
  models.push_back(fifty);
  const auto path = sp::cyclic_biaxial_path(1.0, 0.5, 1.0, 3);
  for (const auto& model : models) {
    const auto r = sp::simulate_cvode(model, path, tight(Integrator::cvode_bdf));
    const auto e = sp::simulate_exact(model, path, tight(Integrator::exact));
    ASSERT_TRUE(r.complete()) << r.message;
    for (int n = 0; n < 3; ++n) {
      EXPECT_LT(rel(col(r, "gamma")[n], col(e, "gamma")[n]), 1e-8) << model.size();
      EXPECT_LT(rel(col(r, "loop_dissipation")[n], col(e, "loop_dissipation")[n]), 1e-8)
          << model.size();
    }
  }
}

// Stress-controlled loading exactly to the failure surface (Iwan model, R_3 = 3.0),
// under a cosine and a linear table. Either the run completes or it reports collapse with
// the time — never NaN. Loading past it (3.01) must collapse.
TEST(CvodeExtremes, LoadingExactlyToTheFailureSurface) {
  const auto model = sp::mroz_from_iwan({100.0, 50.0, 25.0}, {0.01, 0.02, 0.04});
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    const auto cosine = sp::cyclic_biaxial_path(10.0, 0.6, 1.0, 2);  // q_max = 3.0
    // Touching the failure surface at the peak is carried, as the exact integrator does,
    // and gives its answer.
    const auto a = sp::simulate_cvode(model, cosine, tight(integrator, 10));
    ASSERT_TRUE(a.complete()) << a.message;
    sp::IntegrationOptions eo;
    eo.integrator = Integrator::exact;
    const auto ea = sp::simulate_exact(model, cosine, eo);
    ASSERT_TRUE(ea.complete()) << ea.message;
    EXPECT_LT(rel(col(a, "gamma").back(), col(ea, "gamma").back()), 1e-8);
    // The second cycle is elastic (range 3 < 2 R_1 = 3.5): its loop is 0 up to rounding, so
    // the loop is compared against the cycle's loading work.
    EXPECT_LT(std::abs(col(a, "loop_dissipation").back() - col(ea, "loop_dissipation").back()),
              1e-8 * col(ea, "loading_work").back());
    EXPECT_LT(rel(col(a, "loop_dissipation")[0], col(ea, "loop_dissipation")[0]), 1e-8);
    const auto b =
        sp::simulate_cvode(model, one_sided_cycles(3.0, 0.0, 2, 10.0), tight(integrator, 10));
    EXPECT_TRUE(b.complete()) << b.message;
    const auto c =
        sp::simulate_cvode(model, one_sided_cycles(3.01, 0.0, 2, 10.0), tight(integrator, 10));
    EXPECT_EQ(c.status, sp::RunStatus::collapse) << c.message;
    EXPECT_TRUE(clear_outcome(c)) << c.message;
    // q reaches 3.0 at t = 0.5·3.0/3.01 on the first rise.
    EXPECT_NEAR(c.final_state.t, 0.5 * 3.0 / 3.01, 1e-6) << c.message;
  }
}

// Δσ = 1e-8 (the paper's smallest amplitude): purely elastic, γ_max − γ_N = q_range/G.
TEST(CvodeExtremes, TinyAmplitude) {
  const auto model = ten_surfaces();
  const auto path = sp::cyclic_biaxial_path(1.0, 1e-8, 1.0, 3);
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    // Strains here are ~5e-10: atol (a strain) must sit well below that for rtol to rule.
    auto o = tight(integrator);
    o.absolute_tolerance = 1e-22;
    const auto r = sp::simulate_cvode(model, path, o);
    ASSERT_TRUE(r.complete()) << r.message;
    EXPECT_TRUE(clear_outcome(r));
    const double q_range = 0.5e-8;
    EXPECT_LT(rel(col(r, "resilient_strain")[2], q_range / 10.0), 1e-8);
    EXPECT_LT(std::abs(col(r, "gamma")[2]), 1e-8 * q_range / 10.0);
    EXPECT_EQ(col(r, "max_active_surfaces")[2], 0.0);
  }
}

// A solver that cannot finish (5 steps per output interval) ends as a numerical failure
// whose message names the function, the flag, the time and what to try.
TEST(CvodeFailure, TooFewStepsIsNumericalFailure) {
  auto model = ten_surfaces();
  model.viscosity = 1e-4;
  const auto path = sp::cyclic_biaxial_path(1.0, 0.5, 1.0, 2);
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    auto o = tight(integrator);
    o.max_steps = 5;
    const auto r = sp::simulate_cvode(model, path, o);
    EXPECT_EQ(r.status, sp::RunStatus::numerical_failure);
    EXPECT_NE(r.message.find("CV_TOO_MUCH_WORK"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("t = "), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("max_steps"), std::string::npos) << r.message;
    EXPECT_TRUE(all_finite(r.cycles));
    EXPECT_TRUE(std::isfinite(r.final_state.gamma));
    if (integrator == Integrator::cvode_bdf) std::cout << "  message: " << r.message << "\n";
  }
}

// The interrupt flag, already set, stops the run at the first stop time after t = 0.
TEST(CvodeFailure, InterruptStopsTheRun) {
  std::atomic<bool> stop{true};
  auto o = tight(Integrator::cvode_bdf);
  o.interrupt = &stop;
  const auto r = sp::simulate_cvode(ten_surfaces(), sp::cyclic_biaxial_path(1.0, 0.5, 1.0, 3), o);
  EXPECT_EQ(r.status, sp::RunStatus::interrupted);
  EXPECT_EQ(r.cycles_done, 0);
}

// A turning point at a table knot that is not an output time still bounds the cycle's
// resilient strain (strain cycle 0 → 0.005 → 0 → −0.005 → 0, elastic: resilient 0.005).
TEST(CvodeOutputs, ExtremesAtKnotsBetweenOutputs) {
  const auto model = sp::mroz_from_iwan({100.0, 50.0, 25.0}, {0.01, 0.02, 0.04});
  sp::LoadPath path;
  path.p = constant_stress(1.0);
  path.q = table(Control::strain, {0.0, 0.25, 0.5, 0.75, 1.0}, {0.0, 0.005, 0.0, -0.005, 0.0});
  path.period = 1.0;
  path.cycles = 1;
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    const auto r = sp::simulate_cvode(model, path, tight(integrator, 0));
    ASSERT_TRUE(r.complete()) << r.message;
    EXPECT_NEAR(col(r, "resilient_strain")[0], 0.005, 1e-12);
    EXPECT_NEAR(col(r, "resilient_modulus")[0], 2.0 * 175.0 * 0.005 / 0.005, 1e-6);
  }
}

// Default tolerances at Δσ = 1e-8: the strain tolerance follows the path's strain scale,
// so the resilient strain (q_range / G = 5e-10 / 10) comes out to rtol, not to atol.
TEST(CvodeOutputs, DefaultTolerancesResolveTinyStrains) {
  const auto model = ten_surfaces();
  const auto path = sp::cyclic_biaxial_path(1.0, 1e-8, 1.0, 2);
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    sp::IntegrationOptions o;  // rtol 1e-8, atol 1e-12
    o.integrator = integrator;
    o.samples_per_cycle = 0;
    const auto r = sp::simulate_cvode(model, path, o);
    ASSERT_TRUE(r.complete()) << r.message;
    EXPECT_LT(rel(col(r, "resilient_strain")[1], 0.5e-8 / 10.0), 1e-6);
  }
}

// The virgin state is at zero stress and strain; CVODE refuses a path that starts away
// from it (the exact integrator loads there in closed form).
TEST(CvodeInput, PathMustStartAtTheVirginState) {
  const auto model = sp::mroz_from_iwan({100.0, 50.0, 25.0}, {0.01, 0.02, 0.04});
  sp::LoadPath path;
  path.p = constant_stress(1.0);
  path.q = table(Control::strain, {0.0, 1.0}, {0.02, 0.03});
  path.period = 1.0;
  path.cycles = 1;
  EXPECT_THROW(sp::simulate_cvode(model, path, tight(Integrator::cvode_bdf)), shakedown::Error);
  path.q = table(Control::stress, {0.0, 1.0}, {2.0, 2.5});
  EXPECT_THROW(sp::simulate_cvode(model, path, tight(Integrator::cvode_bdf)), shakedown::Error);
}
