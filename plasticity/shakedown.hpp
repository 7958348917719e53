#pragma once
/// @file
/// Shakedown checks of the nested-surface model (MODEL.md §1, §3), three ways:
///
///  1. static (Melan): does one fixed backstress α keep a whole stress cycle inside the
///     innermost surface, |x(t) − α| ≤ R_1, with α reachable inside the outer structure?
///     A minimum-enclosing-ball problem on the sampled driving variable x = q or q/p
///     (melan_check, built on the general minimum_enclosing_ball).
///  2. incremental: run cycles and classify the response from its per-cycle series
///     (classify_response, run_until_classified) into the four categories of MODEL.md §1
///     (Collins & Boulbibane), incremental collapse kept apart from ratcheting.
///  3. limits: the DEM amplitudes Δσ (MODEL.md §2.4) where the regime changes, by bisection
///     in log Δσ over the incremental check (find_limits), with the Melan limits beside them.
///
/// Energies are per unit volume [stress]; strains [1]; "per cycle" means per load cycle N.

#include <Eigen/Dense>

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"

namespace shakedown::plasticity {

// ---------------------------------------------------------------------------------------
// Minimum enclosing ball
// ---------------------------------------------------------------------------------------

/// The smallest closed ball containing a point set in R^d.
struct Ball {
  Eigen::VectorXd centre;  ///< centre, d components (same units as the points)
  double radius = 0.0;     ///< radius (≥ 0)
  int support = 0;         ///< number of points on the boundary that define it (1 … d+1)
};

/// The minimum enclosing ball of the columns of `points` (d × N, d ≥ 1, N ≥ 1, finite),
/// by Welzl's algorithm in Gärtner's move-to-front form: exact up to rounding (relative
/// ~1e-14 for well-spread points), expected O(N) for fixed d, recursion depth ≤ d + 1.
/// In 1D the answer is the interval [min, max]: centre (min + max)/2, radius (max − min)/2.
/// Throws Error if `points` is empty or holds a non-finite value.
Ball minimum_enclosing_ball(const Eigen::MatrixXd& points);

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
/// moduli, dilatancy and viscosity do not enter (the static check is rate independent).
/// The incremental check (run_until_classified) sees all of them.
MelanResult melan_check(const ModelParameters& model, const LoadPath& path,
                        const MelanOptions& options = {});

// ---------------------------------------------------------------------------------------
// 2. Incremental check
// ---------------------------------------------------------------------------------------

/// Response categories of MODEL.md §1, ordered by severity (find_limits relies on it).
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
struct RunOptions {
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
                                   const RunOptions& options = {});

/// The integrator run_until_classified uses for this model and path.
Integrator choose_integrator(const ModelParameters& model, const LoadPath& path,
                             const RunOptions& options);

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
  RunOptions run;                    ///< how each amplitude is run and classified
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
