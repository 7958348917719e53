#pragma once
/// @file
/// Fitting the nested-surface model (plasticity/) to DEM runs with NLopt.
///
/// Parametrisation (a fit of n surfaces has at most 16 parameters, whatever n is):
///   shear_modulus G, bulk_modulus K                         [stress]
///   radius_min R_1, radius_max R_n                           [stress]
///   the moduli H_k and the radii between from the backbone (`[fit] backbone`):
///   - "geometric" (default): radii geometric from R_1 to R_n; modulus_max H_1,
///     modulus_min H_{n−1} (geometric between; H_n = 0 if failure_surface, else
///     H_n = modulus_min and geometric H_1 … H_n)            [stress]
///   - "hyperbolic": τ = G γ / (1 + γ/γ_ref), reference_strain γ_ref [1]; its asymptote
///     G γ_ref must exceed the failure stress R_n
///   - "ramberg_osgood": γ = τ/G (1 + α |τ/R_n|^(ρ−1)), ro_alpha α > 0 (plastic over
///     elastic strain at the failure stress) [1], ro_exponent ρ > 1 [1]
///     For both analytic backbones (docs/calibration.md §4) R_1 is the first yield, R_n
///     the failure stress, and the n radii are the stresses at strains geometric from
///     γ(R_1) to γ(R_n); the moduli make the nested model's monotonic curve interpolate
///     the analytic one's plastic strain (stress form only; n ≥ 2).
///   recall: ζ_j = recall · h_j / (R_n − R_j), h_j = 1/c_j — 1 makes every element
///     saturate exactly at the failure surface, 0 is pure Mróz  [1]
///   dilatancy_rate d_0, dilatancy_ratio M_d                  [1]
///   recall_threshold θ, threshold_memory β, threshold_initial [1]: the threshold on the
///     recall (plasticity/model.hpp), a_j = θ (R_n − R_j); only with recall > 0
///   and the model's optional terms (docs/plasticity.md): viscosity, recall_fading_strain,
///   recall_fading_floor, densification_hardening (with any backbone).
/// Each is fixed (`value`) or fitted within `bounds` on a `log` or `linear` scale; the
/// optimiser works on the unit cube of the fitted ones.
///
/// Misfit (docs/calibration.md §4). The runs of a set (the fitting runs, or the validation
/// runs) are first grouped: runs with the same loading — amplitude Δσ, P0 and period (from
/// /meta, to 1e-9 relative), the same applied path, cycles, collapse flag and, when loops
/// are compared, history samples at the same times — are an *ensemble* of DEM samples
/// (seeds) of one experiment; any other run is a group of its own. The model runs once per
/// group. For every group g, measure m with weight w_m > 0 and cycle N ≥ first_cycle, with
/// d_{m,N} the group's data (the run's values, or over an ensemble's n samples their mean,
/// or with centre = "median" their median, per cycle and loop point):
///   e = w_m (model_m,N − d_m,N) / s_{m,g}
/// - a single run: s_{m,g} = RMS over N of d_m,N, floored at floor_fraction × the largest
///   such RMS of that measure over the groups of the set (so a measure that is ~0 in one
///   run does not blow up): the misfit 1 means "off by the typical size of the data";
/// - an ensemble: s_{m,g} = σ_{m,g}/√n, the standard error of the mean (of the median:
///   σ_{m,g}·√(π/2n), its large-n value, for n ≥ 3; for n = 2 the median is the mean), where
///   σ_{m,g} is the measured noise — the RMS over the compared cycles of the sample standard
///   deviation across the samples (pooled over cycles because 2–5 samples give a per-cycle
///   deviation too rough to weight by). The misfit is then a reduced χ²: 1 means "off by
///   the noise of the ensemble mean". If the samples agree exactly in a measure (σ = 0:
///   no noise estimate) it keeps the single-run scale.
/// measures: gamma (γ_N), dgamma_dN, resilient_strain, loop_dissipation, eps_v, and
/// optionally `loops` (γ(t) − γ at cycle start, point by point at the DEM history
/// samples of every `loop_every`-th cycle; scaled as a single run by the group's resilient
/// strain RMS, as an ensemble by its own noise), and `tail_rate`, one residual per group:
/// - the tail: the cycles the DEM regime classification judges (DemClassifyOptions'
///   default tail_cycles: the last third of the group's cycles, at least 3), from
///   first_cycle on; at least 3 cycles, else not compared;
/// - a run's tail rate r: the least-squares slope of γ_N against N over the tail, with its
///   standard error s_r allowing for the cycles' autocorrelation (AR(1) residuals,
///   calibration/detail/tail_rate.hpp); the model's: the same slope of its γ_N over the
///   same cycles;
/// - the group's d: a single run's r; an ensemble's mean (median) of its members' r, with
///   the error of that centre s = √(max(σ_r², mean s_r²) / n) (× √(π/2) for the median of
///   n ≥ 3), σ_r the sample standard deviation of the members' r: the spread between the
///   samples, which already holds each run's own error, but not below what those errors
///   alone imply (2–5 samples can by chance agree more closely than their errors allow);
/// - e = w (model − d) / s for an ensemble; a single run is scaled, like its other measures,
///   by its floored data size, so that its misfit stays scale-free; its s_r enters the noise
///   floor. The data size is the RMS of the members' r (a single run's |r|: the data RMS of
///   the one compared value), floored at floor_fraction × the largest over the groups of
///   the set; not the centre's |d|, which is near 0 when samples ratchet in opposite senses.
///   An error 0 (or below round-off) is no error estimate: that ensemble keeps the
///   single-run scale.
/// The model lacking a cycle of the tail (it collapsed earlier) costs e = w.
/// `collapse`, one residual per group of DEM runs that collapsed (their strain passed the
/// DEM's cap during cycle N_c = cycles + 1, the first cycle they did not close; a run that
/// collapsed in its first cycle has only this residual):
/// - γ_c: the DEM's strain at the collapse, max(|γ|, |ε_v|) at its last history row (the
///   step that passed the cap; without a history, at its last complete cycle), an
///   ensemble's the mean over its members;
/// - the model runs on through cycle N_c; γ_m, its largest strain in N_c, is
///   max(|γ_N + resilient strain_N|, |γ_N|, |ε_v,N|) (γ_N plus the part recovered on
///   unloading is the cycle's peak γ); a model that collapsed by then (any cause) has e = 0,
///   one whose solver gave up in N_c has e = w (not infeasible);
/// - otherwise e = w max(0, log10(γ_c / γ_m)): a model that ratchets, but a decade too slowly
///   to fail where the DEM failed, costs w — as much as a point off by its scale. Its scale
///   and relative scale are the same (one decade); it carries no noise estimate (a collapse
///   is not repeated within a run), so the noise floor counts it with 0 and the validation
///   verdict leaves it out. Runs that collapsed in their first cycle are grouped by loading
///   (not otherwise: they compare nothing else).
/// Without it a collapse in cycle 1 compares nothing and a later one compares only the
/// cycles before it: a fit would not learn where the material fails.
/// The misfit is Σ e² / (number of residuals), summed over the groups in order
/// (bit-identical for any thread count).
/// Beside it, the *relative misfit* is the same sum with every scale replaced by the
/// floored data RMS of the compared data (the single-run scale; for tail_rate the floored
/// RMS of the members' tail rates): scale-free, equal to the misfit for single runs, and
/// what "validation misfit ≤ 0.05" is judged on.
/// Parameters at which a model run fails or collapses where the DEM did not are
/// infeasible: misfit = infeasible_misfit (counted, never thrown). A model that collapses
/// when the DEM run also collapsed is compared over the cycles both have; each cycle the
/// DEM has and the model lacks counts as one residual e = w_m per compared measure (and
/// per loop sample), so that collapsing early never pays. A measure whose scale is 0 in
/// every group of the set is not compared. Runs without a complete cycle are skipped.
///
/// Fit file (TOML): its keys, their defaults and allowed ranges are fit_file_keys()
/// (docs/reference.md "Fit files", `shakedown keys fit`); unknown keys are errors naming
/// file:line:column and the key, and every value is range-checked.

#include <atomic>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "calibration/dem_run.hpp"
#include "calibration/parameter_table.hpp"
#include "calibration/validation_verdict.hpp"
#include "common/key_reference.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"

namespace shakedown::calibration {

/// One model parameter of the parametrisation above.
struct ParameterSpec {
  std::string name;  ///< one of parameter_names()
  bool fitted = false;
  double value = 0.0;               ///< used when not fitted; the start when fitted (0 = centre)
  double lower = 0.0, upper = 0.0;  ///< bounds when fitted (lower < upper; > 0 on log scale)
  bool log_scale = false;
  bool has_start = false;  ///< value is the start even if it is 0 (the fit file sets it)
};

/// What an ensemble's data d_{m,N} is: the mean over its samples, or the median.
enum class EnsembleCentre { mean, median };
/// "mean", "median": the fit file's [misfit] centre.
std::string to_string(EnsembleCentre centre);

/// What a fit file says (fit_file_keys()). Relative file names are resolved beside it.
struct FitSpec {
  std::string source;                        ///< the fit file (for messages)
  std::vector<std::string> fit_runs;         ///< DEM files fitted
  std::vector<std::string> validation_runs;  ///< DEM files judged, not fitted
  int surfaces = 8;                          ///< n, 1 … 50
  bool failure_surface = true;               ///< H_n = 0
  plasticity::SurfaceForm form = plasticity::SurfaceForm::stress;
  Backbone backbone = Backbone::geometric;  ///< [fit] backbone
  std::vector<ParameterSpec> parameters;    ///< all of parameter_table(), in its order
  // misfit
  double weight_gamma = 1.0, weight_dgamma_dN = 0.0, weight_resilient_strain = 1.0,
         weight_loop_dissipation = 1.0, weight_eps_v = 0.0, weight_loops = 0.0;
  /// The tail rate's weight. 1: its residual is a standardised error like any compared point
  /// (off by its error, it adds 1 to an ensemble's χ²), and for a rate off by δ throughout
  /// it adds at least about what dgamma_dN's residuals over the tail's cycles add (for
  /// independent increments the slope's error is one increment's over √(tail cycles); for
  /// noise on γ_N itself it is smaller still), while the noise adds 1 instead of 1 per cycle.
  /// dgamma_dN (cycle by cycle) is 0 by default: it compares the same rate again, with
  /// that noise in every cycle.
  double weight_tail_rate = 1.0;
  /// The collapse's weight: a DEM run that collapsed (its strain passed the DEM's cap during
  /// cycle N_c) against the model's largest strain by the end of that cycle, one residual
  /// per group, w log10(γ_c / γ_model) where the model falls short (0 where it collapsed
  /// too or reached γ_c): a decade short costs as much as a point off by its scale.
  double weight_collapse = 1.0;
  int loop_every = 10;  ///< cycles between loops compared point by point
  int first_cycle = 1;  ///< cycles before it are not compared
  double floor_fraction = 0.05;
  double infeasible_misfit = 1e6;
  /// The ensemble's data per cycle: its mean, or its median (the middle sample, which
  /// follows the majority when the samples split into regimes).
  EnsembleCentre centre = EnsembleCentre::mean;
  // optimiser
  std::string global_algorithm = "GN_CRS2_LM";  ///< any NLopt name ("none" to skip)
  std::string local_algorithm = "LN_BOBYQA";    ///< any NLopt name ("none" to skip)
  unsigned seed = 1;
  int max_evaluations = 3000;        ///< total over both stages
  double global_fraction = 0.6;      ///< share of evaluations for the global stage
  double max_seconds = 300.0;        ///< wall-time limit over both stages
  double relative_tolerance = 1e-7;  ///< local stage: ftol_rel and xtol_rel
  int threads = 0;                   ///< groups evaluated at a time (0: the CPU affinity's cores)
  plasticity::IntegrationOptions integration;  ///< integrator: exact where it applies
  bool auto_integrator = true;  ///< exact where exact_supports(), else cvode-bdf (ignores
                                ///< integration.integrator)
};

/// Every key of a fit file, the parameters' tables included (`shakedown keys fit`);
/// parse_fit_spec() allows these keys only.
std::vector<input::KeyDoc> fit_file_keys();

/// Reads a fit file; errors name the file, the key and the allowed range. `overrides` are
/// "table.key=value" strings (`--set`, input::apply_overrides; "parameters.recall.value=0.1")
/// applied to the text before it is read.
FitSpec load_fit_spec(const std::string& path, const std::vector<std::string>& overrides = {});
/// The same from TOML text; `source` names it in errors, `directory` resolves the run files.
FitSpec parse_fit_spec(const std::string& toml_text, const std::string& source,
                       const std::string& directory,
                       const std::vector<std::string>& overrides = {});

/// Continues from an earlier fit: reads its best point from `report` (its report folder or
/// that folder's report.json, `fit.parameters`; an interrupted fit's report holds the best
/// point found before the interruption) and makes it the start of every fitted parameter
/// of `spec` (value, has_start). Parameters `spec` does not fit keep their values. Throws
/// Error naming the file if it holds no fit or a fitted parameter is missing, not finite or
/// outside `spec`'s bounds.
void start_from_report(FitSpec& spec, const std::string& report);

/// The model a parameter vector (all parameter_names(), physical values) describes.
plasticity::ModelParameters model_from_parameters(const FitSpec& spec,
                                                  const std::vector<double>& values);

/// The indices (into parameter_names()) of the fitted parameters, in order: the optimiser's
/// coordinates.
std::vector<int> fitted_indices(const FitSpec& spec);
/// All parameter_names()' physical values at the unit-cube point `unit` (one per fitted
/// parameter, each in [0, 1]; clipped); fixed parameters keep their value.
std::vector<double> parameters_from_unit(const FitSpec& spec, const std::vector<double>& unit);
/// The optimiser's unit coordinate of one fitted parameter's physical value (log or linear
/// between its bounds), and back; not clipped (parameters_from_unit clips).
double to_unit(const ParameterSpec& parameter, double value);
double from_unit(const ParameterSpec& parameter, double u);
/// The unit-cube coordinates of a full parameter vector (inverse of parameters_from_unit).
std::vector<double> unit_from_parameters(const FitSpec& spec, const std::vector<double>& values);
/// The start: each fitted parameter's value if given (has_start or ≠ 0), else its centre.
std::vector<double> start_parameters(const FitSpec& spec);
/// Every NLopt algorithm name this NLopt knows (e.g. "GN_CRS2_LM", "LN_BOBYQA").
std::vector<std::string> nlopt_algorithm_names();
/// Throws Error naming `where` and listing the valid names unless `name` is one of them
/// or "none".
void check_algorithm_name(const std::string& name, const std::string& where);

/// One run of the model along one DEM run's path, compared. Every member of an ensemble
/// gets one (with the same model response and the group's misfits).
struct RunComparison {
  std::string file;
  double amplitude = 0.0;
  bool fitted = false;  ///< a fitting (true) or validation (false) run
  /// Σ e² / count of the run's group ("Misfit"): a single run's as before; an ensemble's
  /// against its mean, scaled by the noise (a reduced χ²).
  double misfit = 0.0;
  std::vector<double> misfit_by_measure;  ///< per measure, in the order of measure_names()
  /// Σ e_rel² / count of the group: scaled by the floored data RMS of the compared data,
  /// scale-free (= misfit for a single run; NaN if infeasible).
  double relative_misfit = 0.0;
  int ensemble = 0;       ///< index of the run's group among the groups of its set
  int ensemble_size = 1;  ///< runs in the group: 1 = a single run
  /// The DEM's cycles N ≥ first_cycle the run's group compares: 0 when the run closed none
  /// from first_cycle on (e.g. it collapsed first), and then it adds nothing to the misfit.
  int compared_cycles = 0;
  /// σ_m per measure (measure_names() order): the RMS over the compared cycles (loop
  /// samples) of the standard deviation across the ensemble's samples (for tail_rate the
  /// standard deviation of the samples' tail rates), in the measure's unit; NaN for a
  /// single run.
  std::vector<double> noise_by_measure;
  /// tail_rate (see "Misfit"): the tail's first cycle (0: the measure is not compared), the
  /// model's tail rate, the group's DEM tail rate d and its standard error (a single run's
  /// own s_r, an ensemble's error of its centre) [1 per cycle]; NaN where not compared.
  int tail_first = 0;
  double model_tail_rate = std::numeric_limits<double>::quiet_NaN();
  double dem_tail_rate = std::numeric_limits<double>::quiet_NaN();
  double dem_tail_rate_error = std::numeric_limits<double>::quiet_NaN();
  /// collapse (see "Misfit"): for a group of DEM runs that collapsed, with the measure
  /// compared, the DEM's strain at the collapse γ_c and the model's largest γ_m in that
  /// cycle (NaN where not compared; γ_m = NaN too where the model collapsed first).
  double dem_collapse_strain = std::numeric_limits<double>::quiet_NaN();
  double model_collapse_strain = std::numeric_limits<double>::quiet_NaN();
  bool model_collapsed = false;  ///< the model collapsed by the end of the DEM's collapse cycle
  plasticity::Response model;    ///< the model's response (history at the DEM samples)
  bool feasible = true;
};
/// "gamma", "dgamma_dN", "resilient_strain", "loop_dissipation", "eps_v", "loops",
/// "tail_rate", "collapse" (the fit file's misfit.weights keys).
const std::vector<std::string>& measure_names();

/// The residual vector and per-run comparison of `model` against `runs` (one set: grouped
/// and scaled together), one comparison per run in the order of `runs`.
std::vector<RunComparison> compare_runs(const FitSpec& spec,
                                        const plasticity::ModelParameters& model,
                                        const std::vector<DemRun>& runs, bool fitted,
                                        std::vector<double>* residuals = nullptr);
/// The noise floor of the relative misfit on `runs` (one set): the relative misfit that a
/// model equal to the DEM's expected response would have, in expectation, because each
/// ensemble's centre carries the noise of its samples. Each compared point of an ensemble
/// adds (w_m s_{m,g} / s^rel_{m,g})² (its residual scale is the centre's standard error),
/// a single run 0 (its noise is unknown) except its tail rate, which adds (w s_r / s^rel)²
/// with its own standard error s_r, over the same count as the relative misfit. NaN
/// if nothing is compared. A relative misfit near it is as good as these samples can show;
/// it falls as 1/n with the samples per amplitude. With centre = "median" the scale is
/// still built from the samples' standard deviation, which one odd sample inflates, so the
/// floor is then on the high side.
double relative_noise_floor(const FitSpec& spec, const std::vector<DemRun>& runs);

/// Every compared point of `model` against `runs` (one set, grouped and scaled as by
/// compare_runs): its e_rel, its share of the noise floor and its samples' deviations, group
/// by group and measure by measure in cycle order (empty when the model is infeasible on a
/// group, with `why` then the reason). What judge_validation reads.
std::vector<ComparedPoint> compare_points(const FitSpec& spec,
                                          const plasticity::ModelParameters& model,
                                          const std::vector<DemRun>& runs,
                                          std::string* why = nullptr);
/// The relative misfit of `model` on `runs` judged against its noise (validation_verdict.hpp):
/// judge_validation of compare_points, not judged when the model is infeasible.
ValidationVerdict judge_against_noise(const FitSpec& spec, const plasticity::ModelParameters& model,
                                      const std::vector<DemRun>& runs);

/// The comparison of the run `file` of the set `runs`, exactly as compare_runs gives it
/// (the set's groups and scales), running the model only on that run's group: what
/// `shakedown compare --fit` reports. Throws Error if no run of `runs` is `file`.
RunComparison compare_run_in_set(const FitSpec& spec, const plasticity::ModelParameters& model,
                                 const std::vector<DemRun>& runs, bool fitted,
                                 const std::string& file);

/// One point of the optimiser's progress.
struct ProgressPoint {
  int evaluation = 0;
  double seconds = 0.0;  ///< wall time since the fit started
  double misfit = 0.0;   ///< of this evaluation
  double best = 0.0;     ///< best so far
  std::string stage;     ///< "global" or "local" (the start point: the first stage run)
};

/// Parameter uncertainty from the residual Jacobian at the optimum (finite differences
/// in the fitted parameters' scaled coordinates): covariance σ² (JᵀJ)⁻¹ with σ² = misfit
/// sum / (residuals − parameters), correlations, the parameters the data do not
/// determine (a singular vector with singular value below 1e-6 of the largest loads on
/// them, or a relative standard error above 1), and the pairs they cannot tell apart
/// (e.g. a threshold on the recall and the recall itself, where the data hold one rate).
struct Identifiability {
  std::vector<std::string> names;  ///< fitted parameters
  std::vector<double> value;       ///< physical values at the optimum
  std::vector<double> std_error;   ///< physical standard errors (log scale: value × σ_ln)
  Eigen::MatrixXd covariance;      ///< in the optimiser's coordinates
  Eigen::MatrixXd correlation;
  std::vector<double> singular_values;
  std::vector<std::string> undetermined;
  /// Pairs of fitted parameters the data cannot tell apart: the correlation of their
  /// estimates, from the shape of (JᵀJ)⁻¹ over the determined directions (so also at a
  /// zero misfit), is at least kConfoundedCorrelation in magnitude. 0.99: with two runs above
  /// the onset of ratcheting a threshold and the recall still correlate by 0.96 and are told
  /// apart; with one they correlate by 0.99997 (FitThreshold test).
  std::vector<std::pair<std::string, std::string>> confounded;
  int residuals = 0;
};
/// The correlation from which two fitted parameters count as confounded.
constexpr double kConfoundedCorrelation = 0.99;

/// The identifiability at `parameters` (all parameter_names(), physical) of `spec`'s fitted
/// parameters against `runs` (as in fit_model; 2 × fitted + 1 model evaluations of every
/// run). Central differences with step 1e-4 in unit coordinates, clipped at the bounds
/// (one-sided where a side is infeasible; a column with both sides infeasible is 0). The
/// covariance is σ² V S⁻² Vᵀ over the determined singular directions; an undetermined
/// direction (singular value < 1e-6 × the largest) gets the variance 1/12 of a uniform
/// distribution over the bounds instead. A parameter is undetermined if such a direction
/// loads on it (|v_i| > 0.3) or its relative standard error exceeds 1.
Identifiability identifiability(const FitSpec& spec, const std::vector<DemRun>& runs,
                                const std::vector<double>& parameters);

/// How a fit ended: the last stage's NLopt result (converged = ftol/xtol/stopval/success or
/// roundoff), the evaluation or time budget, the interrupt flag, or failed (NLopt failure,
/// or no feasible point found).
enum class FitStatus { converged, max_evaluations, max_time, interrupted, failed };
/// "converged", "max evaluations", "max time", "interrupted", "failed".
std::string to_string(FitStatus status);

/// A fitted parameter whose optimum lies on a bound: within kBoundDistance of 0 or 1 in
/// its unit-cube coordinate. The data pull it out of the bounds (or the bound is where the
/// misfit is flat): widen the bounds, or fix it there.
struct BoundHit {
  std::string name;       ///< the parameter
  bool upper = false;     ///< at the upper (true) or lower (false) bound
  double distance = 0.0;  ///< unit-cube distance from that bound, ≤ kBoundDistance
};
/// 1e-3 of the bounds' range (on the parameter's scale): well above where a local optimiser
/// pressed against a bound stops (0, or its xtol_rel 1e-7 away), well below any interior
/// optimum worth reporting as such.
constexpr double kBoundDistance = 1e-3;

struct FitResult {
  FitStatus status = FitStatus::failed;
  std::string message;
  std::vector<double> parameters;  ///< all parameter_names() at the best point
  plasticity::ModelParameters model;
  double misfit = 0.0;             ///< on the fitting runs: the best the optimiser saw
  double validation_misfit = 0.0;  ///< on the validation runs (NaN if none)
  /// The relative (scale-free, data-RMS-scaled) misfit at the best point on the fitting
  /// runs and on the validation runs (NaN if none, or infeasible); = misfit and
  /// validation_misfit when every group is a single run.
  double relative_misfit = 0.0, validation_relative_misfit = 0.0;
  /// relative_noise_floor of the fitting and of the validation runs (NaN if none).
  double relative_noise_floor = 0.0, validation_relative_noise_floor = 0.0;
  /// The validation misfit judged against its noise (not judged without validation runs).
  ValidationVerdict validation_verdict = validation_not_judged("no validation runs");
  std::vector<BoundHit> at_bound;  ///< fitted parameters whose optimum is on a bound
  std::vector<RunComparison> fitting, validation;
  std::vector<ProgressPoint> progress;
  Identifiability identifiability;
  int evaluations = 0, infeasible = 0;
  double seconds = 0.0;
  std::string global_algorithm, local_algorithm;
};

struct FitOptions {
  const std::atomic<bool>* interrupt = nullptr;  ///< stops the optimiser: best so far kept
  std::function<void(const ProgressPoint&)> progress;
  bool identifiability = true;  ///< computed unless the fit was interrupted or failed
};

/// Fits `spec` to `fit_runs`, judges it on `validation_runs`. Reproducible for a given
/// seed (nlopt::srand). Throws Error only for invalid input (unknown algorithm names, no
/// fitted parameter, …); an interrupted fit returns the best point with status interrupted.
/// The start point (start_parameters) is evaluated first, so every result has a best
/// point. Budget: the global stage gets round(global_fraction × max_evaluations)
/// evaluations including the start, the local stage the rest; max_seconds covers both.
FitResult fit_model(const FitSpec& spec, const std::vector<DemRun>& fit_runs,
                    const std::vector<DemRun>& validation_runs, const FitOptions& options = {});

/// One row of --compare-algorithms.
struct AlgorithmComparison {
  std::string global_algorithm, local_algorithm;
  double misfit = 0.0, seconds = 0.0;
  int evaluations = 0;
  FitStatus status = FitStatus::failed;
  std::vector<ProgressPoint> progress;
  std::string message;
};
/// Runs the same fit with each (global, local) pair, without identifiability.
std::vector<AlgorithmComparison> compare_algorithms(
    const FitSpec& spec, const std::vector<DemRun>& fit_runs,
    const std::vector<std::pair<std::string, std::string>>& algorithms,
    const FitOptions& options = {});

}  // namespace shakedown::calibration
