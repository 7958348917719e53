#pragma once
/// @file
/// Shakedown limits of the model on the DEM loading path, by bisection over the incremental
/// check, with Melan's limits beside them (shakedown.hpp gives the three checks together).

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "plasticity/classify.hpp"
#include "plasticity/melan.hpp"

namespace shakedown::plasticity {

// ---------------------------------------------------------------------------------------
// 3. Limits on the DEM loading path
// ---------------------------------------------------------------------------------------

/// Where a transition lies relative to the searched amplitude range.
enum class LimitLocation {
  inside,       ///< low < limit ≤ high, both inside [amplitude_min, amplitude_max]
  below_range,  ///< already past at amplitude_min (low = 0, high = amplitude_min)
  above_range,  ///< not reached at amplitude_max (low = amplitude_max, high = +inf):
                ///< the regimes above are absent from the model in this range
};
std::string to_string(LimitLocation location);

/// A bracketed transition in Δσ: the regime is ≤ `below` at `low` and ≥ `above` at `high`.
struct LimitBracket {
  std::string name;  ///< "elastic", "shakedown", "ratcheting", "collapse", "melan …"
  LimitLocation location = LimitLocation::above_range;
  double low = 0.0, high = 0.0;         ///< Δσ bracket [1]
  double estimate = 0.0;                ///< √(low · high) inside, else the finite end [1]
  Regime below = Regime::undetermined;  ///< regime observed at `low` (undetermined if none)
  Regime above = Regime::undetermined;  ///< regime observed at `high`
  int runs = 0;                         ///< evaluations spent on this bracket (after the scan)
  [[nodiscard]] bool found() const { return location == LimitLocation::inside; }
};

/// One evaluation of the limit search.
struct LimitSample {
  double amplitude = 0.0;  ///< Δσ [1]
  Regime regime = Regime::undetermined;
  bool clear = false;
  double confidence = 0.0;
  int runs = 0;  ///< simulate() calls it took
};

struct LimitOptions {
  double amplitude_min = 1e-8;  ///< Δσ range searched, 0 < min < max
  double amplitude_max = 10.0;
  double relative_tolerance = 1e-4;  ///< stop when high / low − 1 ≤ this, in [1e-12, 1)
  int scan_per_decade = 1;           ///< initial log-uniform scan, ≥ 1 point per decade
  ClassifiedRunOptions run;          ///< how each amplitude is run and classified
  MelanOptions melan;                ///< for the Melan limits
  /// Called after every evaluation (optional).
  std::function<void(const LimitSample& sample, int evaluations)> progress;
};

/// The transitions of the DEM path cyclic_biaxial_path(p0, Δσ, period, ·):
///   elastic    sup{Δσ: elastic}                          (Mróz, stress form: 2 R_1 / P0)
///   shakedown  sup{Δσ: regime ≤ elastic shakedown}       (                   4 R_1 / P0)
///   ratcheting sup{Δσ: regime ≤ plastic shakedown}       onset of accumulation
///   collapse   sup{Δσ: regime ≤ ratcheting}              (                   2 R_n / P0)
/// Each is found by bisection of log Δσ on "regime > k", reusing every earlier evaluation.
/// A regime that exists only for a band of Δσ narrower than the tolerance can be missed.
struct ShakedownLimits {
  LimitBracket elastic, shakedown, ratcheting, collapse;
  /// Melan's static limits on the same path (bisection of melan_check, no runs):
  /// sup{Δσ: elastic shakedown guaranteed} and inf{Δσ: failure surface reached}.
  LimitBracket melan_shakedown, melan_failure;
  /// With a threshold on the recall (model.hpp): sup{Δσ: MelanResult::ratchet_free}, the
  /// static ratcheting limit (docs/plasticity.md §7); not searched (location above_range,
  /// runs 0) without a threshold, where it is the shakedown limit.
  LimitBracket melan_ratcheting;
  /// Whether some evaluation found each regime (indexed by Regime, undetermined last).
  std::array<bool, 6> present{};
  std::vector<LimitSample> samples;  ///< every evaluation, in order
  Integrator integrator = Integrator::exact;
  int evaluations = 0;   ///< amplitudes classified
  int runs = 0;          ///< simulate() calls in total
  int unclear = 0;       ///< evaluations whose classification was not clear at max_cycles
  bool monotone = true;  ///< the regimes found increase with Δσ (assumed by the bisection)
  double wall_seconds = 0.0;
  [[nodiscard]] bool has(Regime r) const { return present[static_cast<int>(r)]; }
};

/// Finds the limits of `model` on the DEM path with confining stress σ_1 = P0 = p0 > 0 and
/// period > 0. Each amplitude starts from the virgin state and is run by run_until_classified
/// with options.run; note that a run also ends as collapse when |γ| or |ε_v| passes
/// run.integration.collapse_strain (0.5 by default), so fast ratcheting over max_cycles can
/// put the collapse limit below the failure / saturated-recall limit (lift collapse_strain
/// to see the latter). An interrupted run throws like a failed one.
/// Throws Error on invalid options or when a run at some Δσ fails numerically (naming Δσ).
ShakedownLimits find_limits(const ModelParameters& model, double p0, double period,
                            const LimitOptions& options = {});

}  // namespace shakedown::plasticity
