#pragma once
/// @file
/// Internal to System (system.cpp, system_step.cpp): what one step's stages share — the
/// constants and loads of the step (what the stages count and report, StepTally, is in
/// system.hpp, because each Block keeps one).

#include <cstdint>

#include "dem/kernel/system.hpp"

namespace shakedown::dem::detail {

/// Pairs per batch of the force stage (whole rows; a longer row is a batch of its own).
/// Large, because each batch pays a call of the pair kernel and the correction's bookkeeping,
/// while its buffer of forces (and losses) still stays within the second-level cache. The
/// batches change no bit: forces are added and disks corrected in pair and disk order
/// whatever their size (bench/peer/README.md, "Force batches of 4096 pairs").
inline constexpr std::int64_t kPairBatch = 4096;

/// Constants of the contact model and the state of the walls and the field during a step.
struct StepContext {
  double dt = 0.0;
  double k_n = 0.0, k_t = 0.0, mu_over_k_t = 0.0, nu = 0.0;
  double f_floor = 0.0;  ///< 0, or −∞ when the scene allows attraction
  double x_right = 0.0, y_top = 0.0, v_right = 0.0, v_top = 0.0;  ///< predicted walls
  double field = 0.0, x_cm = 0.0, y_cm = 0.0;                     ///< central field
  bool predict_next = false;      ///< velocity Verlet: the corrector pass predicts the next step
  bool fused_polynomial = false;  ///< the lens polynomial in fused multiply–adds (contact_law.hpp)
};

}  // namespace shakedown::dem::detail
