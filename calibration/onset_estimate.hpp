#pragma once
/// @file
/// A regime boundary of a DEM sweep as an estimate: the probability that a run is at or
/// beyond the boundary, fitted against ln Δσ over every run of the sweep (every sample,
/// every amplitude) by binomial maximum likelihood with a probit link,
///
///     P(beyond | Δσ) = Φ(β (ln Δσ − ln Δσ₅₀)),   β ≥ 0,
///
/// and Δσ₅₀, the amplitude at which half the runs are beyond, with a profile-likelihood
/// interval. 1/β is the spread of ln(onset) between samples. The rules that turn a fit into
/// a number or a bound are docs/calibration.md §5 ("Onsets as estimates"); in short:
///   - no run beyond                         → bound "> largest Δσ run";
///   - every run beyond                      → bound "< smallest Δσ run";
///   - complete separation (every run short lies below every run beyond: the likelihood
///     grows without limit as β → ∞)         → "between" the largest Δσ short and the
///     smallest beyond;
///   - quasi-complete separation (the runs are mixed at one amplitude only, short below it
///     and beyond above it: the slope is not determined, so an interval would be the probit's
///     assumed tail, not the data) → "between" the neighbouring amplitudes of the mixed one
///     ("<" or ">" when it is the smallest or largest);
///   - otherwise the maximum-likelihood fit, and the interval {Δσ₅₀ : 2 (ℓ̂ − ℓ_p(Δσ₅₀)) ≤ q}
///     with ℓ_p the profile log-likelihood (β maximised at each Δσ₅₀) and q the χ²₁ quantile
///     at the level (2.7055 at 90 %), searched within the sampled range of Δσ:
///       both ends inside the range and Δσ₅₀ inside it  → an estimate with its interval;
///       only the lower end inside                      → bound "> lower end";
///       only the upper end inside                      → bound "< upper end";
///       neither, or a fit with β̂ ≤ 0 (flat or reversed) → not placed.
/// Every figure is computed from the runs grouped by amplitude in ascending order, so the
/// result does not depend on the order of the runs.

#include <string>
#include <vector>

namespace shakedown::calibration {

/// One run's side of a boundary.
struct OnsetObservation {
  double amplitude = 0.0;  ///< Δσ of the run, > 0 [relative load amplitude, 1]
  bool beyond = false;     ///< its regime is at or above the boundary's
};

/// What the runs say about Δσ₅₀.
enum class OnsetPlacement {
  estimated,  ///< Δσ₅₀ with its interval, both inside the sampled range
  above,      ///< only a lower bound: Δσ₅₀ > low
  below,      ///< only an upper bound: Δσ₅₀ < high
  between,    ///< low < Δσ₅₀ < high from separated runs (no slope to fit)
  unplaced,   ///< the fit is flat or reversed: no bound within the sampled range
};
/// "estimated", "above", "below", "between", "not placed".
std::string to_string(OnsetPlacement placement);

struct OnsetEstimateOptions {
  double level = 0.90;  ///< coverage of the profile-likelihood interval, in (0, 1)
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
  double amplitude_min = 0.0, amplitude_max = 0.0;  ///< the sampled range of Δσ
  double level = 0.90;                              ///< coverage of the interval
  double chi2_quantile = 0.0;                       ///< q: the χ²₁ quantile at `level`
  int iterations = 0;                               ///< Newton iterations of the fit (0: no fit)
  std::string note;  ///< one sentence: why a bound, or how the interval was found
};

/// Fits the boundary from the runs (any order; see the file comment). Throws Error for no
/// run, an amplitude that is not finite and positive, or a level outside (0, 1).
OnsetEstimate estimate_onset(const std::vector<OnsetObservation>& runs,
                             const OnsetEstimateOptions& options = {});

/// "0.2315 (90 %: 0.1702 … 0.3148)", "> 0.5", "< 0.0001", "between 0.3 and 0.7",
/// "not placed"; numbers with `digits` significant digits.
std::string onset_text(const OnsetEstimate& estimate, int digits = 4);

}  // namespace shakedown::calibration
