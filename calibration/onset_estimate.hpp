#pragma once
/// @file
/// A regime boundary of a DEM sweep as an estimate. Each sample (a seed, run at several
/// amplitudes) has one onset, at which its runs pass the boundary; ln(onset) is normal over
/// samples,
///
///     ln(onset_s) ~ N(ln Δσ₅₀, 1/β²),   so  P(a run at Δσ is beyond) = Φ(β (ln Δσ − ln Δσ₅₀)),
///
/// and 1/β is the spread of ln(onset) between samples. A sample's runs, in ascending Δσ, say
/// only in which interval of the sampled amplitudes its onset lies: (lo_s, hi_s] with hi_s
/// its smallest Δσ beyond and lo_s its largest Δσ below hi_s (lo_s = 0: beyond at its smallest
/// run; hi_s = ∞: never beyond). A sample that falls back short above hi_s (non-monotone) is
/// read at this first crossing. Δσ₅₀ and β maximise the interval-censored likelihood
///
///     ℓ(Δσ₅₀, β) = Σ_s ln[Φ(β (ln hi_s − ln Δσ₅₀)) − Φ(β (ln lo_s − ln Δσ₅₀))],
///
/// (Newton's method with step halving; concave in (β ln Δσ₅₀, β)). A run without a sample
/// (sample < 0) is a sample of its own, and then its term is that run's Bernoulli probit
/// term: a sweep without sample ids is the binomial probit fit over its runs. Δσ₅₀ has a
/// profile-likelihood interval. The rules that turn a fit into a number or a bound are
/// docs/calibration.md §5 ("Onsets as estimates"); with max lo = the largest lo_s and
/// min hi = the smallest hi_s:
///   - no sample beyond                      → bound "> largest Δσ run";
///   - every sample beyond at its smallest Δσ → bound "< smallest Δσ run";
///   - max lo < min hi (every sample's interval contains (max lo, min hi]: the runs are
///     consistent with one onset for all, the likelihood grows without limit as β → ∞; for
///     runs without samples this is complete separation) → "between" max lo and min hi;
///   - max lo = min hi (the intervals meet at that one amplitude; for runs without samples,
///     quasi-complete separation: the slope is not determined, so an interval would be the
///     probit's assumed tails, not the data) → "between" the neighbouring amplitudes of that
///     one ("<" or ">" when it is the smallest or largest);
///   - otherwise the maximum-likelihood fit, and the interval {Δσ₅₀ : 2 (ℓ̂ − ℓ_p(Δσ₅₀)) ≤ q}
///     with ℓ_p the profile log-likelihood (β maximised at each Δσ₅₀) and q the threshold at
///     the level: the χ²₁ quantile (2.7055 at 90 %) calibrated to the number of samples m,
///     m ln(1 + t²_{m−1}/(m − 1)) (3.31 for 8 samples; OnsetEstimateOptions), searched
///     within the sampled range of Δσ:
///       both ends inside the range and Δσ₅₀ inside it  → an estimate with its interval;
///       only the lower end inside                      → bound "> lower end";
///       only the upper end inside                      → bound "< upper end";
///       neither, or a fit with β̂ ≤ 0 (flat or reversed) → not placed.
/// Every figure is computed from the samples' intervals in sorted order, so the result does
/// not depend on the order of the runs nor on the values of the sample ids.

#include <cstdint>
#include <string>
#include <vector>

namespace shakedown::calibration {

/// One run's side of a boundary.
struct OnsetObservation {
  double amplitude = 0.0;  ///< Δσ of the run, > 0 [relative load amplitude, 1]
  bool beyond = false;     ///< its regime is at or above the boundary's
  /// The sample (seed) the run belongs to; runs with one id are one sample with one onset.
  /// < 0: unknown, the run is a sample of its own.
  std::int64_t sample = -1;
};

/// What the runs say about Δσ₅₀.
enum class OnsetPlacement {
  estimated,  ///< Δσ₅₀ with its interval, both inside the sampled range
  above,      ///< only a lower bound: Δσ₅₀ > low
  below,      ///< only an upper bound: Δσ₅₀ < high
  between,    ///< low < Δσ₅₀ < high from separated samples (no slope to fit)
  unplaced,   ///< the fit is flat or reversed: no bound within the sampled range
};
/// "estimated", "above", "below", "between", "not placed".
std::string to_string(OnsetPlacement placement);

struct OnsetEstimateOptions {
  double level = 0.90;  ///< coverage of the profile-likelihood interval, in (0, 1)
  /// The deviance threshold q calibrated to the m samples, m ln(1 + t²/(m − 1)) with t the
  /// two-sided Student quantile at `level` with m − 1 degrees of freedom (3.31 for m = 8;
  /// → the χ²₁ quantile as m → ∞): exact for m normal onsets observed without censoring,
  /// where the χ²₁ quantile under-covers. false: the χ²₁ quantile.
  bool small_sample = true;
};

/// The estimate of one boundary.
struct OnsetEstimate {
  OnsetPlacement placement = OnsetPlacement::unplaced;
  double median = 0.0;  ///< Δσ₅₀ (estimated only; NaN otherwise)
  /// The interval or bound: estimated: its ends; above: low (high = ∞); below: high
  /// (low = 0); between: both; unplaced: the sampled range.
  double low = 0.0, high = 0.0;
  double spread = 0.0;  ///< 1/β̂: standard deviation of ln(onset) over samples (NaN if not fitted)
  int runs = 0;         ///< runs observed
  int beyond = 0;       ///< of them, at or beyond the boundary
  int samples = 0;      ///< samples they come from (a run without a sample id is one)
  double amplitude_min = 0.0, amplitude_max = 0.0;  ///< the sampled range of Δσ
  double level = 0.90;                              ///< coverage of the interval
  double chi2_quantile = 0.0;                       ///< the χ²₁ quantile at `level`
  /// q: the deviance threshold of the interval (chi2_quantile calibrated to the samples, see
  /// OnsetEstimateOptions::small_sample; 0 without a fit)
  double threshold = 0.0;
  int iterations = 0;  ///< Newton iterations of the fit (0: no fit)
  std::string note;    ///< one sentence: why a bound, or how the interval was found
};

/// Fits the boundary from the runs (any order; see the file comment). Throws Error for no
/// run, an amplitude that is not finite and positive, or a level outside (0, 1).
OnsetEstimate estimate_onset(const std::vector<OnsetObservation>& runs,
                             const OnsetEstimateOptions& options = {});

/// "0.2315 (90 %: 0.1702 … 0.3148)", "> 0.5", "< 0.0001", "between 0.3 and 0.7",
/// "not placed"; numbers with `digits` significant digits.
std::string onset_text(const OnsetEstimate& estimate, int digits = 4);

}  // namespace shakedown::calibration
