#pragma once
/// @file
/// The DEM side of the shakedown limits: the regime of each DEM run from its per-cycle
/// data, the verdict per amplitude over an ensemble of samples, and the onsets as intervals
/// between amplitudes of the sweep.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "calibration/arctan_law.hpp"
#include "calibration/dem_run.hpp"
#include "calibration/onset_estimate.hpp"
#include "plasticity/limits.hpp"

namespace shakedown::calibration {

/// Regimes a DEM run can show (docs/physics.md §2.5), by severity.
enum class DemRegime {
  viscous_shakedown,     ///< no contact slides after a transient: purely viscous dissipation,
                         ///< Λ independent of Δσ, the permanent strain only wanders
  plastic_shakedown,     ///< contacts slide, the strain rate decays to ~0
  ratcheting,            ///< post-compaction then a small nearly constant rate
  incremental_collapse,  ///< the rate does not decay, or the run collapsed
};
/// "viscous shakedown", "plastic shakedown", "ratcheting", "incremental collapse".
std::string to_string(DemRegime regime);

/// The three onsets the two sides are compared on: the smallest Δσ from which a run's regime
/// is at least the DemRegime of the same value. The model's vocabulary (plasticity::Regime,
/// ShakedownLimits) maps onto it so: its elastic and elastic shakedown are the DEM's viscous
/// shakedown (nothing slides in the settled cycle), the other regimes have the same names,
/// and its limits `shakedown`, `ratcheting`, `collapse` are these three onsets
/// (model_limit()).
enum class Onset {
  plastic_shakedown = static_cast<int>(DemRegime::plastic_shakedown),
  ratcheting = static_cast<int>(DemRegime::ratcheting),
  incremental_collapse = static_cast<int>(DemRegime::incremental_collapse),
};
inline constexpr std::array<Onset, 3> kOnsets = {Onset::plastic_shakedown, Onset::ratcheting,
                                                 Onset::incremental_collapse};
/// "plastic shakedown", "ratcheting", "incremental collapse": the regime the onset begins.
std::string to_string(Onset onset);
/// The regime the onset begins.
constexpr DemRegime first_regime(Onset onset) {
  return static_cast<DemRegime>(onset);
}
/// The model's limit of the onset, and its name among ModelLimits::names ("shakedown",
/// "ratcheting", "collapse").
const plasticity::LimitBracket& model_limit(const plasticity::ShakedownLimits& limits, Onset onset);
std::string model_limit_name(Onset onset);

/// How a DEM run is classified (docs/calibration.md §5).
///
/// Evidence, from the /cycles table of the run (N = 1 … cycles):
///   tail      the last `tail_cycles` cycles (0: the last third, at least 3 when the run
///             has them); all figures below are averaged over it, because a single cycle is
///             noisy (Λ_N above all at small Δσ, where loop areas are tiny);
///   n_s       mean of sliding_fraction_max over the tail;
///   Λ         mean of Lambda over the tail (cycles with Λ_N = NaN are left out);
///   ε_r       mean resilient_strain over the tail;
///   rate      least-squares slope of γ_N against N over the tail (the mean of dγ/dN,
///             robust against the scatter of single cycles), bursts included;
///   bursts    cycles of the tail whose increment γ_N − γ_{N−1} differs from the tail's
///             median increment by more than burst_factor robust standard deviations
///             (1.4826 × the median absolute deviation of the increments, at least
///             ratchet_threshold · ε_r), in runs of consecutive cycles with at least
///             burst_settle_cycles ordinary cycles before and after each (an excursion that
///             settled: a run at the start of the tail is the end of the transient, one at
///             its end has not settled — both stay in the rate), the last of them within the
///             first half of the tail (bursts that recur into its second half are how the
///             strain accumulates, a stick-slip ratchet: none is counted), and together at
///             most burst_fraction_max of the tail (more often, likewise); burst_strain is
///             their summed excess over the median increment;
///   steady    the least-squares slope of γ_N with the bursts' excess taken out (= rate
///             when there is no burst): the sustained rate; rate_ratio = |steady| / ε_r;
///   decay     steady rate over the last third / over the middle third of the run, each
///             with its own bursts taken out (so a settled burst in the middle third changes
///             the decay even when the tail has none) (signed; NaN below 6 cycles, and then the
///             trend tests 4, 5b are skipped): ≈ 1 for a steady rate, → 0 for a decaying one (< 0
///             if it reverses), > 1 for an accelerating one.
/// Decision, in this order (the first that applies):
///   1. /meta collapsed                                               → incremental collapse
///   2. n_s < sliding_threshold                                       → viscous shakedown
///      (nothing slides: the dissipation is viscous and whatever γ_N does is wander — at
///      small Δσ ε_r is tiny, so the rate ratio of a wandering strain means nothing)
///   3. rate_ratio ≤ ratchet_threshold                                → plastic shakedown
///   4. decay < decay_threshold                                       → plastic shakedown
///      (the rate is still falling fast: the run is in its post-compaction phase and shows
///      no steady accumulation yet; the reason says so)
///   5. (a) rate_ratio ≥ collapse_rate, (b) decay ≥ growth_threshold,
///      or (c) Λ ≥ lambda_collapse                                        → incremental collapse
///      (fast, accelerating, or dissipating more than the loading work — docs/physics.md §2.5)
///   6. otherwise                                                     → ratcheting
/// Defaults and why:
///   sliding_threshold 1e-3 — a 400-disk sample has ~800 contacts, so n_s < 1e-3 means
///     fewer than one sliding contact at the peak of the average tail cycle;
///   ratchet_threshold 1e-3 — a permanent strain of 0.1 % of the resilient strain per
///     cycle needs 1000 cycles to add one resilient strain: below it the loops are closed
///     to the resolution of a few hundred cycles of DEM;
///   decay_threshold 0.5 — the rate halves between the middle and the last third; a
///     steady rate gives 1 ± its scatter;
///   collapse_rate 0.05 — one resilient strain of permanent strain every 20 cycles;
///   growth_threshold 2 — the rate doubles between the middle and the last third;
///   lambda_collapse 1 — a loop that dissipates more than the work put in on loading
///     (Λ > 1) only happens while the sample flows.
///   burst_factor 5 — a Gaussian scatter of the increments exceeds 5 standard deviations
///     once in ~3·10⁶ cycles, so a pure noise series shows no burst;
///   burst_settle_cycles 3 — "then settling": three ordinary cycles on either side;
///   burst_fraction_max 0.25 — bursts in more than a quarter of the cycles are a rate (a
///     stick-slip ratchet), not intermittency.
/// A burst lasting most of the tail cannot be told from a rate by the tail alone.
/// The post-compaction law γ_N = a arctan(b N + c) + d is fitted (fit_arctan_law) for
/// plastic shakedown and ratcheting runs, over cycles arctan_first_cycle … N_e − 1, N_e the
/// first cycle at or after the rate's peak whose dγ/dN (3-cycle running mean) falls below
/// arctan_rate_factor × max(|tail rate|, ratchet_threshold · ε_r): the transient before
/// the steady rate takes over. A window shorter than arctan_min_cycles gets no fit (the
/// ArctanFit's note says why); check rms_relative before trusting a fit.
struct DemClassifyOptions {
  double sliding_threshold = 1e-3;   ///< n_s over the last cycles below this: nothing slides
  double ratchet_threshold = 1e-3;   ///< |dγ/dN| / resilient strain over the last cycles above
                                     ///< this: accumulation (ratcheting or collapse)
  double decay_threshold = 0.5;      ///< rate(last third) / rate(middle third) below this: the
                                     ///< rate is still decaying → plastic shakedown
  double collapse_rate = 0.05;       ///< |dγ/dN| / resilient strain above this and not decaying
  int tail_cycles = 0;               ///< cycles judged at the end (0: the last third)
  double growth_threshold = 2.0;     ///< decay above this: accelerating → incremental collapse
  double lambda_collapse = 1.0;      ///< tail Λ at or above this with accumulation → collapse
  double arctan_rate_factor = 3.0;   ///< end of the arctan window (see above), > 1
  int arctan_first_cycle = 1;        ///< first cycle of the arctan window, ≥ 1
  int arctan_min_cycles = 6;         ///< fewer cycles in the window: no fit
  double burst_factor = 5.0;         ///< an increment this many robust std devs off: a burst
  int burst_settle_cycles = 3;       ///< ordinary cycles needed before and after a burst, ≥ 1
  double burst_fraction_max = 0.25;  ///< bursts in more of the cycles: none counted (a rate)
};

/// The verdict for one DEM run, with its evidence.
struct DemClassification {
  std::string file;
  double amplitude = 0.0;
  std::int64_t sample_seed = -1;  ///< the run's DemRun::sample_seed (−1: unknown)
  DemRegime regime = DemRegime::viscous_shakedown;
  std::string reason;             ///< one sentence with the figures
  double sliding_fraction = 0.0;  ///< mean n_s over the tail
  double lambda = 0.0;            ///< mean Λ over the tail (NaN if no finite Λ_N)
  double rate = 0.0;              ///< least-squares slope of γ_N over the tail, bursts
                                  ///< included [1 per cycle]
  double steady_rate = 0.0;       ///< the same with the bursts taken out: the sustained rate
                                  ///< the regime is judged on [1 per cycle]
  double rate_ratio = 0.0;        ///< |steady_rate| / resilient strain
  int burst_cycles = 0;           ///< burst cycles in the tail (see DemClassifyOptions)
  double burst_strain = 0.0;      ///< their summed excess over the median increment [1]
  double decay = 0.0;             ///< steady rate(last third) / steady rate(middle third)
  ArctanFit arctan;
  int cycles = 0;
  double resilient_strain = 0.0;  ///< mean over the tail [1]
  int tail_first = 0;             ///< first cycle of the tail
  bool collapsed = false;         ///< /meta collapsed
};

/// Classifies one run (see DemClassifyOptions). Needs the /cycles columns gamma,
/// resilient_strain and sliding_fraction_max (Lambda is used when present); throws Error
/// naming the file and the column otherwise. A run with no complete cycle is incremental
/// collapse if it collapsed, else an Error (nothing to judge).
DemClassification classify_dem_run(const DemRun& run, const DemClassifyOptions& options = {});

/// The verdict at one amplitude over the samples (seeds) run there: the regime most of
/// them show and how many agree. A tie goes to the more severe regime (a limit read from it
/// is then on the safe side).
struct AmplitudeVerdict {
  double amplitude = 0.0;
  DemRegime regime = DemRegime::viscous_shakedown;
  int samples = 0;                        ///< runs classified at this amplitude
  int agreeing = 0;                       ///< of them, the runs showing `regime`
  std::array<int, 4> counts{};            ///< runs per regime, in DemRegime order
  double rate_mean = 0.0;                 ///< mean over the samples of the tail rate [1 per cycle]
  double rate_std = 0.0;                  ///< its sample standard deviation (NaN for one sample)
  double rate_min = 0.0, rate_max = 0.0;  ///< smallest and largest tail rate
  [[nodiscard]] double confidence() const {
    return samples > 0 ? static_cast<double>(agreeing) / samples : 0.0;
  }
};

/// One sample's own onset: (low, high] from its runs alone (high = inf if none reaches it).
struct SampleInterval {
  std::int64_t seed = -1;  ///< the sample's /meta sample_seed
  double low = 0.0, high = 0.0;
};

/// A limit between two regimes as an interval of Δσ.
struct AmplitudeInterval {
  Onset onset = Onset::plastic_shakedown;
  std::string name;    ///< to_string(onset)
  double low = 0.0;    ///< largest amplitude below the onset (0 if none)
  double high = 0.0;   ///< smallest amplitude at or above it (inf if none)
  bool found = false;  ///< both ends are runs of the sweep
  /// No run above `high` falls back below the onset's regime and none below `low` reaches
  /// it (false in a non-monotone sweep: the interval is then the first crossing).
  bool monotone = true;
  /// How sure the ensemble is of each end: the fraction of the samples at `low` whose
  /// regime is below the onset, and of those at `high` whose regime is at or above it
  /// (1 with a single sample; NaN for an end that is not a run).
  double confidence_low = 1.0, confidence_high = 1.0;
  int samples_low = 0, samples_high = 0;  ///< samples at each end (0: not a run)
  /// In an ensemble whose runs name their sample (sample_seed ≥ 0 at every run): each
  /// sample's own onset, by seed, on the amplitudes of the verdicts, for the samples with
  /// one classified run at every amplitude (empty if fewer than two). Their spread is how
  /// well the ensemble brackets the onset.
  std::vector<SampleInterval> per_sample{};
  /// Δσ₅₀ of the onset from every classified run (every sample, every amplitude): each
  /// sample's runs (by seed) bracket its own onset, and ln(onset) over the samples is fitted
  /// as a normal to these intervals (onset_estimate.hpp), or a bound where the runs cannot
  /// place it. A run without a seed is a sample of its own.
  OnsetEstimate estimate{};
};

/// The DEM side of the limits. Runs at the same amplitude (an ensemble of samples) are
/// one amplitude's verdict (AmplitudeVerdict, majority regime). For each onset k (plastic
/// shakedown, ratcheting, incremental collapse, in severity order): high = the smallest
/// amplitude whose verdict is at least k, low = the largest amplitude below it (whose
/// verdict is then below k). Each onset's estimate is fitted to every run on its own,
/// not to the verdicts.
struct DemLimits {
  std::vector<DemClassification> runs;       ///< every run, sorted by amplitude (stable)
  std::vector<AmplitudeVerdict> amplitudes;  ///< one per amplitude, ascending
  std::vector<AmplitudeInterval> limits;     ///< onsets of plastic shakedown, ratcheting, collapse
  bool monotone = true;                      ///< verdicts increase with Δσ
  /// Empty when monotone; else one sentence per inversion: "Δσ = … (ratcheting) is followed
  /// by Δσ = … (plastic shakedown)".
  std::vector<std::string> inversions;
  /// Runs left out: stopped early without collapsing (interrupted, numerical failure), so
  /// their short series say nothing about the regime. One sentence each.
  std::vector<std::string> excluded;
  int samples_max = 1;  ///< the most samples at any amplitude (1: no ensemble)
};
/// Classifies every run, forms the verdict per amplitude and brackets the onsets; runs
/// that stopped early without collapsing are left out (DemLimits::excluded). Amplitudes
/// are the same when they differ by at most 1e-9 relative. Throws Error for an empty list
/// or no run left.
DemLimits dem_limits(const std::vector<DemRun>& runs, const DemClassifyOptions& options = {});

/// The same from runs already classified (any order; each with its sample_seed): the
/// verdicts, onsets and estimates of dem_limits, with nothing excluded. Throws Error for an
/// empty list.
DemLimits dem_limits(std::vector<DemClassification> classified);

}  // namespace shakedown::calibration
