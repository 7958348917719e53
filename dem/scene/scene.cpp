// A scene's unit labels and the integrators' stable time-step factors. The key table is
// dem/detail/scene_keys.hpp; reading, validating and writing a scene are the other
// dem/scene_*.cpp files.
#include "dem/scene/scene.hpp"

#include <fmt/format.h>

#include <cmath>

#include "common/error.hpp"

namespace shakedown::dem {

namespace {

// Stability limits, as the fraction dt / T of the shortest contact period T = 2π/ω, of an
// undamped harmonic contact x'' = −ω² x. The constants returned are 0.9 × the true limit,
// rounded down to 3 significant digits.
//
// Velocity Verlet: |trace| of the amplification matrix ≤ 2 gives ω dt ≤ 2 exactly, so the
// true limit is 1/π = 0.31831; 0.9 × = 0.28648.
constexpr double kVerletStableFactor = 0.286;
// Gear's fifth-order predictor–corrector (6-value Nordsieck vector, Pascal predictor,
// corrector {3/20, 251/360, 1, 11/18, 1/6, 1/60}): found numerically from the eigenvalues of
// the 6×6 amplification matrix (Eigen, long double, scan in ω dt with step 1e-3 and bisection).
// A parasitic root leaves the unit circle at ω dt = 0.840168, a true limit of 0.133717;
// 0.9 × = 0.120345. Caveats (see tests/test_scene.cpp):
//  * the principal root is weakly anti-damped at every step, |λ| − 1 ≈ 0.073 (ω dt)^8, so an
//    undamped contact gains amplitude slowly at any dt (×1.9 in 10^5 steps at factor 0.05);
//    the contact damping ν has to outweigh it, which it does for the paper's parameters;
//  * with a velocity-proportional damping force the boundary moves in: damping ratio
//    ζ = 0.05 → factor 0.104, ζ = 0.3 → 0.040, and ν dt ≳ 0.16 is unstable at any ω.
//    This depends on ω and ν together, so only the run setup (which knows ω) can check it.
constexpr double kGear5StableFactor = 0.120;

}  // namespace

double Scene::time_scale() const {
  return grains.mean_radius * std::sqrt(grains.density / contact.k_n);
}

std::string Scene::stress_unit() const {
  return units == UnitSystem::si ? "Pa" : "k_n";
}
std::string Scene::length_unit() const {
  return units == UnitSystem::si ? "m" : "lambda";
}
std::string Scene::time_unit() const {
  return units == UnitSystem::si ? "s" : "t_s";
}
std::string Scene::energy_unit() const {
  return units == UnitSystem::si ? "J/m" : "k_n*lambda^2";
}

double stable_time_step_factor(IntegratorKind integrator) {
  switch (integrator) {
    case IntegratorKind::gear5:
      return kGear5StableFactor;
    case IntegratorKind::velocity_verlet:
      return kVerletStableFactor;
  }
  throw Error(fmt::format("stable_time_step_factor: unknown integrator ({})",
                          static_cast<int>(integrator)));
}

}  // namespace shakedown::dem
