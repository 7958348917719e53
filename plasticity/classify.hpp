#pragma once
/// @file
/// The incremental shakedown check: runs of the model classified into the response
/// categories from their per-cycle series (shakedown.hpp gives the three checks together).

#include <optional>
#include <string>
#include <vector>

#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

namespace shakedown::plasticity {

// ---------------------------------------------------------------------------------------
// 2. Incremental check
// ---------------------------------------------------------------------------------------

/// Response categories of docs/physics.md §1, ordered by severity (find_limits relies on it).
enum class Regime {
  elastic,               ///< no plastic strain at all
  elastic_shakedown,     ///< plastic for finitely many cycles; dissipation per cycle → 0
  plastic_shakedown,     ///< closed dissipating loops: dissipation → D_∞ > 0, strain rate → 0
  ratcheting,            ///< strain per cycle → a positive constant
  incremental_collapse,  ///< run collapsed, or strain per cycle not decaying (growing)
  undetermined,          ///< the run failed numerically or was interrupted
};
/// "elastic", "elastic shakedown", "plastic shakedown", "ratcheting", "incremental collapse",
/// "undetermined".
std::string to_string(Regime regime);

/// Thresholds of the classification. The per-cycle series are normalised so that one set
/// of defaults fits any units:
///   dissipation ratio d_N = D_N / W_N, D_N the cycle's dissipation (the model's own
///     `dissipation` column; ∮(p dε_v + q dγ) for tables without it), W_N = max(loading
///     work, ½ q_range · resilient strain), the latter so that cycles symmetric about q = 0
///     (zero loading work) are normalised too;
///   ratchet ratio r_N = √(Δγ_N² + Δε_v,N²) / resilient strain_N (per cycle).
struct ClassifyOptions {
  /// Elastic ⇔ Σ_N D_N ≤ elastic_tolerance · Σ_N W_N (and |γ^p|, |ε_v^p| at the end ≤
  /// elastic_tolerance · resilient strain). The integrators give exactly 0 when no surface
  /// was engaged; the slack only absorbs rounding.
  double elastic_tolerance = 1e-12;
  /// Elastic vs plastic shakedown: d_∞ ≤ this ⇒ the loops stop dissipating.
  double dissipation_threshold = 1e-8;
  /// Shakedown vs ratcheting: r_∞ ≤ this ⇒ the strain stops accumulating.
  double ratchet_threshold = 1e-8;
  /// First cycles left out of the fits (cycle 1 is virgin loading); all cycles are used when
  /// fewer than skip_cycles + 3 exist.
  int skip_cycles = 1;
  /// A fitted limit counts as converged when its uncertainty is below this fraction of
  /// max(|limit|, threshold).
  double convergence_tolerance = 1e-3;
};

/// The fit of a limit to one per-cycle series s_N (N = first_cycle, first_cycle+1, …),
/// tried in this order on the last values:
///   "constant"   the last two differences are below `resolution`: s_∞ = last value;
///   growth       the last four differences all increase |s| and do not shrink, the last by
///                ≥ 0.1 % of |s|: diverging, s_∞ = last value, uncertainty = inf;
///   "aitken"     the last two ratios ρ = Δs_N/Δs_{N−1} agree to 0.1 with |ρ| < 1: Aitken Δ²
///                extrapolation, exact for s_N = s_∞ + A ρ^N (geometric approach);
///   "mean"       otherwise (scatter, e.g. integration noise): the mean of the last ≤ 8
///                values ± their largest deviation from it.
struct SeriesFit {
  std::string name;            ///< the series, e.g. "dissipation_ratio"
  std::string unit;            ///< its unit
  std::vector<double> values;  ///< s_N used for the fit
  int first_cycle = 1;         ///< the cycle of values[0]
  double limit = 0.0;          ///< fitted s_∞ (NaN with no values)
  /// Estimated error of `limit`: from the drift of the last three Aitken estimates e_k
  /// (2 |Δe_N| / (1 − |Δe_N/Δe_{N−1}|), a doubled geometric tail; rounding-small for a geometric
  /// series), else 10 % of the extrapolation distance; the last difference when not geometric.
  double uncertainty = 0.0;
  double ratio = 0.0;      ///< ρ = Δs_N / Δs_{N−1} of the last differences (0 if constant)
  bool converged = false;  ///< uncertainty ≤ convergence_tolerance · max(|limit|, scale)
  bool diverging = false;  ///< |s_N| growing steadily: the series is not settling
  std::string method;      ///< "constant", "aitken", "mean", "last value"
};

/// Fits s_∞ to `values` (see SeriesFit); differences below `resolution` count as zero and
/// `scale` is the size against which convergence is judged (the threshold for normalised
/// series).
SeriesFit fit_series_limit(std::string name, std::string unit, std::vector<double> values,
                           int first_cycle, double resolution, double scale,
                           double convergence_tolerance);

/// The verdict of the incremental check with its evidence.
struct ShakedownClassification {
  Regime regime = Regime::undetermined;
  /// Every test that decided the regime is unambiguous: the fitted limit ± uncertainty lies
  /// on one side of its threshold and the series was not still diverging (collapse status
  /// and an exactly elastic run are always clear).
  bool clear = false;
  /// Decades between the deciding fitted limit(s) and threshold(s), the smallest when
  /// several tests decided; capped at 16 (an exact 0 or a collapse status).
  double confidence = 0.0;
  std::string reason;  ///< one sentence: which test decided and with which figures

  SeriesFit dissipation;            ///< D_N [stress]: D_∞ (absolute)
  SeriesFit dissipation_ratio;      ///< d_N = D_N / W_N [1]
  SeriesFit gamma_rate;             ///< Δγ_N per cycle [1]: dγ_∞
  SeriesFit eps_v_rate;             ///< Δε_v,N per cycle [1]
  SeriesFit ratchet_ratio;          ///< r_N [1]
  double total_dissipation = 0.0;   ///< Σ_N D_N [stress]
  double total_loading_work = 0.0;  ///< Σ_N W_N [stress]
  double resilient_strain = 0.0;    ///< of the last cycle [1]
  int cycles = 0;                   ///< cycles in the table
  RunStatus status = RunStatus::complete;
};

/// Classifies a run from its /cycles table (shared columns of common/cycle_measures.hpp and,
/// if present, the model's `dissipation` column) and its status / final state:
///   status collapse                                        → incremental collapse
///   status numerical_failure, interrupted, or no cycles   → undetermined
///   Σ D ≤ elastic_tolerance Σ W, no plastic strain left    → elastic
///   r_N diverging (growing steadily) with r_N > threshold  → incremental collapse
///   r_∞ > ratchet_threshold                                → ratcheting
///   d_∞ > dissipation_threshold                            → plastic shakedown
///   otherwise                                              → elastic shakedown
ShakedownClassification classify_response(const Response& response,
                                          const ClassifyOptions& options = {});

/// How run_until_classified runs the model.
struct ClassifiedRunOptions {
  /// Integrator settings; samples_per_cycle defaults to 0 here (only /cycles is needed).
  IntegrationOptions integration = [] {
    IntegrationOptions o;
    o.samples_per_cycle = 0;
    return o;
  }();
  /// Integrator to use; default: exact when exact_supports(model, path), else cvode_bdf.
  /// (integration.integrator is ignored unless this is set.)
  std::optional<Integrator> integrator;
  ClassifyOptions classify;
  int first_cycles = 20;  ///< cycles of the first run, ≥ 3
  int max_cycles = 640;   ///< the largest run; batches double up to it (20, 40, … 640)
  /// With a CVODE integrator the thresholds are raised to at least
  /// noise_factor × integration.relative_tolerance: below that the per-cycle series are
  /// integration noise (e.g. Mróz loops that close exactly show Δγ_N ~ rtol).
  double noise_factor = 100.0;
};

/// A classified run: the verdict, the run it came from and what it cost.
struct ClassifiedRun {
  ShakedownClassification classification;
  Response response;  ///< the last (longest) run
  Integrator integrator = Integrator::exact;
  int runs = 0;               ///< simulate() calls
  long cycles_simulated = 0;  ///< Σ cycles over the runs
  double wall_seconds = 0.0;
};

/// Runs `path_shape` (its `cycles` is replaced) from the virgin state for first_cycles,
/// then twice as many, … up to max_cycles, until classify_response() is clear, the run
/// collapses, or fails. Throws Error on invalid options (first_cycles < 3,
/// max_cycles < first_cycles).
ClassifiedRun run_until_classified(const ModelParameters& model, const LoadPath& path_shape,
                                   const ClassifiedRunOptions& options = {});

/// The integrator run_until_classified uses for this model and path.
Integrator choose_integrator(const ModelParameters& model, const LoadPath& path,
                             const ClassifiedRunOptions& options);

}  // namespace shakedown::plasticity
