#pragma once
/// @file
/// The DEM onsets of another sweep, read back from its limits table (sweep_limits.csv, or
/// `dem limits -o`; ensemble.hpp limits_csv), to say how a smaller sweep's intervals compare
/// with them: the main job against the calibration study (docs/calibration.md "Against a
/// larger sweep").

#include <string>
#include <vector>

#include "calibration/dem_regimes.hpp"
#include "calibration/onset_estimate.hpp"

namespace shakedown::calibration {

/// One onset of the reference: its estimate as the table holds it (placement, median,
/// low, high, spread_ln, runs, beyond, samples, level).
struct ReferenceOnset {
  Onset onset = Onset::ratcheting;
  OnsetEstimate estimate;
};

/// A reference sweep's onsets.
struct ReferenceLimits {
  std::string file;                    ///< the table read
  std::vector<ReferenceOnset> onsets;  ///< in kOnsets order, those the table has
  int runs = 0;                        ///< runs of the reference (the largest over its onsets)
  int samples = 0;                     ///< samples of the reference (the largest over its onsets)
};

/// Reads a limits table written by limits_csv (LF or CR LF lines). Throws Error naming the
/// file (and line and column) for a missing file, a missing column, an unknown or repeated
/// onset, an unknown placement, or a number that does not parse.
ReferenceLimits read_reference_limits(const std::string& file);

/// How an onset's estimate here relates to the reference's.
enum class ReferenceRelation {
  not_compared,  ///< either side has no interval or bound (not placed, or absent)
  inside,        ///< this interval lies within the reference's
  contains,      ///< this interval contains the reference's
  overlaps,      ///< they share part of their range
  disjoint,      ///< they share none (or only an end): the two sweeps disagree on the onset
};
/// "—", "inside the reference's", "contains the reference's", "overlaps it", "disjoint".
std::string to_string(ReferenceRelation relation);

/// One onset of a sweep against the reference.
struct ReferenceComparison {
  Onset onset = Onset::ratcheting;
  OnsetEstimate here, reference;  ///< placement unplaced with runs = 0 where absent
  ReferenceRelation relation = ReferenceRelation::not_compared;
  /// high / low of each (onset_width: inf for a bound or an unplaced onset).
  double width_here = 0.0, width_reference = 0.0;
};

/// Every onset of kOnsets that `limits` or the reference has. The ranges compared are the
/// intervals (estimated, between) or bounds (above: [low, ∞), below: (0, high]).
std::vector<ReferenceComparison> compare_with_reference(const DemLimits& limits,
                                                        const ReferenceLimits& reference);

}  // namespace shakedown::calibration
