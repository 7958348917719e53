#pragma once
/// @file
/// Internal to System (system.cpp, system_step.cpp): what one step's stages share — the
/// constants and loads of the step, and what the stages count and report.

#include <algorithm>
#include <cstdint>
#include <limits>

namespace shakedown::dem::detail {

enum FailureKind : int {
  kNone = 0,
  kCentreInside = 1,
  kNotFinite = 2,
  kOutsideWalls = 3,
  kWallBox = 4,
};

inline constexpr std::int64_t kNoIndex = std::numeric_limits<std::int64_t>::max();

/// Pairs per batch of the force stage (whole rows; a longer row is a batch of its own).
inline constexpr std::int64_t kPairBatch = 64;

/// Constants of the contact model and the state of the walls and the field during a step.
struct StepContext {
  double dt = 0.0;
  double k_n = 0.0, k_t = 0.0, mu_over_k_t = 0.0, nu = 0.0;
  double f_floor = 0.0;  ///< 0, or −∞ when the scene allows attraction
  double x_right = 0.0, y_top = 0.0, v_right = 0.0, v_top = 0.0;  ///< predicted walls
  double field = 0.0, x_cm = 0.0, y_cm = 0.0;                     ///< central field
};

/// Counts, energy losses and failures of one block of a step, summed over blocks in
/// block order afterwards. The counts and the failure flags do not depend on the order;
/// the losses (ledger only) may differ in the last bits between thread counts.
struct StepTally {
  std::int64_t contacts = 0, sliding = 0, made = 0, broken = 0;
  std::int64_t failed_pair = kNoIndex, failed_particle = kNoIndex;
  int particle_kind = kNone;
  double fric_loss = 0.0, visc_loss = 0.0, wall_visc = 0.0;

  void add(const StepTally& o) {
    contacts += o.contacts;
    sliding += o.sliding;
    made += o.made;
    broken += o.broken;
    failed_pair = std::min(failed_pair, o.failed_pair);
    failed_particle = std::min(failed_particle, o.failed_particle);
    particle_kind = std::max(particle_kind, o.particle_kind);
    fric_loss += o.fric_loss;
    visc_loss += o.visc_loss;
    wall_visc += o.wall_visc;
  }
};

}  // namespace shakedown::dem::detail
