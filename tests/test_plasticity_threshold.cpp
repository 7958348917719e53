// The threshold on the recall (docs/plasticity.md §7): closed forms on the DEM path and under
// a symmetric cycle, the memory's decay, the exact integrator against CVODE, Melan's static
// check and the limit search at the closed-form ratcheting limit, and θ = 0 bit for bit.
//
// The closed forms are written here from the integrals, in long double, independently of
// the integrator's own formulas (plasticity/exact_elements.cpp).

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/limits.hpp"
#include "plasticity/melan.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

namespace sp = shakedown::plasticity;
using sp::Control;
using sp::Integrator;

namespace {

constexpr double kP0 = 6e-4;

// Three surfaces in the DEM scene's units, recall that saturates every element at the
// failure surface (ζ_j = 1/(c_j (R_3 − R_j))), a threshold θ = 0.5: a_1 = 4.5e-5 > R_1, so the
// ratcheting limit is q_range = θ R_3 + (1 − θ) R_1 = 5.5e-5, Δσ_r = 2 · 5.5e-5 / P0 = 0.18333…
constexpr double kR[] = {1e-5, 3e-5, 1e-4};
constexpr double kH[] = {0.02, 0.01, 0.0};
constexpr double kTheta = 0.5;

sp::ModelParameters three_surfaces(double theta, double memory = 0.0, double initial = 0.0) {
  sp::ModelParameters m;
  m.name = "threshold test";
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 0.04;
  const double c1 = 1.0 / kH[0], c2 = 1.0 / kH[1] - 1.0 / kH[0];
  m.surfaces = {{kR[0], kH[0], 1.0 / (c1 * (kR[2] - kR[0]))},
                {kR[1], kH[1], 1.0 / (c2 * (kR[2] - kR[1]))},
                {kR[2], kH[2], 0.0}};
  m.recall_threshold = {theta, memory, initial};
  sp::validate(m);
  return m;
}

sp::IntegrationOptions options(Integrator integrator, int samples = 0) {
  sp::IntegrationOptions o;
  o.integrator = integrator;
  o.relative_tolerance = 1e-10;
  o.absolute_tolerance = 1e-16;
  o.samples_per_cycle = samples;
  return o;
}

double rel(double a, double b) {
  return std::abs(a - b) / std::max(std::abs(b), 1e-300);
}

// The element constants with the threshold: c_j, ζ̃_j = ζ_j/(1 − θ), a_j = θ (R_n − R_j).
struct Element {
  long double c, zeta, a, radius;
};
std::vector<Element> elements(const sp::ModelParameters& m) {
  const auto c = sp::element_compliances(m);
  const double theta = m.recall_threshold.fraction;
  std::vector<Element> out;
  for (int j = 0; j + 1 < m.size(); ++j)
    out.push_back({c[j], m.surfaces[j].recall / (1.0 - theta),
                   theta * (m.surfaces.back().radius - m.surfaces[j].radius),
                   m.surfaces[j].radius});
  return out;
}

// The DEM path's steady ratchet per cycle (cycle 2 on), stress form, q ∈ [0, Q]: element j
// slides between α = R_j and Q − R_j; loading makes ∫ c dα/(1 − κφ), unloading ∫ c dα/(1 + κφ)
// over the same α (φ odd), κ = ζ̃ c, φ = ⟨α − a⟩ for α ≥ 0. The difference integrates to
//   (1/ζ̃_j) ln[(1 − κ² v_lo²)/(1 − κ² v_hi²)],  v_lo = ⟨R_j − a_j⟩, v_hi = Q − R_j − a_j,
// where v_hi > v_lo (and 0 where the excursion stays within the threshold).
long double steady_ratchet(const sp::ModelParameters& m, long double q_range) {
  long double total = 0.0L;
  for (const Element& e : elements(m)) {
    if (!(q_range > 2.0L * e.radius)) continue;
    const long double k = e.zeta * e.c;
    const long double lo = std::max(0.0L, e.radius - e.a), hi = q_range - e.radius - e.a;
    if (hi > lo) total += std::log((1.0L - k * k * lo * lo) / (1.0L - k * k * hi * hi)) / e.zeta;
  }
  return total;
}

// The closed-form ratcheting limit on the DEM path (stress form): surface 1 ratchets once its
// settled excursion Q − R_1 passes a_1, or as soon as it slides (Q > 2 R_1) when R_1 > a_1:
//   Δσ_r = (2/P0) (R_1 + max(R_1, a_1)),   = 2 [θ R_n + (1 − θ) R_1]/P0 when a_1 ≥ R_1.
double ratcheting_limit(const sp::ModelParameters& m) {
  const Element e = elements(m).front();
  return 2.0 * static_cast<double>(e.radius + std::max(e.radius, e.a)) / kP0;
}

std::vector<double> increments(const sp::Response& r) {
  return r.cycles.values("dgamma_dN");
}

}  // namespace

TEST(RecallThreshold, TheRatchetingLimitOnTheDemPathIsTheClosedForm) {
  const auto m = three_surfaces(kTheta);
  const double limit = ratcheting_limit(m);
  EXPECT_NEAR(limit, 2.0 * (kTheta * kR[2] + (1.0 - kTheta) * kR[0]) / kP0, 1e-12);
  // Just below: closed Mróz loops from cycle 2 on. The exact integrator's γ_N are sums of the
  // same closed forms each cycle, so the increments vanish to rounding of γ (1e-16 · 1e-3).
  for (double f : {0.5, 0.9, 1.0 - 1e-6}) {
    const auto r = sp::simulate(m, sp::cyclic_biaxial_path(kP0, f * limit, 1000.0, 12),
                                options(Integrator::exact));
    ASSERT_TRUE(r.complete()) << r.message;
    const auto d = increments(r);
    for (std::size_t n = 1; n < d.size(); ++n)
      EXPECT_LE(std::abs(d[n]), 1e-18) << "Δσ = " << f << " Δσ_r, cycle " << n + 1;
  }
  // Just above: the steady ratchet is the closed form, to rounding: relative 1e-12 (each
  // closed-form piece is good to a few ε), or the rounding of γ itself where the increment is
  // tiny against it (γ_N is a sum of ~10 pieces a cycle, so the difference of two carries
  // ~20 ε γ; 64 ε γ leaves a margin).
  for (double f : {1.0 + 1e-3, 1.05, 1.3, 1.7}) {
    const double amplitude = f * limit;
    const auto r = sp::simulate(m, sp::cyclic_biaxial_path(kP0, amplitude, 1000.0, 6),
                                options(Integrator::exact));
    ASSERT_TRUE(r.complete()) << r.message;
    const double expected = static_cast<double>(steady_ratchet(m, kP0 * amplitude / 2.0));
    ASSERT_GT(expected, 0.0);
    const auto d = increments(r);
    const double gamma = r.cycles.values("gamma").back();
    for (std::size_t n = 1; n < d.size(); ++n)
      EXPECT_NEAR(d[n], expected,
                  std::max(1e-12 * expected, 64.0 * std::numeric_limits<double>::epsilon() * gamma))
          << "Δσ = " << f << " Δσ_r, cycle " << n + 1;
  }
}

// The same model with R_1 > a_1 (a small θ): the lower end of surface 1's settled excursion is
// already beyond the threshold, so it ratchets as soon as it slides both ways, Δσ_r = 4R_1/P0,
// the elastic shakedown limit, as with plain recall.
TEST(RecallThreshold, BelowRoneTheLimitIsTheShakedownLimit) {
  const auto m = three_surfaces(0.05);  // a_1 = 4.5e-6 < R_1 = 1e-5
  EXPECT_NEAR(ratcheting_limit(m), 4.0 * kR[0] / kP0, 1e-12);
  const double amplitude = 1.2 * ratcheting_limit(m);
  const auto r = sp::simulate(m, sp::cyclic_biaxial_path(kP0, amplitude, 1000.0, 5),
                              options(Integrator::exact));
  ASSERT_TRUE(r.complete()) << r.message;
  const double expected = static_cast<double>(steady_ratchet(m, kP0 * amplitude / 2.0));
  EXPECT_GT(expected, 0.0);
  EXPECT_LT(rel(increments(r).back(), expected), 1e-10);
}

// CVODE against the closed forms: BDF and Adams at rtol 1e-10 carry a relative error of a
// few hundred rtol on the increments (their γ_N are integrated, the increment is a
// difference: tests/test_plasticity_terms.cpp), hence 1e-6; below the limit the increments
// are CVODE's noise, bounded by 1e-7 of the resilient strain.
TEST(RecallThreshold, CvodeFollowsTheClosedFormsWithARootAtTheThreshold) {
  const auto m = three_surfaces(kTheta);
  const double limit = ratcheting_limit(m);
  for (Integrator integrator : {Integrator::cvode_bdf, Integrator::cvode_adams}) {
    const auto below =
        sp::simulate(m, sp::cyclic_biaxial_path(kP0, 0.95 * limit, 1000.0, 5), options(integrator));
    ASSERT_TRUE(below.complete()) << below.message;
    const double resilient = below.cycles.values("resilient_strain").back();
    const auto d = increments(below);
    for (std::size_t n = 1; n < d.size(); ++n)
      EXPECT_LT(std::abs(d[n]), 1e-7 * resilient) << sp::to_string(integrator);
    for (double f : {1.05, 1.5}) {
      const double amplitude = f * limit;
      const auto r =
          sp::simulate(m, sp::cyclic_biaxial_path(kP0, amplitude, 1000.0, 5), options(integrator));
      ASSERT_TRUE(r.complete()) << r.message;
      const double expected = static_cast<double>(steady_ratchet(m, kP0 * amplitude / 2.0));
      EXPECT_LT(rel(increments(r).back(), expected), 1e-6)
          << sp::to_string(integrator) << " at " << f << " Δσ_r";
    }
  }
}

// One hardening element (R = 1, H = 100: c = 0.01) and a failure surface at 10, ζ = 1/(c · 9),
// θ = 0.3 (a = 2.7, κ = ζ̃ c = 1/6.3), cycled symmetrically q ∈ [−X, X], X = 6. The settled
// centre runs over [−(X − R), X − R] = [−5, 5]: the dead zone |α| ≤ a and two tails of excess
// e = X − R − a = 2.3 with φ = ±v, v ∈ [0, e]. Per half cycle
//   Δγ^p = 2 a c + c ∫_{−e}^{e} dv/(1 − κv) = 2ac + (c/κ) ln[(1 + κe)/(1 − κe)],
//   recall dissipation = c ∫_{−e}^{e} κ v (v + a sign v)/(1 − κv) dv,
// the loop dissipates 2 (R Δγ^p + recall) and closes: no ratchet.
TEST(RecallThreshold, SymmetricCycleOfOneElementIsTheClosedFormLoop) {
  sp::ModelParameters m;
  m.elasticity.shear_modulus = m.elasticity.bulk_modulus = 1000.0;
  const long double c = 0.01L, zeta = 1.0L / (0.01L * 9.0L), theta = 0.3L;
  m.surfaces = {{1.0, 100.0, static_cast<double>(zeta)}, {10.0, 0.0, 0.0}};
  m.recall_threshold.fraction = static_cast<double>(theta);
  sp::validate(m);
  const long double X = 6.0L, a = theta * 9.0L, k = zeta / (1.0L - theta) * c;
  const long double e = X - 1.0L - a;
  const long double strain = 2.0L * a * c + (c / k) * std::log((1.0L + k * e) / (1.0L - k * e));
  // ∫ κv²/(1−κv) = −v²/2 − v/κ − ln(1−κv)/κ²,  ∫ κv/(1−κv) = −v − ln(1−κv)/κ.
  auto square = [&](long double v) { return -v * v / 2 - v / k - std::log(1 - k * v) / (k * k); };
  auto linear = [&](long double v) { return -v - std::log(1 - k * v) / k; };
  const long double recall = c * ((square(e) - square(0)) + a * (linear(e) - linear(0)) +
                                  (square(0) - square(-e)) - a * (linear(0) - linear(-e)));
  const long double loop = 2.0L * (1.0L * strain + recall);
  sp::LoadPath path;
  path.p = {Control::stress, sp::Channel::Kind::cosine, 10.0, 0.0, 1.0, {}, {}};
  std::vector<double> t{0.0, 0.25}, v{0.0, static_cast<double>(X)};
  for (int n = 0; n < 6; ++n) {
    t.insert(t.end(), {n + 0.75, n + 1.25});
    v.insert(v.end(), {-static_cast<double>(X), static_cast<double>(X)});
  }
  path.q = {Control::stress, sp::Channel::Kind::table, 0.0, 0.0, 1.0, t, v};
  path.period = 1.0;
  path.cycles = 6;
  for (Integrator integrator : {Integrator::exact, Integrator::cvode_bdf}) {
    const auto r = sp::simulate(m, path, options(integrator));
    ASSERT_TRUE(r.complete()) << r.message;
    const double tol = integrator == Integrator::exact ? 1e-12 : 1e-7;
    const auto& loops = r.cycles.values("loop_dissipation");
    EXPECT_LT(rel(loops.back(), static_cast<double>(loop)), tol) << sp::to_string(integrator);
    EXPECT_LT(std::abs(increments(r).back()), tol * static_cast<double>(strain));
  }
  // The plastic strain range, from a run sampled at the turning points (t = n + 1/4, n + 3/4).
  auto sampled = sp::simulate(m, path, options(Integrator::exact, 4));
  ASSERT_TRUE(sampled.complete());
  const auto& ts = sampled.history.values("t");
  const auto& gp = sampled.history.values("gamma_p");
  double top = NAN, bottom = NAN;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    if (std::abs(ts[i] - 5.25) < 1e-9) top = gp[i];
    if (std::abs(ts[i] - 5.75) < 1e-9) bottom = gp[i];
  }
  EXPECT_LT(rel(top - bottom, static_cast<double>(strain)), 1e-12);
}

// Memory below the limit (Δσ = 0.8 Δσ_r): each cycle the threshold takes up β of the excess
// e_N of the centre's peak over it, e_{N+1} = (1 − β) e_N, and the ratchet of a cycle is
//   δ_N = c κ e_N² (2 − β)/(2 (1 − β)) (1 + O(κ e_N))   (docs/plasticity.md §7),
// so δ_N/δ_{N−1} → (1 − β)², the deviation falling like κ e_N ∝ (1 − β)^N, and the strain
// converges. Above the limit (1.3 Δσ_r) the thresholds reach their caps after finitely many
// cycles and the ratchet is then exactly the threshold model's steady one.
TEST(RecallThreshold, MemoryDecaysGeometricallyBelowTheLimitAndSettlesAbove) {
  const double beta = 0.3;
  const auto m = three_surfaces(kTheta, beta, 0.2);
  const double limit = ratcheting_limit(three_surfaces(kTheta));
  const double rho = (1.0 - beta) * (1.0 - beta);
  const auto below = sp::simulate(m, sp::cyclic_biaxial_path(kP0, 0.8 * limit, 1000.0, 40),
                                  options(Integrator::exact));
  ASSERT_TRUE(below.complete()) << below.message;
  const auto d = increments(below);
  double previous = 1.0;
  for (int n : {3, 6, 10, 15, 20}) {
    ASSERT_GT(d[n], 0.0);
    const double deviation = std::abs(d[n] / d[n - 1] / rho - 1.0);
    std::cout << "  cycle " << n + 1 << ": (delta_N/delta_{N-1})/(1-beta)^2 - 1 = " << deviation
              << "\n";
    EXPECT_LT(deviation, previous);
    previous = deviation;
  }
  EXPECT_LT(previous, 1e-3);
  // The tail from cycle 21 on is the geometric sum, to the same relative order.
  const auto& gamma = below.cycles.values("gamma");
  const double tail = d[20] * rho / (1.0 - rho);
  EXPECT_LT(std::abs(gamma.back() - (gamma[20] + tail)), 2e-3 * tail);
  // The thresholds end where the peak excursions are, below their caps.
  const auto fixed = three_surfaces(kTheta);
  const sp::Material virgin(fixed);
  const double peak = kP0 * 0.8 * limit / 2.0 - kR[0];
  EXPECT_LT(rel(below.final_state.threshold[0], peak), 1e-5);
  EXPECT_LT(below.final_state.threshold[0], virgin.threshold[0]);

  const double amplitude = 1.3 * limit;
  const auto above = sp::simulate(m, sp::cyclic_biaxial_path(kP0, amplitude, 1000.0, 20),
                                  options(Integrator::exact));
  ASSERT_TRUE(above.complete()) << above.message;
  const double steady = static_cast<double>(steady_ratchet(m, kP0 * amplitude / 2.0));
  const auto u = increments(above);
  EXPECT_GT(u[1], 1.05 * steady);  // post-compaction: faster while the thresholds are low
  EXPECT_LT(rel(u.back(), steady), 1e-10);
  EXPECT_EQ(above.final_state.threshold[0], virgin.threshold[0]);
}

// The exact integrator against CVODE BDF at rtol 1e-10 with every term that the quadrature
// mode takes (pressure-dependent moduli, dilatancy, the stress-ratio form) together with the
// threshold and its memory, 10 cycles of the DEM path above the limit: the largest difference
// over γ_N, ε_v,N and the loop dissipation relative to the run's largest value. CVODE's own
// error at this tolerance is a few hundred rtol (docs/plasticity.md §5), hence 1e-7.
TEST(RecallThreshold, ExactAgreesWithCvodeWithEveryQuadratureTerm) {
  for (int variant = 0; variant < 4; ++variant) {
    auto m = three_surfaces(kTheta, variant >= 2 ? 0.4 : 0.0, variant >= 2 ? 0.1 : 0.0);
    if (variant % 2 == 1) {
      m.elasticity.exponent = 0.5;
      m.elasticity.reference_pressure = kP0;
      m.dilatancy = {0.3, 0.1};
    }
    if (variant == 3) {
      m.form = sp::SurfaceForm::stress_ratio;
      for (sp::Surface& s : m.surfaces) {
        s.radius /= kP0;
        s.modulus /= kP0;
        s.recall *= kP0;
      }
    }
    sp::validate(m);
    // 1.3 × the stress form's limit is above the limit in the ratio form too (η_max = 0.107
    // against m_1 + a_1 = 0.092) and below its failure surface (0.167).
    const auto path =
        sp::cyclic_biaxial_path(kP0, 1.3 * ratcheting_limit(three_surfaces(kTheta)), 1000.0, 10);
    std::string why;
    ASSERT_TRUE(sp::exact_supports(m, path, &why)) << why;
    const auto exact = sp::simulate(m, path, options(Integrator::exact));
    const auto bdf = sp::simulate(m, path, options(Integrator::cvode_bdf));
    ASSERT_TRUE(exact.complete() && bdf.complete()) << exact.message << " / " << bdf.message;
    double worst = 0.0;
    for (const char* name : {"gamma", "eps_v", "loop_dissipation"}) {
      const auto& a = exact.cycles.values(name);
      const auto& b = bdf.cycles.values(name);
      double scale = 0.0, diff = 0.0;
      for (std::size_t n = 0; n < a.size(); ++n) {
        scale = std::max(scale, std::abs(a[n]));
        diff = std::max(diff, std::abs(a[n] - b[n]));
      }
      if (scale > 0.0) worst = std::max(worst, diff / scale);
    }
    std::cout << "  variant " << variant << ": exact vs BDF rtol 1e-10 " << worst << "\n";
    EXPECT_LT(worst, 1e-7) << "variant " << variant;
    // The energy balance closes pointwise in the exact integrator.
    const auto& residual = exact.cycles.values("energy_residual");
    const auto& work = exact.cycles.values("plastic_work");
    for (std::size_t n = 0; n < residual.size(); ++n)
      EXPECT_LE(std::abs(residual[n]), 1e-10 * std::abs(work[n]) + 1e-30) << "variant " << variant;
  }
}

// Melan's static check: the settled loops close (ratchet_free) up to the closed-form limit
// and not beyond; the limit search finds the static ratcheting limit there to its tolerance,
// and the incremental one above it by the share the ratchet threshold (1e-8 of the resilient
// strain per cycle) takes: the ratchet rises like the square of the excess, so the
// incremental limit lies within ~1e-3 relative of the closed form.
TEST(RecallThreshold, MelanAndTheLimitSearchFindTheClosedFormLimit) {
  const auto m = three_surfaces(kTheta);
  const double limit = ratcheting_limit(m);
  auto check = [&](double amplitude) {
    return sp::melan_check(m, sp::cyclic_biaxial_path(kP0, amplitude, 1000.0, 1));
  };
  EXPECT_TRUE(check(0.999 * limit).ratchet_free);
  EXPECT_GT(check(0.999 * limit).threshold_margin, 0.0);
  EXPECT_FALSE(check(1.001 * limit).ratchet_free);
  EXPECT_LT(check(1.001 * limit).threshold_margin, 0.0);
  // Without the threshold, a one-sided cycle ratchets once surface 1 slides both ways.
  const auto af = three_surfaces(0.0);
  EXPECT_FALSE(sp::melan_check(af, sp::cyclic_biaxial_path(kP0, 1.01 * 4 * kR[0] / kP0, 1e3, 1))
                   .ratchet_free);
  EXPECT_TRUE(sp::melan_check(af, sp::cyclic_biaxial_path(kP0, 0.99 * 4 * kR[0] / kP0, 1e3, 1))
                  .ratchet_free);

  sp::LimitOptions o;
  o.amplitude_min = 1e-3;
  o.amplitude_max = 1.0;
  o.relative_tolerance = 1e-4;
  const sp::ShakedownLimits l = sp::find_limits(m, kP0, 1000.0, o);
  ASSERT_TRUE(l.melan_ratcheting.found());
  EXPECT_LT(rel(l.melan_ratcheting.estimate, limit), 2e-4);
  ASSERT_TRUE(l.ratcheting.found());
  std::cout << "  incremental ratcheting limit " << l.ratcheting.estimate << ", closed form "
            << limit << "\n";
  EXPECT_GE(l.ratcheting.high, limit);
  EXPECT_LT(rel(l.ratcheting.estimate, limit), 2e-3);
  EXPECT_EQ(l.ratcheting.below, sp::Regime::plastic_shakedown);
  // The collapse limit is the failure surface's, 2 R_3 / P0, as without the threshold.
  ASSERT_TRUE(l.collapse.found());
  EXPECT_LT(l.collapse.estimate, 2.0 * kR[2] / kP0 * (1.0 + 2e-4));
  // Without a threshold the static ratcheting limit is not searched.
  const sp::ShakedownLimits plain = sp::find_limits(af, kP0, 1000.0, o);
  EXPECT_EQ(plain.melan_ratcheting.runs, 0);
  EXPECT_FALSE(plain.melan_ratcheting.found());
}

// The model file: [recall_threshold] read, written back only when used, validated.
TEST(RecallThreshold, ModelFileKeysAndValidation) {
  const auto m = three_surfaces(kTheta, 0.25, 0.5);
  const auto back = sp::parse_model(sp::to_toml(m), "round trip");
  EXPECT_EQ(back.recall_threshold.fraction, kTheta);
  EXPECT_EQ(back.recall_threshold.memory, 0.25);
  EXPECT_EQ(back.recall_threshold.initial, 0.5);
  EXPECT_EQ(sp::to_toml(three_surfaces(0.0)).find("recall_threshold"), std::string::npos);
  auto expect_error = [&](sp::ModelParameters bad, const std::string& fragment) {
    try {
      sp::validate(bad, "m.toml");
      ADD_FAILURE() << "accepted: " << fragment;
    } catch (const shakedown::Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  auto bad = m;
  bad.recall_threshold.fraction = 1.0;
  expect_error(bad, "recall_threshold.fraction = 1 must be in [0, 1)");
  bad = three_surfaces(0.0);
  bad.recall_threshold.memory = 0.5;
  expect_error(bad, "need a threshold");
  bad = m;
  bad.recall_threshold.memory = 1.5;
  expect_error(bad, "recall_threshold.memory = 1.5 must be in [0, 1]");
  bad = m;
  for (auto& s : bad.surfaces) s.recall = 0.0;
  expect_error(bad, "needs recall to act beyond it");
}

// θ = 0 is plain Armstrong–Frederick recall, bit for bit: the cycles of the ten-surface
// example on the DEM path with each integrator, against answers written by the code before
// the threshold existed (tests/data/threshold_zero_reference.csv, 17 significant digits).
TEST(RecallThreshold, ZeroIsTodaysModelBitForBit) {
  const auto m =
      sp::load_model(std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/model_10_surfaces.toml");
  ASSERT_FALSE(m.recall_threshold.on());
  std::ifstream in(std::string(SHAKEDOWN_SOURCE_DIR) + "/tests/data/threshold_zero_reference.csv");
  ASSERT_TRUE(in) << "tests/data/threshold_zero_reference.csv";
  std::string line;
  std::getline(in, line);  // header: integrator,amplitude,cycle,gamma,loop_dissipation
  int compared = 0;
  std::string current;
  double amplitude = 0.0;
  sp::Response r;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string integrator, field;
    std::getline(row, integrator, ',');
    std::getline(row, field, ',');
    const double a = std::stod(field);
    std::getline(row, field, ',');
    const int cycle = std::stoi(field);
    if (integrator != current || a != amplitude) {
      current = integrator;
      amplitude = a;
      r = sp::simulate(m, sp::cyclic_biaxial_path(kP0, a, 1000.0, 20),
                       options(sp::parse_integrator(integrator)));
      ASSERT_TRUE(r.complete()) << r.message;
    }
    for (const char* name : {"gamma", "loop_dissipation"}) {
      std::getline(row, field, ',');
      char text[40];
      std::snprintf(text, sizeof text, "%.17g", r.cycles.values(name)[cycle - 1]);
      EXPECT_EQ(field, text) << integrator << " Δσ = " << a << " cycle " << cycle << " " << name;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 2 * 3 * 2 * 20);
}
