// Physics of the DEM step (dem/kernel/system.hpp, docs/physics.md §2): binary collisions against
// the damped oscillator, friction against impulse–momentum, energy conservation and the
// integrators' order, rolling without slip, stick–slip at the Coulomb limit, momentum conservation,
// a prepared packing's stress, the energy ledger over load cycles, and reproducibility.
//
// Small systems are built directly in code: disks in a 100 × 100 box far from the walls, with
// σ_1 = σ_2 = 0 so that the walls never act, reduced units (k_n = ρ = 1) and an explicit dt
// chosen as a fraction of the contact period. Exceptions: the energy tests close a 10 × 10
// box with (immobile, 1e12-mass) walls to get many collisions, and the tests that need a
// prescribed kinematics use a million times heavier disks (heavy_scene, in SI units).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/table.hpp"
#include "dem/detail/contact_law.hpp"
#include "dem/detail/contact_model.hpp"
#include "dem/detail/system_step.hpp"
#include "dem/kernel/system.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"
#include "tests/test_support.hpp"

namespace shakedown::dem {
namespace {

constexpr double kBox = 100.0;

struct Disk {
  double x, y, r, vx = 0.0, vy = 0.0, w = 0.0;
};

/// A scene for hand-built systems: reduced units, the given law and integrator, the
/// paper's defaults otherwise (each test sets what it needs).
Scene small_scene(NormalLaw law, IntegratorKind integrator) {
  Scene scene;
  scene.contact.normal_law = law;
  scene.integration.integrator = integrator;
  return scene;
}

/// A system of the given disks in a kBox × kBox box with zero applied wall stress.
/// `ax`, `ay` are optional initial accelerations (so that a collision that starts at t = 0
/// with a non-zero damping force starts consistently).
System make_system(const Scene& scene, const std::vector<Disk>& disks, double dt,
                   const std::vector<double>& ax = {}, const std::vector<double>& ay = {},
                   double box = kBox) {
  validate(scene);
  Particles p;
  for (const Disk& d : disks) {
    p.x.push_back(d.x);
    p.y.push_back(d.y);
    p.radius.push_back(d.r);
    p.vx.push_back(d.vx);
    p.vy.push_back(d.vy);
    p.w.push_back(d.w);
  }
  const std::size_t n = disks.size();
  p.ax = ax.empty() ? std::vector<double>(n, 0.0) : ax;
  p.ay = ay.empty() ? std::vector<double>(n, 0.0) : ay;
  System system(scene, std::move(p), box, box, dt);
  system.sigma1_of_t = [](double) { return 0.0; };
  system.sigma2_of_t = [](double) { return 0.0; };
  return system;
}

/// Disks a million times heavier than in reduced units, for tests whose kinematics must not
/// change under the contact forces. Reduced units fix ρ = 1, so this scene is in SI units
/// (the numbers are the same: λ = 1 m, k_n = 1 Pa, ρ = 1e6 kg/m³).
Scene heavy_scene(NormalLaw law, IntegratorKind integrator) {
  Scene scene = small_scene(law, integrator);
  scene.units = UnitSystem::si;
  scene.grains.density = 1e6;
  return scene;
}

double mass_of(const Scene& scene, double r) {
  return scene.grains.density * M_PI * r * r;
}

/// Centre distance and normal n (from disk 1 to disk 0) of the first two disks.
struct Geometry {
  double s, nx, ny;
};
Geometry geometry(const System& system) {
  const Particles& p = system.particles();
  const double rx = p.x[0] - p.x[1], ry = p.y[0] - p.y[1];
  const double s = std::hypot(rx, ry);
  return {s, rx / s, ry / s};
}

/// Normal and tangential components of the relative contact velocity of disks 0 and 1,
/// v_c = v_0 − v_1 − (r_0 ω_0 + r_1 ω_1) λ t with t = z × n (docs/physics.md §2.1) and the lever
/// factor λ = s/(r_0 + r_1) of dem/kernel/system.cpp (contact point on the branch vector).
struct ContactVelocity {
  double vn, vt;
};
ContactVelocity contact_velocity(const System& system) {
  const Particles& p = system.particles();
  const Geometry g = geometry(system);
  const double tx = -g.ny, ty = g.nx;
  const double spin =
      (p.radius[0] * p.w[0] + p.radius[1] * p.w[1]) * g.s / (p.radius[0] + p.radius[1]);
  const double vx = p.vx[0] - p.vx[1] - spin * tx, vy = p.vy[0] - p.vy[1] - spin * ty;
  return {vx * g.nx + vy * g.ny, vx * tx + vy * ty};
}

const char* name_of(IntegratorKind integrator) {
  return integrator == IntegratorKind::gear5 ? "gear5" : "velocity_verlet";
}

// ---------------------------------------------------------------------------------------
// a. Head-on collision, linear law, no friction.
//
// The overlap δ = a + b − s of a pair obeys m_ij δ'' = −f_n with f_n = k_n δ + ν m_ij δ'
// (the damping acts on v_n = −δ'), i.e. δ'' + ν δ' + ω_0² δ = 0, ω_0² = k_n/m_ij. From δ = 0,
// δ' = u at t = 0: δ = (u/ω_d) e^{−νt/2} sin ω_d t, ω_d = √(ω_0² − ν²/4). With attraction
// allowed the contact lasts until δ = 0 again, t_c = π/ω_d, and δ'(t_c) = −u e^{−ν t_c/2}:
//   e = exp(−ν t_c / 2) = exp(−π ν / (2 ω_d)).
// With the total force clipped at 0 the force vanishes first, when ω_0² δ + ν δ' = 0, i.e.
// tan ω_d t = −ν ω_d/(ω_0² − ν²/2), at t_f = [π − atan(ν ω_d/(ω_0² − ν²/2))]/ω_d < t_c; the
// disks then separate at the constant velocity δ'(t_f), whose magnitude exceeds u e^{−ν t_c/2}
// because the attractive part of the damping no longer brakes them; the overlap lasts until
// t_f + δ(t_f)/|δ'(t_f)|.
// ---------------------------------------------------------------------------------------

struct HeadOn {
  double k_n = 1.0, nu = 0.2, r = 1.0, u = 1e-3;  // u: approach speed
  double m_ij() const { return 0.5 * M_PI * r * r; }
  double omega0() const { return std::sqrt(k_n / m_ij()); }
  double omega_d() const { return std::sqrt(k_n / m_ij() - 0.25 * nu * nu); }
  double period() const { return 2 * M_PI / omega0(); }
};

struct CollisionMeasure {
  double overlap_time = 0.0;  ///< time with δ > 0, exit interpolated linearly
  double force_time = 0.0;    ///< time with an unclipped repulsive total force
  double restitution = 0.0;   ///< −v_n after / v_n before
  std::int64_t steps = 0;
};

CollisionMeasure simulate_head_on(const HeadOn& c, IntegratorKind integrator, bool attraction,
                                  double dt) {
  Scene scene = small_scene(NormalLaw::linear, integrator);
  scene.contact.k_n = c.k_n;
  scene.contact.k_t = 0.0;
  scene.contact.friction = 0.0;
  scene.contact.damping_rate = c.nu;
  scene.contact.allow_attraction = attraction;
  // Touching exactly at t = 0 (s = 2 is exact), approaching at u. Disk 0 is `first`, so
  // n = (x_0 − x_1)/s = (−1, 0). At t = 0 the damping force ν m_ij u already acts (δ = 0,
  // δ' = u): the initial accelerations say so, otherwise the integrators would miss an
  // impulse of order ν m_ij u dt.
  const double m = mass_of(scene, c.r), f0 = c.nu * c.m_ij() * c.u;
  System system =
      make_system(scene, {{50.0 - c.r, 50.0, c.r, 0.5 * c.u}, {50.0 + c.r, 50.0, c.r, -0.5 * c.u}},
                  dt, {-f0 / m, f0 / m}, {0.0, 0.0});
  const double reach = 2 * c.r, damping = c.nu * c.m_ij();
  CollisionMeasure out;
  double s_prev = reach, f_prev = f0, t_prev = 0.0;
  bool exited = false, force_ended = false;
  while (!exited) {
    system.advance(1);
    ++out.steps;
    const double s = geometry(system).s, t = system.time();
    const double f = c.k_n * (reach - s) - damping * contact_velocity(system).vn;
    if (!force_ended && f <= 0.0) {  // zero of the unclipped total force, linear in between
      out.force_time = t_prev + (t - t_prev) * f_prev / (f_prev - f);
      force_ended = true;
    }
    if (s >= reach) {
      out.overlap_time = t_prev + (t - t_prev) * (reach - s_prev) / (s - s_prev);
      exited = true;
    }
    s_prev = s;
    f_prev = f;
    t_prev = t;
    if (out.steps > 100000) break;
  }
  // Let Gear's higher derivatives, excited by the end of the contact, relax in free flight.
  system.advance(200);
  out.restitution = contact_velocity(system).vn / c.u;
  return out;
}

/// Independent reference for the clipped law: RK4 of δ'' = −max(ω_0² δ + ν δ', 0) with 20 000
/// steps per contact (error ~ (h ω)⁴ ≈ 1e-17 in the smooth part; the kink at the clipping
/// point costs O(h²) ≈ 1e-8 relative). Returns overlap time, force time and restitution.
CollisionMeasure integrate_clipped_ode(const HeadOn& c) {
  const double w2 = c.k_n / c.m_ij(), nu = c.nu;
  const double h = M_PI / c.omega_d() / 20000;
  auto accel = [&](double d, double v) { return -std::max(w2 * d + nu * v, 0.0); };
  double d = 0.0, v = c.u, t = 0.0;
  CollisionMeasure out;
  bool force_ended = false;
  while (true) {
    const double k1d = v, k1v = accel(d, v);
    const double k2d = v + 0.5 * h * k1v, k2v = accel(d + 0.5 * h * k1d, v + 0.5 * h * k1v);
    const double k3d = v + 0.5 * h * k2v, k3v = accel(d + 0.5 * h * k2d, v + 0.5 * h * k2v);
    const double k4d = v + h * k3v, k4v = accel(d + h * k3d, v + h * k3v);
    const double f_old = w2 * d + nu * v;
    const double d_new = d + h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d);
    const double v_new = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    const double f_new = w2 * d_new + nu * v_new;
    if (!force_ended && f_new <= 0.0) {
      out.force_time = t + h * f_old / (f_old - f_new);
      force_ended = true;
    }
    if (d_new <= 0.0) {
      out.overlap_time = t + h * d / (d - d_new);
      out.restitution = -v_new / c.u;
      return out;
    }
    d = d_new;
    v = v_new;
    t += h;
  }
}

class HeadOnCollision : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(HeadOnCollision, RestitutionAndContactTimeOfTheDampedOscillator) {
  const HeadOn c;
  const double t_c = M_PI / c.omega_d();
  const double e = std::exp(-0.5 * c.nu * t_c);
  for (double factor : {2e-3, 1e-3}) {
    const double dt = factor * c.period();
    const CollisionMeasure m = simulate_head_on(c, GetParam(), true, dt);
    // Contact time: the contact starts exactly at t = 0 and the force is smooth inside, so
    // the only errors are the integrators' phase error (Verlet: (ω dt)²/24 relative, ≤ 7e-6
    // here; Gear smaller) and the linear interpolation of s(t) at the exit, O((ω dt)²).
    // Measured: −1.3e-5 and −3e-6 (Verlet), −3e-6 and −1e-6 (Gear), against t_c = 3.97. The
    // bound 0.1 dt is far below the dt resolution a step count would give.
    EXPECT_NEAR(m.overlap_time, t_c, 0.1 * dt) << name_of(GetParam()) << " dt/T = " << factor;
    // Restitution: at the exit the damping force jumps from −ν m_ij v_exit to 0 between two
    // steps, so up to one step of it, an impulse ν m_ij v_exit dt, is misplaced: a relative
    // velocity error of at most ν dt e. (The start is exact, and elsewhere the force is
    // smooth and the errors are O(dt²).) Measured e − e_exact = +1.0e-3 and +5.0e-4 for
    // both integrators (e = 0.672), about half the bound, first order as predicted.
    EXPECT_NEAR(m.restitution, e, c.nu * dt * e) << name_of(GetParam()) << " dt/T = " << factor;
    RecordProperty(std::string("restitution_error_") + std::to_string(factor),
                   std::to_string(m.restitution - e));
    RecordProperty(std::string("contact_time_error_") + std::to_string(factor),
                   std::to_string(m.overlap_time - t_c));
  }
}

TEST_P(HeadOnCollision, WithoutAttractionTheForceEndsEarlierAndTheReboundIsFaster) {
  const HeadOn c;
  const double t_c = M_PI / c.omega_d();
  const double e_attractive = std::exp(-0.5 * c.nu * t_c);
  const CollisionMeasure ode = integrate_clipped_ode(c);
  // The RK4 reference against the closed-form time at which the force vanishes.
  const double w2 = c.k_n / c.m_ij(), wd = c.omega_d();
  const double t_f = (M_PI - std::atan(c.nu * wd / (w2 - 0.5 * c.nu * c.nu))) / wd;
  ASSERT_NEAR(ode.force_time, t_f, 1e-6 * t_f);
  // The direction of the effect.
  EXPECT_LT(ode.force_time, t_c);
  EXPECT_GT(ode.overlap_time, ode.force_time);
  EXPECT_GT(ode.restitution, e_attractive);

  const double dt = 1e-3 * c.period();
  const CollisionMeasure m = simulate_head_on(c, GetParam(), false, dt);
  EXPECT_LT(m.force_time, t_c);
  EXPECT_GT(m.restitution, e_attractive);
  // Here the total force is continuous (it only has a kink where the clip starts), so the
  // scheme's errors are O((ω dt)²) ≈ 4e-5 relative, with no O(ν dt) term; asserted (ω dt)²
  // (measured 1e-6 Verlet, 3e-6 Gear; e = 0.6941 against 0.672 with attraction).
  // The force time is found from the unclipped force after each step, interpolated
  // linearly; its error is O(dt²) too, asserted 0.1 dt.
  const double omega_dt = c.omega0() * dt;
  EXPECT_NEAR(m.restitution, ode.restitution, omega_dt * omega_dt) << name_of(GetParam());
  EXPECT_NEAR(m.force_time, ode.force_time, 0.1 * dt) << name_of(GetParam());
  EXPECT_NEAR(m.overlap_time, ode.overlap_time, 0.1 * dt) << name_of(GetParam());
  RecordProperty("restitution_clipped", std::to_string(m.restitution));
  RecordProperty("restitution_clipped_ode", std::to_string(ode.restitution));
}

INSTANTIATE_TEST_SUITE_P(Integrators, HeadOnCollision,
                         ::testing::Values(IntegratorKind::velocity_verlet, IntegratorKind::gear5),
                         [](const auto& info) { return std::string(name_of(info.param)); });

// ---------------------------------------------------------------------------------------
// b. Oblique collision with friction, no damping, linear law: impulse–momentum.
//
// Disk 0 (radius r_0) hits disk 1 (r_1) with relative velocity (u, V): normal approach u,
// tangential contact velocity v_t0 = −V (t = z × n = (0, −1) for n = (−1, 0)). For the
// contact point the tangential "mass" is m_t = m_ij/3, because 1/m_t = 1/m_0 + 1/m_1 +
// r_0²/I_0 + r_1²/I_1 and r²/I = 2/m for a disk. Normal impulse J_n = 2 m_ij u (ν = 0: e = 1).
//   Sticking, k_t = k_n/3: the tangential oscillator ξ'' = −(k_t/m_t) ξ has ω_t = √(3 k_t/m_ij)
//     = ω_n, so ξ = v_t0 sin(ω t)/ω returns to zero exactly when the contact opens (t = π/ω):
//     v_t → −v_t0, J_t = −2 m_t v_t0. The spring stays below the cap throughout iff
//     k_t |ξ| ≤ μ k_n δ, i.e. |v_t0| ≤ 3 μ u (both follow sin ω t), so with μ = 1, V = u it
//     sticks with a margin of 3.
//   Sliding, μ = 0.1, k_t = k_n, V = u: the trial spring outruns the cap from the first step
//     (k_t |v_t| ≫ μ k_n u) and v_t changes by 3 μ J_n/m_ij = 0.6 u < u, so it never sticks:
//     f_t = −μ f_n sign(v_t0) at every step, J_t = −μ J_n sign(v_t0).
// Then Δv_0 = (J_n n + J_t t)/m_0, Δv_1 = −(J_n n + J_t t)/m_1, Δω_i = −r_i J_t/I_i.
// ---------------------------------------------------------------------------------------

struct Oblique {
  double r0 = 1.0, r1 = 0.7, u = 1e-6, V = 1e-6;
};

struct ObliqueOutcome {
  double vx0, vy0, vx1, vy1, w0, w1;
  std::int64_t contact_steps = 0, sliding_steps = 0;
  double kinetic_before = 0.0, kinetic_after = 0.0, frictional = 0.0;
};

ObliqueOutcome simulate_oblique(const Oblique& c, const Scene& scene, double dt) {
  // Near the origin so that positions carry small rounding errors relative to the
  // overlaps (δ_max ≈ u/ω ≈ 1e-6): ulp(4.7) / 1e-6 ≈ 1e-9.
  System system =
      make_system(scene, {{3.0, 3.0, c.r0, c.u, c.V}, {3.0 + c.r0 + c.r1, 3.0, c.r1}}, dt);
  ObliqueOutcome out;
  out.kinetic_before = system.kinetic_energy();
  bool touched = false;
  for (int step = 0; step < 1000000; ++step) {
    system.advance(1);
    if (system.counters().contacts > 0) {
      touched = true;
      ++out.contact_steps;
      out.sliding_steps += system.counters().sliding;
    } else if (touched) {
      break;
    }
  }
  system.advance(200);  // free flight: let Gear's derivatives settle
  const Particles& p = system.particles();
  out.vx0 = p.vx[0];
  out.vy0 = p.vy[0];
  out.vx1 = p.vx[1];
  out.vy1 = p.vy[1];
  out.w0 = p.w[0];
  out.w1 = p.w[1];
  out.kinetic_after = system.kinetic_energy();
  out.frictional = system.ledger().frictional_dissipation;
  return out;
}

/// Final velocities from impulse–momentum with normal n = (−1, 0), tangent t = (0, −1).
ObliqueOutcome impulse_momentum(const Oblique& c, const Scene& scene, double j_n, double j_t) {
  const double m0 = mass_of(scene, c.r0), m1 = mass_of(scene, c.r1);
  const double i0 = 0.5 * m0 * c.r0 * c.r0, i1 = 0.5 * m1 * c.r1 * c.r1;
  const double jx = -j_n, jy = -j_t;  // J_n n + J_t t
  ObliqueOutcome out;
  out.vx0 = c.u + jx / m0;
  out.vy0 = c.V + jy / m0;
  out.vx1 = -jx / m1;
  out.vy1 = -jy / m1;
  out.w0 = -c.r0 * j_t / i0;
  out.w1 = -c.r1 * j_t / i1;
  return out;
}

/// The six final velocities agree to `tol` (spins times radius: contact-point velocities,
/// comparable with the centre velocities).
void expect_same_velocities(const ObliqueOutcome& got, const ObliqueOutcome& want, const Oblique& c,
                            double tol, const std::string& what) {
  EXPECT_NEAR(got.vx0, want.vx0, tol) << what;
  EXPECT_NEAR(got.vy0, want.vy0, tol) << what;
  EXPECT_NEAR(got.vx1, want.vx1, tol) << what;
  EXPECT_NEAR(got.vy1, want.vy1, tol) << what;
  EXPECT_NEAR(got.w0 * c.r0, want.w0 * c.r0, tol) << what;
  EXPECT_NEAR(got.w1 * c.r1, want.w1 * c.r1, tol) << what;
}

class ObliqueCollision : public ::testing::TestWithParam<IntegratorKind> {
 protected:
  /// Sticking: k_t = k_n/3, μ = 1 (see above).
  static Scene sticking_scene() {
    Scene scene = small_scene(NormalLaw::linear, GetParam());
    scene.contact.k_n = 1.0;
    scene.contact.k_t = 1.0 / 3.0;
    scene.contact.friction = 1.0;
    scene.contact.damping_rate = 0.0;
    return scene;
  }
  /// Sliding: k_t = k_n, μ = 0.1.
  static Scene sliding_scene() {
    Scene scene = sticking_scene();
    scene.contact.k_t = 1.0;
    scene.contact.friction = 0.1;
    return scene;
  }
  static double omega_n(const Scene& scene, const Oblique& c) {
    const double m0 = mass_of(scene, c.r0), m1 = mass_of(scene, c.r1);
    return std::sqrt(scene.contact.k_n * (m0 + m1) / (m0 * m1));
  }
  static ObliqueOutcome sticking_reference(const Scene& scene, const Oblique& c) {
    const double m0 = mass_of(scene, c.r0), m1 = mass_of(scene, c.r1), m_ij = m0 * m1 / (m0 + m1);
    const double v_t0 = -c.V;
    return impulse_momentum(c, scene, 2 * m_ij * c.u, -2 * (m_ij / 3) * v_t0);
  }
};

TEST_P(ObliqueCollision, StickingSpringReversesTheTangentialContactVelocity) {
  const Oblique c;
  const Scene scene = sticking_scene();
  const double omega = omega_n(scene, c);
  const ObliqueOutcome want = sticking_reference(scene, c);
  double previous_error = 0.0;
  for (double factor : {2e-3, 1e-3}) {
    const double dt = factor * 2 * M_PI / omega;
    const ObliqueOutcome got = simulate_oblique(c, scene, dt);
    EXPECT_EQ(got.sliding_steps, 0);
    // Both oscillators have the same frequency, so both return to zero together. The normal
    // motion is integrated to O((ω dt)²), but the spring ξ is advanced with the end-of-step
    // velocity, ξ += v_t(t + dt) dt (system.cpp), a first-order rule: ξ runs ahead of ∫ v_t
    // by (dt/2)(v_t − v_t0), which acts like a tangential damping k_t dt/2 and costs
    // O(ω dt) of the tangential rebound (measured 0.09–0.35 ω dt u on the six velocities, the
    // same for both integrators). Asserted: ω dt u, and first-order convergence.
    // TangentialSpringIsSecondOrderAccurate below asserts what a consistent ξ would give.
    const double omega_dt = omega * dt;
    expect_same_velocities(got, want, c, omega_dt * c.u,
                           std::string(name_of(GetParam())) + " dt/T = " + std::to_string(factor));
    const double error = std::abs(got.w1 - want.w1) * c.r1;
    if (previous_error > 1e-3 * omega_dt * c.u) {  // converges, at least at first order
      EXPECT_LT(error, 0.6 * previous_error);
    }
    previous_error = error;
    // Energy: the normal spring is elastic and the tangential one is released at ξ ≈ 0, so
    // only the first-order spring error above dissipates: measured 0.085 ω dt of the kinetic
    // energy; asserted ω dt.
    EXPECT_NEAR(got.kinetic_after, got.kinetic_before, omega_dt * got.kinetic_before);
    EXPECT_LT(got.frictional, omega_dt * omega_dt * got.kinetic_before);
    RecordProperty("sticking_w1_error_over_u_" + std::to_string(factor),
                   std::to_string(error / c.u));
    RecordProperty("sticking_energy_loss_" + std::to_string(factor),
                   std::to_string(1 - got.kinetic_after / got.kinetic_before));
  }
}

TEST_P(ObliqueCollision, TangentialSpringIsSecondOrderAccurate) {
  // With ξ equal to the relative tangential displacement of the contact points over the step
  // (velocity Verlet: dt · v_t at the half step), the sticking rebound is as accurate as the
  // normal one, O((ω dt)²), and the sliding ledger books exactly the kinetic energy lost.
  const Oblique c;
  for (const Scene& scene : {sticking_scene(), sliding_scene()}) {
    const bool sticking = scene.contact.friction == 1.0;
    const double omega = omega_n(scene, c);
    const double dt = 1e-3 * 2 * M_PI / omega, omega_dt = omega * dt;
    const ObliqueOutcome got = simulate_oblique(c, scene, dt);
    if (sticking) {
      expect_same_velocities(got, sticking_reference(scene, c), c, omega_dt * omega_dt * c.u,
                             name_of(GetParam()));
      EXPECT_NEAR(got.kinetic_after, got.kinetic_before, omega_dt * omega_dt * got.kinetic_before);
    } else {
      const double loss = got.kinetic_before - got.kinetic_after;
      EXPECT_NEAR(got.frictional, loss, 4 * omega_dt * omega_dt * loss);
    }
  }
}

TEST_P(ObliqueCollision, SlidingContactTransfersMuTimesTheNormalImpulse) {
  const Oblique c;
  const Scene scene = sliding_scene();
  const double mu = scene.contact.friction;
  const double m0 = mass_of(scene, c.r0), m1 = mass_of(scene, c.r1), m_ij = m0 * m1 / (m0 + m1);
  const double omega = omega_n(scene, c);
  const double v_t0 = -c.V, j_n = 2 * m_ij * c.u;
  const ObliqueOutcome want = impulse_momentum(c, scene, j_n, -mu * j_n * std::copysign(1.0, v_t0));
  for (double factor : {2e-3, 1e-3}) {
    const double dt = factor * 2 * M_PI / omega;
    const ObliqueOutcome got = simulate_oblique(c, scene, dt);
    // Sliding at every contact step (the reference assumes it).
    EXPECT_GT(got.contact_steps, 100);
    EXPECT_EQ(got.sliding_steps, got.contact_steps);
    // f_t = −μ f_n at every step, so J_t = −μ J_n holds for the discrete sums as well; what is
    // left are the O((ω dt)²) errors of the normal rebound and the O(δ/r) ≈ 1e-6 rotation of n.
    const double omega_dt = omega * dt;
    expect_same_velocities(got, want, c, omega_dt * omega_dt * c.u,
                           std::string(name_of(GetParam())) + " dt/T = " + std::to_string(factor));
    // The kinetic energy lost is the Coulomb work μ ∫ f_n |v_t| dt, which the ledger books as
    // frictional dissipation (ν = 0; the spring is released at f_n → 0, i.e. ξ → 0). The
    // ledger prices each step's slip with the end-of-step velocity while the disks move with
    // the mid-step one (the same first-order rule as the spring), an O(ω dt) relative error:
    // measured −0.17 ω dt; asserted ω dt. (Second order: TangentialSpringIsSecondOrderAccurate.)
    const double loss = got.kinetic_before - got.kinetic_after;
    EXPECT_GT(loss, 0.0);
    EXPECT_NEAR(got.frictional, loss, omega_dt * loss);
    RecordProperty("sliding_ledger_error_" + std::to_string(factor),
                   std::to_string((got.frictional - loss) / loss));
  }
}

INSTANTIATE_TEST_SUITE_P(Integrators, ObliqueCollision,
                         ::testing::Values(IntegratorKind::velocity_verlet, IntegratorKind::gear5),
                         [](const auto& info) { return std::string(name_of(info.param)); });

// ---------------------------------------------------------------------------------------
// c. Energy conservation without damping and friction, and the integrators' order.
//
// With ν = 0 and k_t = 0 the total energy, kinetic + elastic (contacts and walls), is
// conserved by the equations of motion; the integrators conserve it up to an error that
// vanishes with dt. We take the largest |E(t) − E(0)|/E(0) over all steps of a run. The
// walls have a huge mass (1e12) so that they stay put although σ = 0: their springs k_n δ
// then close the box elastically, and their kinetic energy is counted too.
//   * "gas": eight disks (radii 0.8…1.2) bouncing in a 10 × 10 box for 400 time units
//     (~60 contact periods, 50–70 disk–disk collisions plus wall hits). The motion is
//     chaotic, so runs at dt and dt/2 follow different collision sequences; Verlet's
//     maximum error is a statistic of the in-contact deviation of its shadow energy,
//     O((ω dt)²), and does not care; Gear's accumulates per-collision jumps and does.
//   * "chain": four disks on a line between the left and right walls, head-on collisions
//     only (33 of them in 400 time units, the same sequence at every dt): a clean order
//     measurement for both integrators.
// ---------------------------------------------------------------------------------------

struct EnergyRun {
  double max_error = 0.0;  ///< max over steps of |E − E0| / E0
  std::int64_t collisions = 0;
};

/// Shortest contact period of the disks below, from the stiffest pair and wall contact.
double shortest_period(const Scene& scene, const std::vector<Disk>& disks) {
  double omega2 = 0.0;
  for (std::size_t i = 0; i < disks.size(); ++i) {
    const double mi = mass_of(scene, disks[i].r);
    omega2 = std::max(omega2, scene.contact.k_n / mi);  // wall
    for (std::size_t j = i + 1; j < disks.size(); ++j) {
      const double mj = mass_of(scene, disks[j].r), m_ij = mi * mj / (mi + mj);
      const bool area = scene.contact.normal_law == NormalLaw::overlap_area;
      omega2 = std::max(
          omega2, max_normal_stiffness(area, scene.contact.k_n, disks[i].r, disks[j].r) / m_ij);
    }
  }
  return 2 * M_PI / std::sqrt(omega2);
}

std::vector<Disk> gas_disks() {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> radius(0.8, 1.2), angle(0.0, 2 * M_PI), speed(0.05, 0.1);
  std::vector<Disk> disks;
  for (int k = 0; k < 8; ++k) {
    const double x = 1.7 + 3.3 * (k % 3), y = 1.7 + 3.3 * (k / 3);
    const double phi = angle(rng), v = speed(rng);
    disks.push_back({x, y, radius(rng), v * std::cos(phi), v * std::sin(phi)});
  }
  return disks;
}

std::vector<Disk> chain_disks() {
  const double radii[] = {1.0, 0.8, 1.2, 0.9}, speeds[] = {0.1, -0.05, 0.07, -0.08};
  std::vector<Disk> disks;
  for (int k = 0; k < 4; ++k) disks.push_back({1.5 + 2.5 * k, 5.0, radii[k], speeds[k]});
  return disks;
}

Scene conservative_scene(NormalLaw law, IntegratorKind integrator) {
  Scene scene = small_scene(law, integrator);
  scene.contact.k_t = 0.0;
  scene.contact.friction = 0.0;
  scene.contact.damping_rate = 0.0;
  scene.walls.mass = 1e12;
  return scene;
}

EnergyRun run_energy(const Scene& scene, const std::vector<Disk>& disks, double box, double factor,
                     double duration = 400.0) {
  const double dt = factor * shortest_period(scene, disks);
  System system = make_system(scene, disks, dt, {}, {}, box);
  const double e0 = system.kinetic_energy() + system.elastic_energy();
  EnergyRun out;
  const auto steps = static_cast<std::int64_t>(std::llround(duration / dt));
  system.advance(steps, [&] {
    const double e = system.kinetic_energy() + system.elastic_energy();
    out.max_error = std::max(out.max_error, std::abs(e - e0) / e0);
    return true;
  });
  out.collisions = system.counters().made;
  return out;
}

const char* law_name(NormalLaw law) {
  return law == NormalLaw::linear ? "linear" : "area";
}

TEST(EnergyConservation, VelocityVerletIsSecondOrderInAGas) {
  for (NormalLaw law : {NormalLaw::linear, NormalLaw::overlap_area}) {
    const Scene scene = conservative_scene(law, IntegratorKind::velocity_verlet);
    const EnergyRun coarse = run_energy(scene, gas_disks(), 10.0, 0.02);
    const EnergyRun fine = run_energy(scene, gas_disks(), 10.0, 0.01);
    EXPECT_GT(coarse.collisions, 40);  // "many collisions"
    // Measured orders 2.05 (linear), 2.00 (overlap area); at other dt pairs 2.0–2.2 (and
    // 2.5–2.7 between factors 0.04 and 0.02, before the asymptotic regime). Asserted 2 ± 0.25.
    const double order = std::log2(coarse.max_error / fine.max_error);
    EXPECT_NEAR(order, 2.0, 0.25) << law_name(law);
    // And its size: (ω dt)² ≈ 0.016 at factor 0.02 times an O(1) constant (measured 0.1–0.13).
    const double omega_dt = 2 * M_PI * 0.02;
    EXPECT_LT(coarse.max_error, 0.5 * omega_dt * omega_dt) << law_name(law);
    RecordProperty(std::string("verlet_gas_") + law_name(law),
                   std::to_string(coarse.max_error) + " " + std::to_string(fine.max_error) +
                       " order " + std::to_string(order));
  }
}

TEST(EnergyConservation, BothIntegratorsAreSecondOrderAtContactKinks) {
  // Gear's corrector is fifth order only for smooth forces. The contact force has a kink
  // where a contact opens or closes (f ∝ δ^{3/2} for the overlap-area law: f'' is singular
  // there), so the trajectory error per collision, and with it the energy error, is O(dt²)
  // for both integrators. Measured on the chain (overlap-area law): Gear 4.93e-4 → 1.23e-4
  // (order 2.00), Verlet 5.52e-4 → 1.33e-4 (2.06) between factors 0.01 and 0.005 — about
  // the same error at the same dt, while a Gear step costs more. Asserted: order in [1.7, 2.5]
  // for both. Gear's weak anti-damping of undamped contacts, 0.073 (ω dt)^8 per step, is
  // ~1e-12 per contact step at factor 0.01: negligible over the ~5000 contact steps.
  for (IntegratorKind integrator : {IntegratorKind::gear5, IntegratorKind::velocity_verlet}) {
    const Scene scene = conservative_scene(NormalLaw::overlap_area, integrator);
    const EnergyRun coarse = run_energy(scene, chain_disks(), 11.5, 0.01);
    const EnergyRun fine = run_energy(scene, chain_disks(), 11.5, 0.005);
    EXPECT_EQ(coarse.collisions, fine.collisions) << "the chain's collision sequence changed";
    EXPECT_GT(coarse.collisions, 20);
    const double order = std::log2(coarse.max_error / fine.max_error);
    EXPECT_GT(order, 1.7) << name_of(integrator);
    EXPECT_LT(order, 2.5) << name_of(integrator);
    // Size: below (ω dt)² ≈ 4e-3 at factor 0.01 (measured ~0.13 of it).
    const double omega_dt = 2 * M_PI * 0.01;
    EXPECT_LT(coarse.max_error, 0.5 * omega_dt * omega_dt) << name_of(integrator);
    RecordProperty(std::string("chain_") + name_of(integrator),
                   std::to_string(coarse.max_error) + " " + std::to_string(fine.max_error) +
                       " order " + std::to_string(order));
  }
}

TEST(EnergyConservation, Gear5InAGasIsBoundedByTheSameScale) {
  // In the chaotic gas Gear's maximum error jumps with the collision sequence (measured at
  // factors 0.04…0.0025: 1.1e-2, 3.4e-3, 3.2e-4, 7.2e-5, 4.1e-5 for the linear law), so no
  // clean order; it stays below (ω dt)²/2 like Verlet's.
  for (NormalLaw law : {NormalLaw::linear, NormalLaw::overlap_area}) {
    const Scene scene = conservative_scene(law, IntegratorKind::gear5);
    for (double factor : {0.02, 0.01}) {
      const EnergyRun run = run_energy(scene, gas_disks(), 10.0, factor);
      const double omega_dt = 2 * M_PI * factor;
      EXPECT_LT(run.max_error, 0.5 * omega_dt * omega_dt) << law_name(law) << " " << factor;
      RecordProperty(std::string("gear_gas_") + law_name(law) + "_" + std::to_string(factor),
                     std::to_string(run.max_error));
    }
  }
}

// ---------------------------------------------------------------------------------------
// d. Gears: with r_0 ω_0 = −r_1 ω_1 and no centre velocity the contact points move together,
// v_c · t = 0, so the spring never stretches and the spins never change; with
// r_0 ω_0 = +r_1 ω_1 the contact points slip at 2 r_0 ω_0 and friction brakes both spins.
// The disks are made very heavy (ρ = 1e6, heavy_scene) so that the normal force (f_n ~ 1e-5) leaves
// the overlap unchanged over the test (displacement ~ f_n t²/m ~ 1e-8 ≪ δ = 1e-3): the kinematics
// is prescribed. The line of centres is oblique so that n and t are not axis-aligned.
// ---------------------------------------------------------------------------------------

System gear_pair(IntegratorKind integrator, double w1_sign, double damping_rate) {
  Scene scene = heavy_scene(NormalLaw::overlap_area, integrator);
  scene.contact.damping_rate = damping_rate;
  const double r0 = 1.0, r1 = 0.5, s = r0 + r1 - 1e-3, angle = 0.3;
  const double w0 = 0.01, w1 = w1_sign * r0 * w0 / r1;  // 0.5 × (±0.02) = ±0.01 exactly
  return make_system(scene,
                     {{50.0, 50.0, r0, 0.0, 0.0, w0},
                      {50.0 + s * std::cos(angle), 50.0 + s * std::sin(angle), r1, 0.0, 0.0, w1}},
                     0.05);
}

class Gears : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(Gears, RollingWithoutSlipKeepsTheSpringAtZero) {
  // ν on (the paper's 0.01): any tangential slip would also show up as a damping torque.
  System system = gear_pair(GetParam(), -1.0, 0.01);
  const double w0 = system.particles().w[0], w1 = system.particles().w[1];
  ASSERT_EQ(1.0 * w0 + 0.5 * w1, 0.0);
  for (int step = 0; step < 400; ++step) {
    system.advance(1);
    ASSERT_EQ(system.counters().contacts, 1);
    EXPECT_EQ(system.counters().sliding, 0);
    // A slipping pair would stretch the spring by r_0 ω_0 dt = 5e-4 per step; rolling leaves
    // only the round-off of v_c · t, ~eps × |v_i − v_j| ~ 1e-26.
    EXPECT_LT(std::abs(system.pairs().xi[0]), 1e-12 * 1.0 * w0 * 0.05) << "step " << step;
  }
  EXPECT_LT(std::abs(contact_velocity(system).vt), 1e-15 * w0);
  // No torque: the spins are unchanged to round-off.
  EXPECT_NEAR(system.particles().w[0], w0, 1e-14 * std::abs(w0));
  EXPECT_NEAR(system.particles().w[1], w1, 1e-14 * std::abs(w1));
}

TEST_P(Gears, CoRotatingDisksSlipAndFrictionBrakesBothSpins) {
  // ν = 0 so that the tangential force is the Coulomb force alone.
  System system = gear_pair(GetParam(), +1.0, 0.0);
  const Scene& scene = system.scene();
  const double w0 = system.particles().w[0], w1 = system.particles().w[1];
  const double r0 = 1.0, r1 = 0.5;
  // v_c · t = −(r_0 ω_0 + r_1 ω_1) = −0.02: the spring would reach the cap μ f_n/k_t ≈ 3.5e-6
  // after a fraction of the first step, so every step slides.
  EXPECT_NEAR(contact_velocity(system).vt, -(r0 * w0 + r1 * w1) * geometry(system).s / (r0 + r1),
              1e-15);
  const int steps = 100;
  double impulse = 0.0;  // ∫ f_t dt along t, on disk 0
  for (int step = 0; step < steps; ++step) {
    system.advance(1);
    const Geometry g = geometry(system);
    const double f_n = overlap_area_force(scene.contact.k_n, r0, r1, g.s);
    const double cap = scene.contact.friction * f_n;
    EXPECT_EQ(system.counters().sliding, 1) << "step " << step;
    // Slip in −t: the spring is clipped at the cap with the sign of the slip, and the force
    // on disk 0 is +μ f_n along t, opposing the slip.
    // Gear's corrector moves the disks after the force evaluation by (3/40) dt² Δa, which
    // changes our f_n by ~1e-11 relative: asserted 1e-9.
    EXPECT_NEAR(system.pairs().xi[0], -cap / scene.contact.k_t, 1e-9 * cap / scene.contact.k_t);
    // The tangential force of the current state is the capped spring (ν = 0) and the
    // contact is flagged as sliding.
    const double lever = g.s / (r0 + r1);
    const ContactForce force = system.contact_force(0);
    EXPECT_NEAR(force.tangential, cap, 1e-9 * cap);
    EXPECT_TRUE(force.sliding);
    impulse += cap * lever * system.dt();
  }
  // Torque −r_i λ f_t on both disks: both spins decrease by r_i ∫ λ f_t dt / I_i (f_n constant to
  // 1e-8 here, the integrators' weighting of the first step to one step in `steps`).
  const double i0 = 0.5 * mass_of(scene, r0) * r0 * r0, i1 = 0.5 * mass_of(scene, r1) * r1 * r1;
  const double dw0 = system.particles().w[0] - w0, dw1 = system.particles().w[1] - w1;
  EXPECT_LT(dw0, 0.0);
  EXPECT_LT(dw1, 0.0);
  EXPECT_NEAR(dw0, -r0 * impulse / i0, 1.5 / steps * r0 * impulse / i0);
  EXPECT_NEAR(dw1, -r1 * impulse / i1, 1.5 / steps * r1 * impulse / i1);
}

INSTANTIATE_TEST_SUITE_P(Integrators, Gears,
                         ::testing::Values(IntegratorKind::velocity_verlet, IntegratorKind::gear5),
                         [](const auto& info) { return std::string(name_of(info.param)); });

// ---------------------------------------------------------------------------------------
// e. Stick below μ f_n, slide above. Two heavy disks (ρ = 1e6, linear law, ν = 0) overlap by
// δ ≈ 0.01; disk 0 moves along the tangent at V = 1e-3, disk 1 is at rest. The spring grows
// by |v_t| dt = 1e-4 per step, so f_t = −k_t ξ until k_t |ξ| reaches μ f_n (after ~30
// steps), then the contact slides with |f_t| = μ f_n and dissipates μ f_n |v_t| dt per step.
// Velocity Verlet, whose positions after a step are those the forces were computed at.
// ---------------------------------------------------------------------------------------

TEST(StickSlip, SpringBelowTheCoulombLimitThenSliding) {
  Scene scene = heavy_scene(NormalLaw::linear, IntegratorKind::velocity_verlet);
  scene.contact.damping_rate = 0.0;
  const double k_n = scene.contact.k_n, k_t = scene.contact.k_t, mu = scene.contact.friction;
  const double V = 1e-3, dt = 0.1;
  System system = make_system(scene, {{50.0, 50.0, 1.0, 0.0, V}, {51.99, 50.0, 1.0}}, dt);
  double xi_prev = 0.0, friction_prev = 0.0;
  int stick_steps = 0, slide_steps = 0;
  for (int step = 0; step < 60; ++step) {
    system.advance(1);
    const Geometry g = geometry(system);
    const double f_n = k_n * (2.0 - g.s);
    const double v_t = contact_velocity(system).vt;  // ≈ −V (t = (0, −1))
    const double trial = xi_prev + v_t * dt;
    const double xi = system.pairs().xi[0];
    const double f_t = system.contact_force(0).tangential;
    const bool should_slide = k_t * std::abs(trial) > mu * f_n;
    // Which velocity of the step (start, middle, end) advances ξ is the integrator's choice;
    // they differ by up to dt |a_t| ≈ dt · 6 μ f_n/m ≈ 2e-11, i.e. 2e-7 of V (a_t: tangential
    // acceleration of the contact point, 1/m_t = 3/m_ij = 6/m). Our v_t is the one after the
    // step; we allow 1e-6 relative for it, and skip a step that sits on the threshold within
    // that.
    if (std::abs(k_t * std::abs(trial) - mu * f_n) < 1e-6 * mu * f_n) continue;
    ASSERT_EQ(system.counters().contacts, 1);
    if (!should_slide) {
      ++stick_steps;
      EXPECT_EQ(system.counters().sliding, 0) << "step " << step;
      EXPECT_NEAR(xi, trial, 1e-6 * std::abs(trial)) << "step " << step;
      EXPECT_DOUBLE_EQ(f_t, -k_t * xi) << "step " << step;  // ν = 0: the spring alone
      EXPECT_LE(std::abs(f_t), mu * f_n);
      EXPECT_EQ(system.ledger().frictional_dissipation, 0.0);
      EXPECT_EQ(slide_steps, 0) << "stuck again after sliding";
    } else {
      ++slide_steps;
      EXPECT_EQ(system.counters().sliding, 1) << "step " << step;
      EXPECT_NEAR(std::abs(f_t), mu * f_n, 1e-12 * mu * f_n) << "step " << step;
      EXPECT_NEAR(xi, std::copysign(mu * f_n / k_t, v_t), 1e-12 * mu * f_n / k_t);
      // Coulomb dissipation of a sliding step = work of the mean spring force on the relative
      // displacement |v_t| dt minus the change of the stored ½ k_t ξ². As the disk slides
      // along, the overlap and with it the cap shrink (by ~1.5e-5 per step at the end), so
      // the spring also gives energy back to the slip: the dissipation exceeds μ f_n |v_t| dt
      // by up to 5e-4, which this balance accounts for. Tolerance: the 1e-6 allowed for our
      // v_t (above).
      if (slide_steps > 1) {
        const double increment = system.ledger().frictional_dissipation - friction_prev;
        const double mean_force = 0.5 * k_t * (std::abs(xi_prev) + std::abs(xi));
        const double work = mean_force * std::abs(v_t) * dt;
        const double stored = 0.5 * k_t * (xi * xi - xi_prev * xi_prev);
        EXPECT_NEAR(increment, work - stored, 1e-6 * work) << "step " << step;
        EXPECT_GT(increment, mu * f_n * std::abs(v_t) * dt);  // the shrinking cap adds to it
      }
    }
    xi_prev = xi;
    friction_prev = system.ledger().frictional_dissipation;
  }
  // 0.1 · 0.01 / 0.33 / 1e-4 ≈ 30 sticking steps, then sliding.
  EXPECT_NEAR(stick_steps, mu * k_n * 0.01 / k_t / (V * dt), 1.5);
  EXPECT_GT(slide_steps, 25);
}

// ---------------------------------------------------------------------------------------
// f. Momentum of an isolated pair: an oblique collision of spinning disks with friction and
// damping on, overlap-area law.
//   Linear momentum: the pair force enters both disks with opposite signs and both
//   integrators update velocities linearly in the accelerations, so Σ m v changes only by
//   round-off: per step ~eps × (Σ m |v| + |f| dt), ≲ 1e-15 relative; over 2000 steps
//   asserted 1e-12 of Σ m |v|.
//   Angular momentum about the origin, L = Σ [m (x v_y − y v_x) + I ω]: the pair force at
//   the contact exerts the orbital torque s f_t (about the origin, summed over the pair), the
//   spin torques are −r_i f_t − r_j f_t, so dL/dt = f_t (s − r_i − r_j) = −f_t δ. It vanishes
//   for central forces (no friction, no damping), where velocity Verlet conserves L exactly
//   (its kick–drift–kick preserves x × v for central pair forces): round-off, ~eps × |L| per
//   step, asserted 1e-12 |L| over 2000 steps. With friction the torque lever r_i that
//   docs/physics.md §2.1 prescribes leaves −f_t δ: see AngularMomentumWithFriction.
// ---------------------------------------------------------------------------------------

struct Momenta {
  double px, py, l, scale_p, scale_l;
};

Momenta momenta(const System& system) {
  const Particles& p = system.particles();
  Momenta m{0, 0, 0, 0, 0};
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double inertia = 0.5 * p.mass[i] * p.radius[i] * p.radius[i];
    m.px += p.mass[i] * p.vx[i];
    m.py += p.mass[i] * p.vy[i];
    m.l += p.mass[i] * (p.x[i] * p.vy[i] - p.y[i] * p.vx[i]) + inertia * p.w[i];
    m.scale_p += p.mass[i] * std::hypot(p.vx[i], p.vy[i]);
    m.scale_l += p.mass[i] * std::hypot(p.x[i], p.y[i]) * std::hypot(p.vx[i], p.vy[i]) +
                 inertia * std::abs(p.w[i]);
  }
  return m;
}

System colliding_pair(IntegratorKind integrator, bool friction_and_damping) {
  Scene scene = small_scene(NormalLaw::overlap_area, integrator);
  if (!friction_and_damping) {
    scene.contact.k_t = 0.0;
    scene.contact.damping_rate = 0.0;
  } else {
    scene.contact.damping_rate = 0.05;
    scene.contact.friction = 0.3;
  }
  // Offset by 0.9 across a centre distance 2.19 > r_0 + r_1 = 1.8: an oblique impact after
  // ~10 time units, with spins so that the contact slides part of the time.
  return make_system(
      scene, {{48.0, 50.0, 1.0, 0.02, 0.0, 0.01}, {50.0, 50.9, 0.8, -0.02, 0.0, -0.02}}, 0.05);
}

class PairMomentum : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(PairMomentum, LinearMomentumIsConservedWithFrictionAndDamping) {
  System system = colliding_pair(GetParam(), true);
  const Momenta start = momenta(system);
  std::int64_t contact_steps = 0, sliding_steps = 0;
  system.advance(2000, [&] {
    contact_steps += system.counters().contacts;
    sliding_steps += system.counters().sliding;
    return true;
  });
  ASSERT_GT(contact_steps, 50);  // the disks did collide
  EXPECT_GT(sliding_steps, 0);   // and the friction cap was active
  const Momenta end = momenta(system);
  EXPECT_NEAR(end.px, start.px, 1e-12 * start.scale_p);
  EXPECT_NEAR(end.py, start.py, 1e-12 * start.scale_p);
  // The collision really changed the individual momenta (the test can fail).
  const Particles& p = system.particles();
  EXPECT_GT(std::abs(p.vy[0]), 1e-3);
}

TEST_P(PairMomentum, AngularMomentumIsConservedForCentralForces) {
  // Measured |ΔL|/scale: 8e-14 (Verlet), 3e-14 (Gear: its corrector is linear in the
  // accelerations too, and for central pair forces conserves L to round-off here as well).
  System system = colliding_pair(GetParam(), false);
  const Momenta start = momenta(system);
  std::int64_t contact_steps = 0;
  system.advance(2000, [&] {
    contact_steps += system.counters().contacts;
    return true;
  });
  ASSERT_GT(contact_steps, 50);
  const Momenta end = momenta(system);
  EXPECT_NEAR(end.l, start.l, 1e-12 * start.scale_l);
  EXPECT_NEAR(end.px, start.px, 1e-12 * start.scale_p);
  EXPECT_NEAR(end.py, start.py, 1e-12 * start.scale_p);
}

TEST(PairAngularMomentum, ConservedWithFrictionAndDamping) {
  // Measured with the lever r_i: ΔL = 6.959e-4 = −∫ f_t δ dt to all digits printed, for both
  // integrators, i.e. 1e-4 of Σ |m x × v| + I |ω| (7.25), against the round-off bound 1e-12.
  System system = colliding_pair(IntegratorKind::velocity_verlet, true);
  const Momenta start = momenta(system);
  system.advance(2000);
  const Momenta end = momenta(system);
  // Velocity Verlet conserves L exactly for a pair whose torques balance; the tangential
  // forces are evaluated at the step's positions like the normal ones: round-off only.
  EXPECT_NEAR(end.l, start.l, 1e-12 * start.scale_l);
}

INSTANTIATE_TEST_SUITE_P(Integrators, PairMomentum,
                         ::testing::Values(IntegratorKind::velocity_verlet, IntegratorKind::gear5),
                         [](const auto& info) { return std::string(name_of(info.param)); });

// ---------------------------------------------------------------------------------------
// g–i. A prepared sample: 100 disks with the paper's physics (docs/physics.md §2.6), prepared once
// for the suite (~1 s in Release), and one cyclic run on it (Δσ = 0.1, 2 cycles, ~0.2 s).
// ---------------------------------------------------------------------------------------

Scene paper_scene_100() {
  Scene scene;
  scene.grains.count = 100;
  scene.loading.amplitude = 0.1;
  scene.loading.cycles = 2;
  validate(scene);
  return scene;
}

class PreparedSample : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = std::make_unique<Scene>(paper_scene_100());
    packing_ = std::make_unique<Packing>(prepare_sample(*scene_));
    System system = system_from_packing(*scene_, *packing_);
    run_ = std::make_unique<RunResult>(run_cyclic_test(system, *scene_));
    area0_ = system.width0() * system.height0();
  }
  static void TearDownTestSuite() {
    run_.reset();
    packing_.reset();
    scene_.reset();
  }
  static std::unique_ptr<Scene> scene_;
  static std::unique_ptr<Packing> packing_;
  static std::unique_ptr<RunResult> run_;
  static double area0_;
};
std::unique_ptr<Scene> PreparedSample::scene_;
std::unique_ptr<Packing> PreparedSample::packing_;
std::unique_ptr<RunResult> PreparedSample::run_;
double PreparedSample::area0_ = 0.0;

TEST_F(PreparedSample, IsHeldAtP0) {
  const double p0 = scene_->loading.p0, tol = scene_->preparation.stress_tolerance;
  System system = system_from_packing(*scene_, *packing_);
  // internal_stress() sums the pair forces of the last step, so take one step first (the
  // state moves by ~1e-7 of the stress in one step from rest). See
  // InternalStressOfAFreshSystemFromAPacking for the state before any step.
  system.advance(1);
  const auto s = system.internal_stress();
  // The preparation stops when the Love–Weber stress is within stress_tolerance of P0.
  EXPECT_NEAR(s[0], p0, tol * p0);
  EXPECT_NEAR(s[1], p0, tol * p0);
  // Independent of that criterion: each moving wall is in equilibrium, its contact force
  // balancing the applied load σ L (docs/physics.md §2.2), and at static equilibrium the Love–Weber
  // stress equals the boundary stress, σ_xx = F_right/L_y, σ_yy = F_top/L_x (the identity
  // Σ f ⊗ l = Σ_walls F ⊗ x_wall for disks at rest). The wall reacts to the disks with its
  // rattling at rest-level kinetic energy, so the same tolerance as the criterion.
  const double wall_xx = system.right_wall().contact_force / system.height();
  const double wall_yy = system.top_wall().contact_force / system.width();
  EXPECT_NEAR(wall_xx, p0, tol * p0);
  EXPECT_NEAR(wall_yy, p0, tol * p0);
  // The identity itself, apart from the rattling: averaged over more steps the two agree
  // better and better (measured, relative to P0: 1e-3 after one step, 2e-4 over
  // 400, 1.6e-5 over 1600, 1e-6 over 25 600), so over 1600 steps a tenth of the tolerance.
  constexpr int kSteps = 1600;
  double mean[4] = {};
  for (int step = 0; step < kSteps; ++step) {
    system.advance(1);
    const auto love = system.internal_stress();
    mean[0] += love[0] / kSteps;
    mean[1] += love[1] / kSteps;
    mean[2] += system.right_wall().contact_force / system.height() / kSteps;
    mean[3] += system.top_wall().contact_force / system.width() / kSteps;
  }
  EXPECT_NEAR(mean[0], mean[2], 0.1 * tol * p0);
  EXPECT_NEAR(mean[1], mean[3], 0.1 * tol * p0);
  // A dense packing: a packing fraction and a coordination number in the range of 2D
  // polydisperse frictional disks (random close packing ≈ 0.82–0.84; isostatic Z between 3
  // (μ → ∞) and 4 (μ = 0), rattlers lower it).
  EXPECT_GT(packing_->report.packing_fraction, 0.78);
  EXPECT_LT(packing_->report.packing_fraction, 0.88);
  EXPECT_GT(packing_->report.coordination_number, 2.8);
  EXPECT_LT(packing_->report.coordination_number, 4.2);
  RecordProperty("stress", std::to_string(s[0] / p0) + " " + std::to_string(s[1] / p0));
}

TEST_F(PreparedSample, InternalStressOfAFreshSystemFromAPacking) {
  const double p0 = scene_->loading.p0, tol = scene_->preparation.stress_tolerance;
  const System system = system_from_packing(*scene_, *packing_);
  const auto s = system.internal_stress();
  EXPECT_NEAR(s[0], p0, tol * p0);
  EXPECT_NEAR(s[1], p0, tol * p0);
  const Table& history = run_->history;
  EXPECT_NEAR(history.values("sigma1_internal")[0], p0, tol * p0);
  EXPECT_NEAR(history.values("sigma2_internal")[0], p0, tol * p0);
}

/// The contacts' measures by the scalar contact model, one pair after the other in pair
/// order (a contact's normal and spring energy as one term), then the walls in disk order:
/// what System::contact_measures must give bit for bit.
/// Also the scale of the sums (the sums of the terms' magnitudes) and how many contacts take
/// the general lens-area formula and how many have one disk inside the other.
struct ScalarMeasures {
  std::array<double, 3> stress{};
  double energy = 0.0;
  double stress_scale = 0.0;
  std::size_t contacts = 0, general = 0, inside = 0;
};

ScalarMeasures scalar_contact_measures(const System& system, NormalLaw law) {
  const Particles& p = system.particles();
  const PairList& q = system.pairs();
  const Scene& scene = system.scene();
  const double k_n = scene.contact.k_n, k_t = scene.contact.k_t;
  ScalarMeasures m;
  double sxx = 0.0, syy = 0.0, sxy = 0.0, scale = 0.0;
  for (std::size_t k = 0; k < q.size(); ++k) {
    const auto i = q.first[k], j = q.second[k];
    // The step's contact test, frame and elastic force (from the disks' reciprocals).
    const double lx = p.x[i] - p.x[j], ly = p.y[i] - p.y[j];
    const double ri = p.radius[i], rj = p.radius[j], reach = ri + rj;
    const double s2 = lx * lx + ly * ly;
    if (s2 >= reach * reach) continue;
    const contact::PairFrame g = contact::pair_geometry(lx, ly, s2, reach);
    const double s = g.s, inv_ri = p.inv_radius[i], inv_rj = p.inv_radius[j];
    ++m.contacts;
    m.general += !lens_chord(ri, rj, s, inv_ri, inv_rj, g.inv_s).fits;
    m.inside += s <= std::abs(ri - rj);
    const double fn =
        contact::elastic_normal(law, k_n, ri, rj, s, inv_ri, inv_rj, g.inv_s, g.inv_reach);
    const double ft = -k_t * q.xi[k];
    const double fx = fn * g.nx + ft * g.tx, fy = fn * g.ny + ft * g.ty;
    sxx += fx * lx;
    syy += fy * ly;
    sxy += 0.5 * (fx * ly + fy * lx);
    scale += std::abs(fx * lx) + std::abs(fy * ly) + std::abs(fx * ly) + std::abs(fy * lx);
    m.energy += contact::normal_energy(law, k_n, ri, rj, s) + 0.5 * k_t * q.xi[k] * q.xi[k];
  }
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = p.radius[i];
    contact::for_each_wall_overlap(
        p.x[i], p.y[i], r, system.width(), system.height(), [&](int, int axis, double, double gap) {
          (axis == 0 ? sxx : syy) += contact::wall_elastic(k_n, r, gap) * gap;
          scale += std::abs(contact::wall_elastic(k_n, r, gap) * gap);
          m.energy += 0.5 * contact::wall_elastic(k_n, r, gap) * (r - gap);
        });
  }
  const double area = system.width() * system.height();
  m.stress = {sxx / area, syy / area, sxy / area};
  m.stress_scale = scale / area;
  return m;
}

/// The pair kernels wider than the baseline that this processor runs, narrowest first (each
/// must give the baseline's bits).
std::vector<PairKernel> wide_pair_kernels() {
  std::vector<PairKernel> kernels;
  for (const PairKernel kernel : {PairKernel::avx2, PairKernel::avx512})
    if (pair_kernel_available(kernel)) kernels.push_back(kernel);
  return kernels;
}

/// Puts back the pair kernel in use when it was made.
struct RestorePairKernel {
  PairKernel kernel = pair_kernel();
  ~RestorePairKernel() { use_pair_kernel(kernel); }
};

/// Presses disks of unequal radii far into a neighbour, along the line of their centres
/// (so they stay in the box), in turn to the three depths where the lens polynomial does not
/// apply: a lens past its range (y > 1/8), a chord between the centres, one disk inside the
/// other. Each disk is moved at most once; returns how many pairs were pressed.
int press_disks_deep(System& system, int pairs) {
  Particles& p = system.particles();
  const PairList& q = system.pairs();
  std::vector<bool> moved(p.size(), false);
  int pressed = 0;
  for (std::size_t k = 0; k < q.size() && pressed < pairs; ++k) {
    const auto i = q.first[k], j = q.second[k];
    const double a = p.radius[i], b = p.radius[j];
    if (moved[i] || moved[j] || std::abs(a - b) < 0.1 * std::max(a, b)) continue;
    const double lx = p.x[i] - p.x[j], ly = p.y[i] - p.y[j], s = std::hypot(lx, ly);
    const double d = std::abs(a - b), chord_at_centre = std::sqrt(std::abs(a * a - b * b));
    const double depth[3] = {0.8 * (a + b), 0.5 * (d + chord_at_centre), 0.5 * d};
    const double f = depth[pressed % 3] / s;
    p.x[i] = p.x[j] + f * lx;
    p.y[i] = p.y[j] + f * ly;
    moved[i] = moved[j] = true;
    ++pressed;
  }
  return pressed;
}

TEST_F(PreparedSample, ContactMeasuresHaveTheBitsOfTheContactModelPairByPair) {
  // The pass behind internal_stress, elastic_energy and contact_measures computes the
  // contacts four at a time (contact_measures.cpp) on the step's kernel; each sum must have
  // the bits of the contact model applied one pair after the other in pair order, then the
  // walls, for both laws, with and without fused multiply–adds, on every kernel, for the
  // prepared sample and with disks pressed deep into others (the general lens-area formula,
  // in the pass's lanes and in the energy's quadrature nodes).
  struct Restore {
    bool fused = fused_polynomial();
    PairKernel kernel = pair_kernel();
    ~Restore() {
      use_fused_polynomial(fused);
      use_pair_kernel(kernel);
    }
  } restore;
  std::vector<PairKernel> kernels = {PairKernel::baseline};
  for (const PairKernel kernel : wide_pair_kernels()) kernels.push_back(kernel);
  int compared = 0;
  for (const NormalLaw law : {NormalLaw::overlap_area, NormalLaw::linear}) {
    Scene scene = *scene_;
    scene.contact.normal_law = law;
    System system = system_from_packing(scene, *packing_);
    system.advance(50);  // tangential springs loaded
    for (const bool deep : {false, true}) {
      if (deep) {
        ASSERT_EQ(press_disks_deep(system, 9), 9);
      }
      for (const bool fused : {true, false}) {
        use_fused_polynomial(fused);
        const ScalarMeasures scalar = scalar_contact_measures(system, law);
        // Both kinds of listed pair: touching, and within the skin only; pressed, every
        // kind of lens the polynomial does not fit.
        ASSERT_GT(scalar.contacts, system.pairs().size() / 4);
        ASSERT_LT(scalar.contacts, system.pairs().size());
        if (deep) {
          ASSERT_GE(scalar.general, 9u);
          ASSERT_GE(scalar.inside, 3u);
        }
        for (const PairKernel kernel : kernels) {
          use_pair_kernel(kernel);
          const std::array<double, 3> stress = system.internal_stress();
          const double energy = system.elastic_energy();
          const ContactMeasures both = system.contact_measures();
          const std::string what = std::string(law == NormalLaw::linear ? "linear" : "area") +
                                   (fused ? ", fused" : ", unfused") + ", " +
                                   pair_kernel_name(kernel) + (deep ? ", pressed" : "");
#if !defined(SHAKEDOWN_FP_CONTRACT)
          EXPECT_EQ(stress, scalar.stress) << what;
          EXPECT_EQ(both.stress, scalar.stress) << what;
          EXPECT_EQ(energy, scalar.energy) << what;
          EXPECT_EQ(both.elastic_energy, scalar.energy) << what;
#else
          // A -march=native build lets GCC fuse multiply–adds, differently in the pass and
          // in the scalar model: each term then differs by a few rounding errors of its
          // size, and each of the few hundred additions by one of the partial sum, so the
          // sums by well below 1e-12 of the sums of the terms' magnitudes.
          for (int c = 0; c < 3; ++c) {
            EXPECT_NEAR(stress[c], scalar.stress[c], 1e-12 * scalar.stress_scale) << what;
            EXPECT_NEAR(both.stress[c], scalar.stress[c], 1e-12 * scalar.stress_scale) << what;
          }
          EXPECT_NEAR(energy, scalar.energy, 1e-12 * scalar.energy) << what;
          EXPECT_NEAR(both.elastic_energy, scalar.energy, 1e-12 * scalar.energy) << what;
#endif
          ++compared;
        }
      }
    }
  }
  EXPECT_EQ(compared, 8 * static_cast<int>(kernels.size()));
}

TEST_F(PreparedSample, EnergyLedgerClosesOverEachCycle) {
  ASSERT_TRUE(run_->complete) << run_->status;
  const Table& c = run_->cycles;
  ASSERT_EQ(c.rows(), 2u);
  const Table& h = run_->history;
  const auto &s1 = h.values("sigma1"), &s2 = h.values("sigma2");
  const auto &e1 = h.values("eps1"), &e2 = h.values("eps2");
  const int samples = scene_->output.samples_per_cycle;
  for (std::size_t n = 0; n < c.rows(); ++n) {
    const double work = c.values("wall_work")[n], fric = c.values("frictional_dissipation")[n],
                 visc = c.values("viscous_dissipation")[n];
    const double d_kinetic = c.values("kinetic_energy_change")[n],
                 d_elastic = c.values("elastic_energy_change")[n];
    const double residual = c.values("ledger_residual")[n];
    const double scale = std::abs(work) + fric + visc;
    // Wall work = Δkinetic + Δelastic + frictional + viscous. Measured residual/scale:
    // 4.1e-5 and 7.8e-5. It comes from the first-order rule of the tangential spring (see
    // ObliqueCollision above: the spring dissipates O(dt/τ) that the ledger does not book,
    // τ the time scale of the motion); with ξ advanced by the contact-point displacement it
    // drops to ~2e-6. Asserted 1e-3, which still separates a closing ledger from one that
    // misses a term (each term is ≥ 1e-2 of the scale here, except Δkinetic).
    EXPECT_LT(std::abs(residual), 1e-3 * scale) << "cycle " << n + 1;
    EXPECT_NEAR(residual, work - d_kinetic - d_elastic - fric - visc, 1e-15 * scale);
    EXPECT_GT(fric, 1e-2 * scale);  // Δσ = 0.1 slides: the test exercises friction
    EXPECT_GT(visc, 1e-3 * scale);
    EXPECT_NEAR(c.values("micro_dissipation")[n], (fric + visc) / area0_,
                1e-14 * (fric + visc) / area0_);

    // Macro vs micro: the loop area ∮ (σ_1 dε_1 + σ_2 dε_2) times A0 = L_x0 L_y0 differs from
    // the wall work −∮ (σ_1 L_y dL_x + σ_2 L_x dL_y) by the finite-strain term
    //   FS = −A0 ∮ (σ_1 ε_2 dε_1 + σ_2 ε_1 dε_2),  O(ε) ≈ 1.6e-3 of the work here,
    // which we integrate from the 50 history samples of the cycle (trapezoidal; measured
    // within 0.9 % of the step-by-step value; asserted 5 % of ∮ |integrand|). Then
    //   loop · A0 − (frictional + viscous) = Δelastic + Δkinetic + residual − FS.
    // The quadrature error is taken relative to ∮ |integrand| (FS itself may cancel).
    double fs = 0.0, fs_abs = 0.0;
    for (std::size_t k = n * samples + 1; k <= (n + 1) * samples; ++k) {
      const double t1 = (s1[k] + s1[k - 1]) * (e2[k] + e2[k - 1]) * (e1[k] - e1[k - 1]);
      const double t2 = (s2[k] + s2[k - 1]) * (e1[k] + e1[k - 1]) * (e2[k] - e2[k - 1]);
      fs -= area0_ * 0.25 * (t1 + t2);
      fs_abs += area0_ * 0.25 * (std::abs(t1) + std::abs(t2));
    }
    const double loop = c.values("loop_dissipation_total")[n] * area0_;
    EXPECT_NEAR(work - loop, fs, 0.05 * fs_abs) << "cycle " << n + 1;
    EXPECT_NEAR(loop - (fric + visc), d_elastic + d_kinetic - fs,
                std::abs(residual) + 0.05 * fs_abs)
        << "cycle " << n + 1;
    RecordProperty("cycle" + std::to_string(n + 1),
                   "residual/scale " + std::to_string(residual / scale) + " FS/W " +
                       std::to_string(fs / work) + " (W-loop-FS)/FS_abs " +
                       std::to_string((work - loop - fs) / fs_abs));
  }
}

/// A column that may differ in the last bits, and the column whose largest |value| sets the
/// scale of that difference (itself, or e.g. wall_work for ledger_residual, which is a
/// difference of terms ~1e4 times larger than itself).
struct RoundingColumn {
  std::string name, scale;
};

/// Bitwise equality of two tables, column by column, except the `rounding_only` columns,
/// compared to `tolerance` × the largest |value| of their scale column.
void expect_identical_tables(const Table& a, const Table& b,
                             const std::vector<RoundingColumn>& rounding_only = {},
                             double tolerance = 0.0) {
  ASSERT_EQ(a.columns().size(), b.columns().size());
  ASSERT_EQ(a.rows(), b.rows());
  for (std::size_t k = 0; k < a.columns().size(); ++k) {
    const Column &ca = a.columns()[k], &cb = b.columns()[k];
    ASSERT_EQ(ca.name, cb.name);
    const auto loose = std::find_if(rounding_only.begin(), rounding_only.end(),
                                    [&](const RoundingColumn& r) { return r.name == ca.name; });
    if (loose == rounding_only.end()) {
      EXPECT_EQ(std::memcmp(ca.values.data(), cb.values.data(), ca.values.size() * sizeof(double)),
                0)
          << a.name() << "/" << ca.name << " differs";
      continue;
    }
    double largest = 0.0;
    for (double v : a.values(loose->scale)) largest = std::max(largest, std::abs(v));
    for (std::size_t i = 0; i < ca.values.size(); ++i)
      EXPECT_NEAR(ca.values[i], cb.values[i], tolerance * largest) << a.name() << "/" << ca.name;
  }
}

TEST_F(PreparedSample, SameSceneAndSeedGiveBitIdenticalRuns) {
  // Preparing again from the same scene (seed 1) must give the same packing bit for bit…
  const Packing again = prepare_sample(*scene_);
  auto same = [](const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
  };
  EXPECT_TRUE(same(again.particles.x, packing_->particles.x));
  EXPECT_TRUE(same(again.particles.y, packing_->particles.y));
  EXPECT_TRUE(same(again.particles.radius, packing_->particles.radius));
  EXPECT_TRUE(same(again.particles.vx, packing_->particles.vx));
  EXPECT_TRUE(same(again.spring_xi, packing_->spring_xi));
  EXPECT_EQ(again.width, packing_->width);
  EXPECT_EQ(again.height, packing_->height);
  // …and the cyclic run on it the same history and cycle tables.
  System system = system_from_packing(*scene_, again);
  const RunResult run = run_cyclic_test(system, *scene_);
  expect_identical_tables(run.history, run_->history);
  expect_identical_tables(run.cycles, run_->cycles);
}

TEST_F(PreparedSample, TheSkinChangesNoResult) {
  // A listed pair that does not touch adds exact zeros to the forces, to the ledger's losses
  // (one sum per block in pair order) and to the sample's sums (in pair order), and a skin
  // only makes the list longer or its rebuilds more frequent: runs at 0.3 λ and at the least
  // skin allowed, 0.01 λ, give the fixture's run (at the default skin) bit for bit, its
  // history (stress, elastic energy, ledger) and cycle tables alike. The small skin's list is
  // rebuilt during the run (the large one's need not be), and the two hold different pairs.
  ASSERT_TRUE(scene_->output.energy_ledger);
  std::size_t listed_at_least = 0;
  for (const double skin : {0.3, 0.01}) {
    Scene scene = *scene_;
    scene.integration.skin = skin;
    System system = system_from_packing(scene, *packing_);
    const std::int64_t builds = system.counters().list_builds;
    const RunResult run = run_cyclic_test(system, scene);
    if (skin == 0.3) {
      listed_at_least = system.pairs().size();
    } else {
      EXPECT_GT(system.counters().list_builds, builds);
      EXPECT_LT(system.pairs().size(), listed_at_least);
    }
    expect_identical_tables(run.history, run_->history);
    expect_identical_tables(run.cycles, run_->cycles);
  }
}

// A row longer than a force batch (detail::kPairBatch pairs): one large disk (index 0)
// ringed by more small ones than a batch holds, each overlapping it by 0.01 and not each
// other (the ring's circumference leaves them 10 % more room than their diameters). Its row
// of the half list holds all of their pairs. With 1, 2 and 3 threads the ring is pushed
// outwards (every small disk moves away from the centre) and the trajectories agree bit for
// bit; a batch buffer sized for a batch alone would overrun here (ASan in CI).
TEST(LongRows, ALargeDiskRingedBySmallOnesRunsOnAnyThreadCount) {
  const int ring = static_cast<int>(detail::kPairBatch) + 36;
  const double small = 0.03, distance = 1.1 * ring * 2.0 * small / (2.0 * M_PI);
  ASSERT_LT(distance + small, 0.5 * kBox);
  std::vector<Disk> disks = {{0.5 * kBox, 0.5 * kBox, distance - small + 0.01}};
  for (int k = 0; k < ring; ++k) {
    const double a = 2.0 * M_PI * k / ring;
    disks.push_back(
        {0.5 * kBox + distance * std::cos(a), 0.5 * kBox + distance * std::sin(a), small});
  }
  std::vector<std::vector<double>> x_by_threads;
  for (const int threads : {1, 2, 3}) {
    Scene scene = small_scene(NormalLaw::overlap_area, IntegratorKind::velocity_verlet);
    scene.integration.threads = threads;
    System system = make_system(scene, disks, 0.005);
    ASSERT_GE(system.pairs().row_start[1] - system.pairs().row_start[0], ring);
    system.advance(50);
    const Particles& p = system.particles();
    for (int k = 1; k <= ring; ++k) {
      const double radial = (p.x[k] - p.x[0]) * p.vx[k] + (p.y[k] - p.y[0]) * p.vy[k];
      EXPECT_GT(radial, 0.0) << "disk " << k << ", " << threads << " threads";
    }
    x_by_threads.push_back(p.x);
    x_by_threads.back().insert(x_by_threads.back().end(), p.vy.begin(), p.vy.end());
  }
  for (std::size_t t = 1; t < x_by_threads.size(); ++t)
    EXPECT_EQ(std::memcmp(x_by_threads[t].data(), x_by_threads[0].data(),
                          x_by_threads[0].size() * sizeof(double)),
              0)
        << t + 1 << " threads";
}

// A disk flung out of the box at a speed of 1e30 (a damaged packing; a central field of
// 1e30) made the neighbour list's cell grid span its flight: 1e29 cells overflowed the grid's
// index (a segfault) and 1e10 exhausted memory (bad_alloc). The grid now has at most a few
// cells per disk, and the step reports the escape, as it does for any disk outside the box.
TEST(FlungDisk, ASpeedOf1e30IsReportedAsAnEscapeForEitherIntegrator) {
  for (const IntegratorKind integrator : {IntegratorKind::velocity_verlet, IntegratorKind::gear5}) {
    for (const double speed : {1e10, 1e30, std::numeric_limits<double>::max()}) {
      const Scene scene = small_scene(NormalLaw::linear, integrator);
      System system = make_system(
          scene, {{30.0, 50.0, 1.0, speed}, {60.0, 50.0, 1.0}, {45.0, 20.0, 1.0}}, 0.01);
      std::string message;
      try {
        system.advance(5);
      } catch (const NumericalFailure& e) {
        message = e.what();
      }
      EXPECT_NE(message.find("escaped through a wall"), std::string::npos)
          << speed << ": " << message;
      EXPECT_LE(system.list_cells(), 4 * 3 + 16);
    }
  }
}

// Velocity Verlet predicts the next step in the corrector pass on up to 40 000 disks per
// thread (System::fuse_prediction_), and in a pass of its own otherwise: a lattice of
// 201 × 201 overlapping, moving disks takes the second path on one thread and the first on
// two, and both must give the same bits.
TEST(LongRows, TheStepPredictsToTheSameBitsInTheCorrectorPassAndInAPassOfItsOwn) {
  const int side = 201;
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> speed(-0.05, 0.05);
  std::vector<Disk> disks;
  for (int row = 0; row < side; ++row)
    for (int col = 0; col < side; ++col)
      disks.push_back(
          {0.6 + 0.99 * col, 0.6 + 0.99 * row, 0.5, speed(random), speed(random), speed(random)});
  ASSERT_GT(disks.size(), 40000u);
  std::vector<SystemState> states;
  for (const int threads : {1, 2}) {
    Scene scene = small_scene(NormalLaw::linear, IntegratorKind::velocity_verlet);
    scene.integration.threads = threads;
    scene.output.energy_ledger = false;  // its sums depend on the thread count (StepTally)
    System system = make_system(scene, disks, 0.05, {}, {}, static_cast<double>(side));
    system.advance(60);
    EXPECT_GT(system.counters().list_builds, 1) << "the list was rebuilt during the run";
    states.push_back(system.state());
  }
  EXPECT_TRUE(testing_support::same_state(states[0], states[1]));
}

TEST_F(PreparedSample, TwoAndThreeThreadsGiveTheSameTrajectory) {
  // Two blocks have one border of cross pairs; three have a middle block that receives
  // cross pairs from the first and sends them to the last (system_step.cpp).
  for (const int threads : {2, 3}) {
    Scene scene = *scene_;
    scene.integration.threads = threads;
    validate(scene);
    System system = system_from_packing(scene, *packing_);
    const RunResult run = run_cyclic_test(system, scene);
    // Everything that follows from the trajectory must be bit-identical. The ledger's
    // frictional and viscous sums are summed per block and then over blocks, and differ in
    // the last bits (measured 4e-16 relative once the trajectory is identical), and so do
    // the cycle columns computed from them: those only to 1e-13 of the column's largest
    // value (of the wall work for the residual, a difference of terms 1e4 times larger than
    // itself).
    SCOPED_TRACE(std::to_string(threads) + " threads");
    expect_identical_tables(run.history, run_->history,
                            {{"frictional_dissipation", "frictional_dissipation"},
                             {"viscous_dissipation", "viscous_dissipation"}},
                            1e-13);
    expect_identical_tables(run.cycles, run_->cycles,
                            {{"frictional_dissipation", "frictional_dissipation"},
                             {"viscous_dissipation", "viscous_dissipation"},
                             {"ledger_residual", "wall_work"},
                             {"micro_dissipation", "micro_dissipation"}},
                            1e-13);
  }
}

TEST_F(PreparedSample, AStepAfterAChangeOfTheDisksStartsFromTheChangedDisks) {
  // Velocity Verlet's step predicts the next one as it corrects each disk (system_step.cpp);
  // damp_motion and writes through particles() between steps must drop that prediction. A
  // system rebuilt from the changed state has none, so both must continue to the same bits
  // (and they would not if the first used the prediction made before the change).
  for (const int threads : {1, 2}) {
    Scene scene = *scene_;
    scene.integration.threads = threads;
    scene.loading.amplitude = 0.3;
    validate(scene);
    for (const bool damp : {true, false}) {
      System system = system_from_packing(scene, *packing_);
      system.sigma2_of_t = [p0 = scene.loading.p0](double t) { return p0 * (1.0 + 0.3 * t); };
      system.advance(200);
      if (damp)
        system.damp_motion(0.5);
      else
        system.particles().vx[7] += 1e-3 * scene.grains.mean_radius;
      System rebuilt(scene, system.state());
      rebuilt.sigma2_of_t = system.sigma2_of_t;
      system.advance(200);
      rebuilt.advance(200);
      EXPECT_TRUE(testing_support::same_state(system.state(), rebuilt.state()))
          << threads << " threads, " << (damp ? "damp_motion" : "a velocity changed");
    }
  }
}

TEST_F(PreparedSample, EveryNarrowerPairKernelGivesTheBitsOfTheWidestOne) {
  // The pair kernel runs four lanes per AVX2 or AVX-512 instruction, or two per SSE2
  // instruction, and all must perform the same IEEE operations (pair_kernel.hpp): the whole
  // run, ledger included, is then the same bits. The fixture's run used the default, which
  // must be the widest this processor runs.
  const std::vector<PairKernel> wide = wide_pair_kernels();
  if (wide.empty()) GTEST_SKIP() << "this processor has no AVX2: there is one kernel only";
  ASSERT_EQ(pair_kernel(), wide.back()) << "the default is the widest kernel";
  RestorePairKernel restore;
  std::vector<PairKernel> narrower = {PairKernel::baseline};
  narrower.insert(narrower.end(), wide.begin(), wide.end() - 1);
  for (const PairKernel kernel : narrower) {
    use_pair_kernel(kernel);
    System system = system_from_packing(*scene_, *packing_);
    const RunResult run = run_cyclic_test(system, *scene_);
    SCOPED_TRACE(pair_kernel_name(kernel));
    expect_identical_tables(run.history, run_->history);
    expect_identical_tables(run.cycles, run_->cycles);
  }
}

TEST_F(PreparedSample, WithoutFusedMultiplyAddsEveryPairKernelStillAgrees) {
  // A processor without FMA evaluates the lens polynomial with a multiply and an add on
  // every path (contact_law.hpp, fused_polynomial): every kernel must still give the
  // same bits, here on 1 and 3 threads, and the choice must reach the kernel (the
  // trajectory differs from the fused one, by round-off that the packing amplifies).
  const std::vector<PairKernel> wide_kernels = wide_pair_kernels();
  if (wide_kernels.empty()) GTEST_SKIP() << "this processor has no AVX2: there is one kernel only";
  ASSERT_EQ(scene_->contact.normal_law, NormalLaw::overlap_area);
  RestorePairKernel restore_kernel;
  struct Restore {
    bool fused = fused_polynomial();
    ~Restore() { use_fused_polynomial(fused); }
  } restore;
  for (const int threads : {1, 3}) {
    Scene scene = *scene_;
    scene.integration.threads = threads;
    auto run = [&](PairKernel kernel, bool fused) {
      use_pair_kernel(kernel);
      use_fused_polynomial(fused);
      System system = system_from_packing(scene, *packing_);
      RunResult result = run_cyclic_test(system, scene);
      return std::pair{std::move(result), system.state()};
    };
    const auto [narrow, narrow_state] = run(PairKernel::baseline, false);
    for (const PairKernel kernel : wide_kernels) {
      const auto [wide, wide_state] = run(kernel, false);
      SCOPED_TRACE(pair_kernel_name(kernel));
      expect_identical_tables(wide.history, narrow.history);
      expect_identical_tables(wide.cycles, narrow.cycles);
      EXPECT_TRUE(testing_support::same_state(wide_state, narrow_state)) << threads;
    }
#if !defined(SHAKEDOWN_FP_CONTRACT)
    // (A -march=native build contracts the unfused form into the fused one.)
    const auto fused_state = run(wide_kernels.back(), true).second;
    EXPECT_FALSE(testing_support::same_state(narrow_state, fused_state))
        << threads << " threads: the unfused run has the fused bits";
#endif
  }
}

TEST_F(PreparedSample, EveryPairKernelGivesTheSameBitsUnderTheCentralField) {
  // The preparation's central field adds a force per disk in the correction, which the AVX2
  // pass makes four disks at a time and the baseline one by one (system_step.cpp,
  // correct_four): the same operations, so the same bits. The field is the preparation's
  // final one (g = 100 g0 of examples/quasistatic_biaxial.toml's 6.25e-8), strong enough to
  // move the disks measurably in 300 steps.
  const std::vector<PairKernel> wide_kernels = wide_pair_kernels();
  if (wide_kernels.empty()) GTEST_SKIP() << "this processor has no AVX2: there is one kernel only";
  RestorePairKernel restore;
  for (const int threads : {1, 3}) {
    Scene scene = *scene_;
    scene.integration.threads = threads;
    scene.output.energy_ledger = false;
    auto run = [&](PairKernel kernel) {
      use_pair_kernel(kernel);
      System system = system_from_packing(scene, *packing_);
      system.field_of_t = [](double) { return 6.25e-6; };
      system.advance(300);
      return system.state();
    };
    const SystemState narrow = run(PairKernel::baseline);
    for (const PairKernel kernel : wide_kernels)
      EXPECT_TRUE(testing_support::same_state(run(kernel), narrow))
          << threads << " threads, " << pair_kernel_name(kernel);
    const SystemState start = system_from_packing(scene, *packing_).state();
    EXPECT_FALSE(testing_support::same_state(narrow, start)) << "the run moved nothing";
  }
}

TEST_F(PreparedSample, EveryPairKernelGivesTheSameBitsForEveryLawIntegratorAndThreadCount) {
  // The 16 step variants with the ledger (friction on and off, both laws and integrators,
  // 1 and 3 threads: the cross pairs take the kernel's indirect path), from the prepared
  // sample and from the sample squeezed by 1.5 % (overlaps of a few % of a radius, where
  // some lanes are past the lens polynomial's range, y > 1/8, and take the general formula
  // one at a time: hundreds per run), and without the ledger for the default
  // physics. Friction off from a sample prepared with friction also checks that springs are kept
  // and released as in the scalar step (ξ and the sliding flags are compared too).
  const std::vector<PairKernel> wide_kernels = wide_pair_kernels();
  if (wide_kernels.empty()) GTEST_SKIP() << "this processor has no AVX2: there is one kernel only";
  RestorePairKernel restore;
  int compared = 0;
  for (const IntegratorKind integrator : {IntegratorKind::velocity_verlet, IntegratorKind::gear5})
    for (const NormalLaw law : {NormalLaw::overlap_area, NormalLaw::linear})
      for (const bool friction : {true, false})
        for (const int threads : {1, 3})
          for (const double squeeze : {1.0, 0.985})
            for (const bool ledger : {true, false}) {
              if (!ledger && (squeeze != 1.0 || !friction)) continue;
              Scene scene = *scene_;
              scene.integration.integrator = integrator;
              scene.contact.normal_law = law;
              scene.contact.friction = friction ? scene.contact.friction : 0.0;
              scene.integration.threads = threads;
              scene.output.energy_ledger = ledger;
              validate(scene);
              auto run = [&](PairKernel kernel) {
                use_pair_kernel(kernel);
                System system = system_from_packing(scene, *packing_);
                for (std::size_t i = 0; i < system.particles().size(); ++i) {
                  system.particles().x[i] *= squeeze;
                  system.particles().y[i] *= squeeze;
                }
                system.advance(squeeze == 1.0 ? 300 : 40);
                return system.state();
              };
              const SystemState narrow = run(PairKernel::baseline);
              for (const PairKernel kernel : wide_kernels) {
                EXPECT_TRUE(testing_support::same_state(run(kernel), narrow))
                    << pair_kernel_name(kernel) << ", integrator " << static_cast<int>(integrator)
                    << ", law " << static_cast<int>(law) << ", friction " << friction << ", "
                    << threads << " threads, squeeze " << squeeze << ", ledger " << ledger;
                ++compared;
              }
            }
  EXPECT_EQ(compared, 40 * static_cast<int>(wide_kernels.size()));
}

}  // namespace
}  // namespace shakedown::dem
