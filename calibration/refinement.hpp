#pragma once
/// @file
/// Where a DEM sweep should run next to narrow its onsets (docs/calibration.md "Refining a
/// sweep"). A sweep is refined in rounds: after each round every run so far is classified
/// and each onset estimated (dem_limits); plan_refinement then either stops or names the runs
/// of the next round. It is a function of the runs' verdicts and the design alone, never of
/// who made the runs or when, so a refined sweep is the same for any number of processes.
///
/// For each onset asked for whose estimate is not yet narrow (OnsetStatus), the region of Δσ
/// where it lies is its interval (or, for a bound, the sampled range on the bound's side):
///   - **amplitudes** go between neighbouring amplitudes of the design, inside the region,
///     whose runs disagree (not all on one side of the boundary at both), at the geometric
///     mean rounded to 3 significant digits, on every sample of the sweep; only where the two
///     are more than √ratio apart and, once the estimate has a spread between samples, more
///     than that spread apart in ln Δσ (a finer pair then narrows each sample's own onset
///     less than a sample more narrows their spread);
///   - **samples** (new seeds, after the largest) are added where an ensemble splits in the
///     region (runs at one amplitude on both sides), run at every amplitude of the design
///     from the last one below the region whose runs are all short of the boundary to the
///     first one above it whose runs are all beyond, so that each new sample brackets its
///     own onset;
///   - a **bound** with no run beyond (or none short of) the boundary widens the range: one
///     amplitude at extend_factor × the largest (≤ 100) or the smallest / extend_factor.
/// The round is cut to the budget in whole units (one new amplitude on every sample, one new
/// sample at its amplitudes; amplitudes first, in ascending order, then samples). Where the
/// region has no amplitude with every run short of the boundary below it (or past it above
/// it), a new sample also runs one step beyond the range there, so that its own onset is
/// bracketed too.

#include <cstdint>
#include <string>
#include <vector>

#include "calibration/dem_regimes.hpp"

namespace shakedown::calibration {

struct RefineOptions {
  double ratio = 1.5;  ///< an onset is narrow when its interval's high / low ≤ this, > 1
  /// The onsets to narrow (default: all three).
  std::vector<Onset> onsets{kOnsets.begin(), kOnsets.end()};
  int max_runs = 0;               ///< runs of the whole sweep at most (0: no limit)
  double max_core_seconds = 0.0;  ///< core-seconds of the whole sweep at most (0: no limit)
  int max_rounds = 8;             ///< rounds after the first pass, ≥ 1
  int samples_per_round = 2;      ///< new samples where an ensemble splits, ≥ 1
  double extend_factor = 2.0;     ///< the step beyond the sampled range for a bound, > 1
};

/// Checks the options; throws Error naming `where` (e.g. "dem sweep --refine") and the
/// allowed range.
void validate(const RefineOptions& options, const std::string& where);

/// Why a refinement stopped.
enum class RefineStop {
  none,     ///< it goes on: the plan's runs come next
  narrow,   ///< every onset asked for is within the ratio
  runs,     ///< the run budget is spent (no unit of the next round fits)
  time,     ///< the core-second budget would be exceeded by the next round
  rounds,   ///< max_rounds rounds were made
  nothing,  ///< no run can narrow what is left (see the reason)
};
/// "going on", "narrow", "run budget", "core-second budget", "rounds", "nothing to add".
std::string to_string(RefineStop stop);

/// One run the plan adds, and why.
struct PlannedRun {
  std::uint64_t seed = 0;
  double amplitude = 0.0;
  std::string reason;  ///< e.g. "between 0.3 and 0.5 (ratcheting)"
};

/// How far one onset is from narrow.
struct OnsetStatus {
  Onset onset = Onset::ratcheting;
  OnsetEstimate estimate;
  double width = 0.0;  ///< high / low of its interval or bound (inf for a one-sided bound)
  bool narrow = false;
};

/// What the sweep does so far: its samples in order and what it has cost.
struct RefineState {
  std::vector<std::uint64_t> seeds;  ///< every sample of the design so far, in order
  std::vector<PlannedRun> design;    ///< every run of the design so far (reasons unused)
  int round = 0;                     ///< rounds made after the first pass
  int runs = 0;                      ///< runs made so far (every round)
  double core_seconds = 0.0;         ///< their summed wall-clock time (one core each) [s]
  /// The longest of them [s]: what a new run is costed at against max_core_seconds (runs
  /// near the onsets run their full length; a collapse ends early).
  double longest_run_seconds = 0.0;
};

struct RefinePlan {
  RefineStop stop = RefineStop::none;
  std::string reason;                ///< one sentence: why it stops, or what the round does
  std::vector<OnsetStatus> onsets;   ///< the onsets asked for, in kOnsets order
  std::vector<PlannedRun> runs;      ///< the next round (empty when it stops)
  std::vector<std::uint64_t> seeds;  ///< the new samples among them, in order
};

/// The next round of a sweep whose runs so far are `limits` (dem_limits of every run of the
/// design, each with its sample's seed). Throws Error for invalid options or a design with
/// no sample.
RefinePlan plan_refinement(const DemLimits& limits, const RefineState& state,
                           const RefineOptions& options = {});

/// An onset's width: high / low of the estimate's interval (estimated, between), inf for a
/// bound or an unplaced onset.
double onset_width(const OnsetEstimate& estimate);

}  // namespace shakedown::calibration
