#pragma once
/// @file
/// Melan's static shakedown check of the nested-surface model (shakedown.hpp gives the three
/// checks together; docs/plasticity.md §6 what it means for each optional term).

#include <string>

#include "plasticity/model.hpp"
#include "plasticity/path.hpp"

namespace shakedown::plasticity {

// ---------------------------------------------------------------------------------------
// 1. Static (Melan) check
// ---------------------------------------------------------------------------------------

enum class MelanVerdict {
  elastic_shakedown,  ///< some admissible fixed α keeps the cycle inside surface 1: guaranteed
  not_guaranteed,     ///< no such α: the cycle dissipates for ever (plastic shakedown or worse)
  failure,            ///< the path reaches the failure surface or a saturated-recall limit
};
/// "elastic shakedown guaranteed", "elastic shakedown not guaranteed", "failure surface reached".
std::string to_string(MelanVerdict verdict);

struct MelanOptions {
  int samples_per_cycle = 4000;  ///< uniform samples of the cycle, ≥ 2 (breakpoints are added)
  int cycle = 1;                 ///< which cycle N of the path to check, 1 … path.cycles
  /// Relative slack on the comparisons (× R_1, resp. × the outer limit), so that a path that
  /// touches a limit exactly (range = 2 R_1 up to rounding) counts as inside.
  double tolerance = 1e-12;
};

/// What melan_check found. x is the driving variable (q or q/p) [x].
struct MelanResult {
  MelanVerdict verdict = MelanVerdict::not_guaranteed;
  double radius = 0.0;  ///< radius of the smallest interval holding x(t) over the cycle [x]
  double centre = 0.0;  ///< its centre: the best fixed backstress α_1 [x]
  double margin = 0.0;  ///< R_1 − radius [x]; ≥ 0 ⇔ the cycle fits in surface 1
  double x_min = 0.0, x_max = 0.0;  ///< extremes of x over the cycle [x]
  /// Bound on |α_1| from the outer structure [x]: R_n − R_1 with a failure surface, and
  /// R_j − R_1 + 1/(ζ_j c_j) for each element j with recall (j = 1: 1/(ζ_1 c_1)); +inf if none.
  double backstress_bound = 0.0;
  /// The fixed backstresses α_1 that keep the cycle inside surface 1 and are admissible:
  /// [alpha_min, alpha_max] = [x_max − R_1, x_min + R_1] ∩ [−bound, bound]; empty if min > max.
  double alpha_min = 0.0, alpha_max = 0.0;
  /// The admissible α nearest to `centre` (NaN if there is none) [x].
  double backstress = 0.0;
  /// Largest |x| the structure can carry [x]: R_n with a failure surface, R_j + 1/(ζ_j c_j)
  /// for recalled elements; +inf if none. max |x| reaching it ⇒ verdict failure.
  double outer_limit = 0.0;
  /// The cycle stays inside the virgin surface 1 (|x| ≤ R_1 with α = 0): purely elastic
  /// from the start, provided the earlier cycles did too.
  bool elastic_from_virgin = false;
  /// The loops close: no element's recall acts unevenly over the cycle, so the strain stops
  /// accumulating once the centres settle (plastic shakedown at most). An element that slides
  /// both ways in the settled cycle (half range > R_j) has its centre in [x_min + R_j,
  /// x_max − R_j]; it ratchets unless φ_j at the two ends cancels (φ_j = sign(α)⟨|α| − a_j⟩ with
  /// the long-run threshold a_j: both inside the threshold, or the cycle symmetric about 0).
  /// Without a threshold a one-sided cycle ratchets as soon as surface 1 slides both ways.
  bool ratchet_free = false;
  /// min over the elements that slide both ways in the settled cycle and have recall of
  /// a_j − max(|x_min + R_j|, |x_max − R_j|) [x] (+inf if none): ≥ 0 ⇔ every centre stays within
  /// its threshold.
  double threshold_margin = 0.0;
  int samples = 0;          ///< points used
  std::string explanation;  ///< one sentence with the figures behind the verdict
};

/// Melan's static check of cycle `options.cycle` of `path` for `model` (validated). Both
/// components must be stress-controlled (a strain-controlled path has no stress cycle
/// known in advance); in the stress_ratio form p must stay > 0. Throws Error otherwise.
/// The check is exact for the 1D model: elastic shakedown ⇔ margin ≥ 0 and the interval
/// [alpha_min, alpha_max] is non-empty (Melan for bounded kinematic hardening).
/// The optional terms (docs/plasticity.md §6): with recall fading, the recall bounds are those
/// of the faded recall r ζ_j⁰ (the state after post-compaction; r = 0 removes them); with
/// densification the virgin radii are used (radii only grow: the guarantee is conservative);
/// moduli, dilatancy and viscosity do not enter (the static check is rate independent); with
/// a threshold on the recall the saturation is a_j + 1/(ζ̃_j c_j) and ratchet_free compares the
/// settled excursions with the long-run thresholds a_j (docs/plasticity.md §7).
/// The incremental check (run_until_classified) sees all of them.
MelanResult melan_check(const ModelParameters& model, const LoadPath& path,
                        const MelanOptions& options = {});

}  // namespace shakedown::plasticity
