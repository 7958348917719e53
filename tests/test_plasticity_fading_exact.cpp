// Recall fading on the exact integrator (plasticity/exact_fading.cpp, docs/plasticity.md §2):
// a floor of 1 is Armstrong–Frederick's closed form, one element under virgin loading is the
// closed-form integral of the fading law in κ, and every combination with the threshold and
// its memory agrees with CVODE at a tight tolerance.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

namespace sp = shakedown::plasticity;
using sp::Integrator;

namespace {

constexpr double kP0 = 6e-4;

// Three surfaces in the DEM scene's units with recall that saturates every element at the
// failure surface (ζ_j = 1/(c_j (R_3 − R_j))), as in the threshold's tests.
sp::ModelParameters three_surfaces(double fading_strain, double floor) {
  sp::ModelParameters m;
  m.name = "fading test";
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 0.04;
  const double r[] = {1e-5, 3e-5, 1e-4}, h[] = {0.02, 0.01, 0.0};
  const double c1 = 1.0 / h[0], c2 = 1.0 / h[1] - 1.0 / h[0];
  m.surfaces = {{r[0], h[0], 1.0 / (c1 * (r[2] - r[0]))},
                {r[1], h[1], 1.0 / (c2 * (r[2] - r[1]))},
                {r[2], h[2], 0.0}};
  m.recall_fading = {fading_strain, floor};
  sp::validate(m);
  return m;
}

sp::IntegrationOptions options(Integrator integrator) {
  sp::IntegrationOptions o;
  o.integrator = integrator;
  o.relative_tolerance = 1e-10;
  o.absolute_tolerance = 1e-16;
  return o;
}

double largest_difference(const sp::Response& a, const sp::Response& b, const char* name) {
  const auto& x = a.cycles.values(name);
  const auto& y = b.cycles.values(name);
  double scale = 0.0, diff = 0.0;
  for (std::size_t n = 0; n < x.size(); ++n) {
    scale = std::max(scale, std::abs(x[n]));
    diff = std::max(diff, std::abs(x[n] - y[n]));
  }
  return scale > 0.0 ? diff / scale : diff;
}

}  // namespace

// With the floor r = 1 the recall never fades (f ≡ 1), so the fading integrator must give
// Armstrong–Frederick's closed forms: to rounding, accumulated over 20 cycles of collocation
// steps (each exact to rounding for a constant f), hence 1e-12 relative.
TEST(ExactFading, AFloorOfOneIsArmstrongFrederick) {
  const auto path = sp::cyclic_biaxial_path(kP0, 0.25, 1000.0, 20);
  const auto plain = sp::simulate(three_surfaces(0.0, 0.0), path, options(Integrator::exact));
  const auto floored = sp::simulate(three_surfaces(1e-4, 1.0), path, options(Integrator::exact));
  ASSERT_TRUE(plain.complete() && floored.complete()) << floored.message;
  EXPECT_EQ(floored.integrator, "exact");
  for (const char* name : {"gamma", "dgamma_dN", "loop_dissipation", "plastic_work"})
    EXPECT_LT(largest_difference(floored, plain, name), 1e-12) << name;
}

// One hardening element (and the failure surface), virgin loading to q = Q: with u = q − R_1,
// dκ/du = c / (1 − k f(κ) u) inverts into the linear ODE du/dκ + (k/c) f(κ) u = 1/c, so
//   u(κ) = (1/c) ∫_0^κ exp(−(k/c)[F(κ) − F(s)]) ds,  F(κ) = r κ + (1 − r) κ₀ (1 − e^{−κ/κ₀}),
// computed here by composite Simpson in long double (error ~(Δκ)^4 · 1e-2 ≪ 1e-14) and solved
// for u(κ) = Q − R_1 by bisection. The plastic strain γ_p = κ must match to 1e-12 relative
// (rounding in the collocation's stage iteration and steps).
TEST(ExactFading, VirginLoadingOfOneElementIsTheClosedFormInKappa) {
  sp::ModelParameters m;
  m.name = "one element";
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 0.04;
  const double R1 = 1e-5, H1 = 0.02, Rf = 1e-4;
  const double c = 1.0 / H1, zeta = 0.8 / (c * (Rf - R1));
  m.surfaces = {{R1, H1, zeta}, {Rf, 0.0, 0.0}};
  const double kappa0 = 2e-4, floor = 0.2;
  m.recall_fading = {kappa0, floor};
  sp::validate(m);
  const double Q = 8e-5;
  sp::LoadPath path;
  path.q.kind = sp::Channel::Kind::table;
  path.q.times = {0.0, 1.0};
  path.q.values = {0.0, Q};
  path.p.base = kP0;
  auto o = options(Integrator::exact);
  const auto r = sp::simulate(m, path, o);
  ASSERT_TRUE(r.complete()) << r.message;
  ASSERT_EQ(r.integrator, "exact");

  const long double k = zeta * c, kc = k / c, rr = floor, k0 = kappa0;
  auto F = [&](long double x) { return rr * x + (1.0L - rr) * k0 * (1.0L - std::exp(-x / k0)); };
  auto u_of = [&](long double kappa) {
    const int n = 4000;
    const long double h = kappa / n, Fk = F(kappa);
    long double sum = 0.0L;
    for (int i = 0; i <= n; ++i) {
      const long double s = i * h;
      const long double w = (i == 0 || i == n) ? 1.0L : (i % 2 == 1 ? 4.0L : 2.0L);
      sum += w * std::exp(-kc * (Fk - F(s)));
    }
    return sum * h / 3.0L / c;
  };
  long double lo = 0.0L, hi = 1.0L;  // κ: u(κ) is increasing, and u(1) ≫ Q
  for (int i = 0; i < 120; ++i) {
    const long double mid = 0.5L * (lo + hi);
    (u_of(mid) < Q - R1 ? lo : hi) = mid;
  }
  const double expected = static_cast<double>(0.5L * (lo + hi));
  EXPECT_NEAR(r.final_state.kappa, expected, 1e-12 * expected);
  EXPECT_NEAR(r.final_state.gamma_p, expected, 1e-12 * expected);
}

// The exact integrator against CVODE BDF at rtol 1e-10 with fading alone, with a floor, and
// with the threshold (fixed, then with memory), 10 cycles of the DEM path above the
// threshold's ratcheting limit: the largest difference over γ_N and the loop dissipation
// relative to the run's largest value, and κ at the end. CVODE's own error at this tolerance
// is a few hundred rtol (docs/plasticity.md §5), hence 1e-7; the energy balance closes.
TEST(ExactFading, AgreesWithCvodeWithAndWithoutTheThreshold) {
  for (int variant = 0; variant < 4; ++variant) {
    auto m = three_surfaces(5e-4, variant == 0 ? 0.0 : 0.3);
    if (variant >= 2) m.recall_threshold = {0.5, variant == 3 ? 0.4 : 0.0, 0.1};
    sp::validate(m);
    const auto path = sp::cyclic_biaxial_path(kP0, 0.24, 1000.0, 10);
    std::string why;
    ASSERT_TRUE(sp::exact_supports(m, path, &why)) << why;
    const auto exact = sp::simulate(m, path, options(Integrator::exact));
    const auto bdf = sp::simulate(m, path, options(Integrator::cvode_bdf));
    ASSERT_TRUE(exact.complete() && bdf.complete()) << exact.message << " / " << bdf.message;
    double worst = 0.0;
    for (const char* name : {"gamma", "loop_dissipation"})
      worst = std::max(worst, largest_difference(exact, bdf, name));
    const double kappa_error =
        std::abs(exact.final_state.kappa - bdf.final_state.kappa) / bdf.final_state.kappa;
    std::cout << "  variant " << variant << ": exact vs BDF rtol 1e-10 " << worst << ", kappa "
              << kappa_error << "\n";
    EXPECT_LT(worst, 1e-7) << "variant " << variant;
    EXPECT_LT(kappa_error, 1e-7) << "variant " << variant;
    const auto& residual = exact.cycles.values("energy_residual");
    const auto& work = exact.cycles.values("plastic_work");
    for (std::size_t n = 0; n < residual.size(); ++n)
      EXPECT_LE(std::abs(residual[n]), 1e-10 * std::abs(work[n]) + 1e-30) << "variant " << variant;
  }
}

// Where the exact integrator cannot follow fading (a strain-controlled shear channel), it
// says so, and the automatic choice is CVODE.
TEST(ExactFading, StrainControlIsLeftToCvode) {
  const auto m = three_surfaces(5e-4, 0.0);
  sp::LoadPath path = sp::cyclic_biaxial_path(kP0, 0.2, 1000.0, 2);
  path.q.control = sp::Control::strain;
  std::string why;
  EXPECT_FALSE(sp::exact_supports(m, path, &why));
  EXPECT_NE(why.find("recall fading"), std::string::npos) << why;
}
