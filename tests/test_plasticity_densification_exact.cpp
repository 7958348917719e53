// Densification on the exact integrator (plasticity/exact_densification.cpp, docs/plasticity.md
// §3): h = 0 is today's model bit for bit; one hardening surface under a symmetric stress cycle
// grows to the closed-form radius and stops dissipating; one surface with recall under virgin
// loading is Armstrong–Frederick's closed form in u with the radius grown by h D κ; a surface
// grown to the failure radius ends the run where it happens; and every combination with the
// other terms agrees with CVODE at a tight tolerance, detachment included.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "plasticity/classify.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

namespace sp = shakedown::plasticity;
using sp::Integrator;

namespace {

constexpr double kP0 = 6e-4;

sp::IntegrationOptions options(Integrator integrator, int samples = 0) {
  sp::IntegrationOptions o;
  o.integrator = integrator;
  o.relative_tolerance = 1e-10;
  o.absolute_tolerance = 1e-16;
  o.samples_per_cycle = samples;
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

// One hardening surface R⁰ = 1, H = 100 (c = 0.01), a failure surface far out, G = K = 1000,
// p = 100 constant and D = d_0 = 0.5 at every stress (M_d = 1e15: |η|/M_d < 1e-16).
sp::ModelParameters one_surface(double hardening, double recall, double failure_radius) {
  sp::ModelParameters m;
  m.name = "one densifying surface";
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 1000.0;
  m.surfaces = {{1.0, 100.0, recall}, {failure_radius, 0.0, 0.0}};
  m.dilatancy = {0.5, 1e15};
  m.densification.hardening = hardening;
  sp::validate(m);
  return m;
}

// q: 0 → Q at t = 0.25, −Q at 0.75, 0 at 1, …; p = 100.
sp::LoadPath symmetric_cycles(double q_amplitude, int cycles, double p = 100.0) {
  sp::LoadPath path;
  path.p = {sp::Control::stress, sp::Channel::Kind::cosine, p, 0.0, 1.0, {}, {}};
  path.q = {sp::Control::stress, sp::Channel::Kind::table, 0.0, 0.0, 1.0, {0.0}, {0.0}};
  for (int n = 0; n < cycles; ++n) {
    path.q.times.insert(path.q.times.end(), {n + 0.25, n + 0.75, n + 1.0});
    path.q.values.insert(path.q.values.end(), {q_amplitude, -q_amplitude, 0.0});
  }
  path.cycles = cycles;
  return path;
}

// Three surfaces in the DEM scene's units with recall that saturates every element at the
// failure surface (as in the fading and threshold tests), compaction below η = 0.15.
sp::ModelParameters three_surfaces(double hardening) {
  sp::ModelParameters m;
  m.name = "densification test";
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 0.04;
  const double r[] = {1e-5, 3e-5, 1e-4}, h[] = {0.02, 0.01, 0.0};
  const double c1 = 1.0 / h[0], c2 = 1.0 / h[1] - 1.0 / h[0];
  m.surfaces = {{r[0], h[0], 1.0 / (c1 * (r[2] - r[0]))},
                {r[1], h[1], 1.0 / (c2 * (r[2] - r[1]))},
                {r[2], h[2], 0.0}};
  m.dilatancy = {0.3, 0.15};
  m.densification.hardening = hardening;
  return m;
}

}  // namespace

// h = 0 is today's model, bit for bit: the cycles of the ten-surface example with the
// dilatancy densification needs, in the stress and the ratio form, exact and CVODE BDF, against
// answers written by the code before densification ran on the exact integrator
// (tests/data/densification_zero_reference.csv, 17 significant digits).
TEST(ExactDensification, ZeroIsTodaysModelBitForBit) {
  std::ifstream in(std::string(SHAKEDOWN_SOURCE_DIR) +
                   "/tests/data/densification_zero_reference.csv");
  ASSERT_TRUE(in) << "tests/data/densification_zero_reference.csv";
  std::string line;
  std::getline(in, line);  // form,integrator,amplitude,cycle,gamma,eps_v,loop_dissipation
  int compared = 0;
  std::string current;
  sp::Response r;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string form, integrator, field;
    std::getline(row, form, ',');
    std::getline(row, integrator, ',');
    std::getline(row, field, ',');
    const double amplitude = std::stod(field);
    std::getline(row, field, ',');
    const int cycle = std::stoi(field);
    const std::string run = form + integrator + std::to_string(amplitude);
    if (run != current) {
      current = run;
      auto m =
          sp::load_model(std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/model_10_surfaces.toml");
      m.dilatancy = {0.5, 0.04};
      m.densification.hardening = 0.0;
      if (form == "ratio") {
        m.form = sp::SurfaceForm::stress_ratio;
        for (sp::Surface& s : m.surfaces) {
          s.radius /= kP0;
          s.modulus /= kP0;
          s.recall *= kP0;
        }
      }
      sp::validate(m);
      sp::IntegrationOptions o;
      o.integrator = sp::parse_integrator(integrator);
      r = sp::simulate(m, sp::cyclic_biaxial_path(kP0, amplitude, 1000.0, 20), o);
      ASSERT_TRUE(r.complete()) << r.message;
    }
    for (const char* name : {"gamma", "eps_v", "loop_dissipation"}) {
      std::getline(row, field, ',');
      char text[40];
      std::snprintf(text, sizeof text, "%.17g", r.cycles.values(name)[cycle - 1]);
      EXPECT_EQ(field, text) << run << " cycle " << cycle << " " << name;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 2 * 2 * 2 * 20 * 3);
}

// One surface under q ∈ [−Q, Q] (no recall, D constant). While it slides, s du = s dq −
// R⁰ h dε_c, dε_c = D dκ and dκ = c du give dκ/dq = c/(1 + a), a = c R⁰ h D, so the radius grows
// by g = a/(1 + a) per unit of stress. The first loading engages at q = R⁰ and ends with
// R_1 = R⁰ + g (Q − R⁰); every later half cycle engages after 2R_k and slides 2 (Q − R_k):
//   Q − R_{k+1} = (Q − R_k)(1 − 2g) = (Q − R_k)(1 − a)/(1 + a),
// until 2R covers the range and the loops stop dissipating: geometrically for a < 1, after a
// finite number of half cycles for a > 1 (the surface outgrows the range in one slide). The
// right side is constant and the engagements are linear in λ, so the exact integrator is the
// closed form to rounding over the 30 cycles: 1e-12 of ε_c and of the radius read from the
// state, s (q − α), at every extreme of the stress.
TEST(ExactDensification, ASymmetricCycleShakesDownAtTheClosedFormRadius) {
  const double Q = 1.5, c = 0.01, R0 = 1.0, D = 0.5;
  for (const double a : {0.5, 2.0}) {
    const double h = a / (c * R0 * D), g = a / (1.0 + a);
    const int cycles = 30;
    const auto m = one_surface(h, 0.0, 50.0);
    const auto r = sp::simulate(m, symmetric_cycles(Q, cycles), options(Integrator::exact, 4));
    ASSERT_TRUE(r.complete()) << r.message;
    ASSERT_EQ(r.integrator, "exact");
    const auto& t = r.history.values("t");
    const auto& eps_c = r.history.values("eps_c");
    const auto& q = r.history.values("q");
    const auto& alpha = r.history.values("alpha_1");
    double radius = R0 + g * (Q - R0);  // after the first loading
    int extremes = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      const double phase = t[i] - std::floor(t[i]);
      if (std::abs(phase - 0.25) > 1e-9 && std::abs(phase - 0.75) > 1e-9) continue;
      const bool slid = extremes == 0 || radius < Q;  // else the range fits: nothing moves
      if (extremes > 0 && slid) radius = Q - (Q - radius) * (1.0 - 2.0 * g);
      ++extremes;
      const double expected = (radius / R0 - 1.0) / h;
      EXPECT_NEAR(eps_c[i], expected, 1e-12 * expected) << "a = " << a << ", t = " << t[i];
      const double s = q[i] > 0.0 ? 1.0 : -1.0;
      if (slid) {
        EXPECT_NEAR(s * (q[i] - alpha[i]), radius, 1e-12 * radius)
            << "a = " << a << ", t = " << t[i];
      }
    }
    EXPECT_EQ(extremes, 2 * cycles);
    if (a > 1.0) {
      // R_2 = Q + (Q − R_1)(a − 1)/(a + 1) > Q: from cycle 2 on nothing slides, exactly.
      const double r2 = Q + (Q - (R0 + g * (Q - R0))) * (a - 1.0) / (a + 1.0);
      EXPECT_NEAR(r.final_state.eps_c, (r2 / R0 - 1.0) / h, 1e-12 * r.final_state.eps_c);
      const auto& loop = r.cycles.values("loop_dissipation");
      for (int n = 1; n < cycles; ++n) EXPECT_EQ(loop[n], 0.0) << "cycle " << n + 1;
    } else {
      // (1/3)^59 of the gap is left: the loop dissipation is at rounding of the first one's.
      const auto& loop = r.cycles.values("loop_dissipation");
      EXPECT_LT(std::abs(loop[cycles - 1]), 1e-14 * loop[0]);
    }
  }
}

// One surface with Armstrong–Frederick recall, virgin loading to q = Q. The flow rule alone,
// |dγ| = c du / (1 − k u) (k = ζ c, u = q − R(ε_c)), makes κ(u) = −(c/k) ln(1 − k u) whatever the
// surface's growth; densification only moves where u is: Q = u + R⁰ (1 + h D κ(u)), solved by
// bisection. The dissipation is R⁰ (κ + h D κ²/2) (the radius grows with κ) plus the recall's
// c ∫ k u²/(1 − k u) du plus p D κ. Q = 20 is far beyond R⁰ + 1/k = 3.5, where the recall would
// saturate without densification: the growing surface takes up the stress and 1 − k u falls to
// 2e-6 without reaching 0. With recall the right side depends on ε_c, so this is the
// collocation's own accuracy: 1e-12 relative (rounding in the stage iteration and the steps).
TEST(ExactDensification, VirginLoadingWithRecallIsTheClosedFormInU) {
  const double R0 = 1.0, c = 0.01, zeta = 40.0, D = 0.5, h = 100.0, p = 100.0;
  const auto m = one_surface(h, zeta, 50.0);
  for (const double Q : {3.0, 20.0}) {
    sp::LoadPath path;
    path.p = {sp::Control::stress, sp::Channel::Kind::cosine, p, 0.0, 1.0, {}, {}};
    path.q = {sp::Control::stress, sp::Channel::Kind::table, 0.0, 0.0, 1.0, {0.0, 1.0}, {0.0, Q}};
    const auto r = sp::simulate(m, path, options(Integrator::exact));
    ASSERT_TRUE(r.complete()) << r.message;
    ASSERT_EQ(r.integrator, "exact");

    // Solved for d = 1 − k u (on ln d): near saturation d is tiny, and u = (1 − d)/k would
    // have to be known far beyond double precision for ln d; d itself is well conditioned.
    const double k = zeta * c;
    auto q_of = [&](double d) {
      return (1.0 - d) / k + R0 * (1.0 - h * D * (c / k) * std::log(d));
    };
    double lo = -700.0, hi = 0.0;  // ln d; q_of falls as d grows
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (q_of(std::exp(mid)) > Q ? lo : hi) = mid;
    }
    const double d = std::exp(0.5 * (lo + hi)), u = (1.0 - d) / k;
    const double kappa = -(c / k) * std::log(d);
    const double recall = -(c / (k * k)) * (std::log(d) + (1.0 - d) + 0.5 * (1.0 - d) * (1.0 - d));
    const double dissipation = R0 * (kappa + 0.5 * h * D * kappa * kappa) + recall + p * D * kappa;
    auto near = [&](double value, double expected, const char* what) {
      EXPECT_NEAR(value, expected, 1e-12 * std::abs(expected)) << what << ", Q = " << Q;
    };
    near(r.final_state.gamma_p, kappa, "gamma_p");
    near(r.final_state.eps_c, D * kappa, "eps_c");
    near(r.final_state.eps_v_p, D * kappa, "eps_v_p");
    near(r.final_state.backstress[0], u, "alpha_1");
    near(r.final_state.dissipation, dissipation, "dissipation");
    // Plastic work = dissipation + the stored c α²/2, closed by the integrator's own quadratures.
    EXPECT_NEAR(r.final_state.plastic_work, r.final_state.dissipation + r.final_state.stored_energy,
                1e-12 * r.final_state.plastic_work);
  }
}

// The exact integrator against CVODE BDF at rtol 1e-10 with densification on the DEM path and
// on a symmetric stress cycle, with every term it combines with, with a detaching surface, and
// with fading and dilatancy at h = 0 (the same ODE): the largest difference over γ_N, ε_v,N and
// the loop dissipation relative to the run's largest value, and ε_c at the end. CVODE's own
// error at this tolerance is a few hundred rtol (docs/plasticity.md §5; it falls with CVODE's
// tolerance, §3), hence 1e-7; the energy balance closes to rounding.
TEST(ExactDensification, AgreesWithCvodeWithEveryTerm) {
  struct Case {
    std::string name;
    sp::ModelParameters model;
    sp::LoadPath path;
  };
  const auto dem = sp::cyclic_biaxial_path(kP0, 0.24, 1000.0, 10);
  std::vector<Case> cases;
  cases.push_back({"densification, DEM path", three_surfaces(20.0), dem});
  cases.push_back(
      {"densification, symmetric cycle", three_surfaces(20.0), symmetric_cycles(6e-5, 10, kP0)});
  {
    auto m = three_surfaces(20.0);
    m.recall_threshold = {0.5, 0.0, 0.0};
    cases.push_back({"+ threshold 0.5", m, dem});
    m.recall_threshold = {0.5, 0.4, 0.1};
    cases.push_back({"+ threshold with memory", m, dem});
  }
  {
    auto m = three_surfaces(20.0);
    m.recall_fading = {5e-4, 0.3};
    cases.push_back({"+ fading", m, dem});
  }
  {
    auto m = three_surfaces(20.0);
    m.elasticity.exponent = 0.5;
    m.elasticity.reference_pressure = kP0;
    cases.push_back({"+ pressure-dependent moduli", m, dem});
  }
  {
    auto m = three_surfaces(20.0);
    m.form = sp::SurfaceForm::stress_ratio;
    for (sp::Surface& s : m.surfaces) {
      s.radius /= kP0;
      s.modulus /= kP0;
      s.recall *= kP0;
    }
    cases.push_back({"stress-ratio form", m, dem});
  }
  {
    // Two hardening surfaces whose outer one engages and then is outrun by its growth: with
    // w_1 = c_1/(1 − k_1 u_1), 1 + h D (R_1⁰ − R_2⁰) w_1 falls through 0 at 1 − k_1 u_1 =
    // h D c_1 (R_2⁰ − R_1⁰) = 0.3 within the first loading.
    sp::ModelParameters m;
    m.name = "detaching";
    m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 1000.0;
    m.surfaces = {{1.0, 100.0, 16.0}, {2.0, 50.0, 0.0}, {100.0, 0.0, 0.0}};
    m.dilatancy = {0.5, 1e15};
    m.densification.hardening = 60.0;
    cases.push_back({"a detaching surface", m, symmetric_cycles(9.0, 6)});
  }
  {
    auto m = three_surfaces(0.0);
    m.recall_fading = {5e-4, 0.3};
    cases.push_back({"fading + dilatancy, h = 0", m, dem});
  }
  for (Case& c : cases) {
    sp::validate(c.model);
    std::string why;
    ASSERT_TRUE(sp::exact_supports(c.model, c.path, &why)) << c.name << ": " << why;
    const auto exact = sp::simulate(c.model, c.path, options(Integrator::exact, 40));
    const auto bdf = sp::simulate(c.model, c.path, options(Integrator::cvode_bdf, 40));
    ASSERT_TRUE(exact.complete() && bdf.complete())
        << c.name << ": " << exact.message << " / " << bdf.message;
    EXPECT_EQ(exact.integrator, "exact");
    double worst = 0.0;
    for (const char* name : {"gamma", "eps_v", "loop_dissipation"})
      worst = std::max(worst, largest_difference(exact, bdf, name));
    const double eps_c_error =
        c.model.densification.on()
            ? std::abs(exact.final_state.eps_c - bdf.final_state.eps_c) / bdf.final_state.eps_c
            : 0.0;
    std::cout << "  " << c.name << ": exact vs BDF rtol 1e-10 " << worst << ", eps_c "
              << eps_c_error << "\n";
    EXPECT_LT(worst, 1e-7) << c.name;
    EXPECT_LT(eps_c_error, 1e-7) << c.name;
    const auto& residual = exact.cycles.values("energy_residual");
    const auto& work = exact.cycles.values("plastic_work");
    for (std::size_t n = 0; n < residual.size(); ++n)
      EXPECT_LE(std::abs(residual[n]), 1e-10 * std::abs(work[n]) + 1e-30) << c.name;
    if (c.name == "a detaching surface") {
      // The outer surface slides, then stops while q still rises in the first loading.
      const auto& t = exact.history.values("t");
      const auto& active = exact.history.values("active_surfaces");
      int most = 0, after = -1;
      for (std::size_t i = 0; i < t.size() && t[i] < 0.25; ++i) {
        most = std::max(most, static_cast<int>(active[i]));
        after = static_cast<int>(active[i]);
      }
      EXPECT_EQ(most, 2);
      EXPECT_EQ(after, 1);
    }
  }
}

// A hardening surface grown to the failure radius ends the run as a numerical failure at the
// time it happens, naming the surface and what to lower. One surface as above with a = 2,
// Q = 1.5 and the failure surface at R_f = 1.55: the first loading leaves R_1 = 4/3, the
// unloading engages at q_on = Q − 2R_1 = −7/6 and the radius reaches R_f at
// q* = q_on − (R_f − R_1)/g, t* = 0.25 + (Q − q*)/(4Q) on the table's straight piece. The time
// is located by bisection to rounding; the message prints 10 digits.
TEST(ExactDensification, AnOutgrownSurfaceFailsWhereItHappens) {
  const double Q = 1.5, c = 0.01, R0 = 1.0, D = 0.5, a = 2.0, Rf = 1.55;
  const double h = a / (c * R0 * D), g = a / (1.0 + a);
  const auto m = one_surface(h, 0.0, Rf);
  const auto r = sp::simulate(m, symmetric_cycles(Q, 3), options(Integrator::exact));
  ASSERT_EQ(r.status, sp::RunStatus::numerical_failure) << r.message;
  const double r1 = R0 + g * (Q - R0), q_on = Q - 2.0 * r1;
  const double q_star = q_on - (Rf - r1) / g, t_star = 0.25 + (Q - q_star) / (4.0 * Q);
  const auto at = r.message.find("t = ");
  ASSERT_NE(at, std::string::npos) << r.message;
  EXPECT_NEAR(std::stod(r.message.substr(at + 4)), t_star, 1e-9) << r.message;
  EXPECT_NE(r.message.find("surface 1 to the failure surface's radius"), std::string::npos)
      << r.message;
  EXPECT_NE(r.message.find("lower densification.hardening (now 400)"), std::string::npos)
      << r.message;
  EXPECT_NEAR(r.final_state.eps_c, (Rf / R0 - 1.0) / h, 1e-9 * r.final_state.eps_c);
}

// Densification is the exact integrator's now wherever the quadrature mode applies, so the
// automatic choice takes it; under strain control it says why not.
TEST(ExactDensification, IsTheAutomaticChoiceWhereItApplies) {
  auto m = three_surfaces(20.0);
  sp::validate(m);
  const auto dem = sp::cyclic_biaxial_path(kP0, 0.24, 1000.0, 2);
  std::string why;
  EXPECT_TRUE(sp::exact_supports(m, dem, &why)) << why;
  EXPECT_EQ(sp::choose_integrator(m, dem, {}), Integrator::exact);
  m.recall_fading = {5e-4, 0.3};
  EXPECT_EQ(sp::choose_integrator(m, dem, {}), Integrator::exact);
  sp::LoadPath strain = dem;
  strain.q.control = sp::Control::strain;
  EXPECT_FALSE(sp::exact_supports(m, strain, &why));
  EXPECT_NE(why.find("strain-controlled"), std::string::npos) << why;
  EXPECT_EQ(sp::choose_integrator(m, strain, {}), Integrator::cvode_bdf);
}
