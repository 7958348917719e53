#pragma once
/// @file
/// The validation misfit judged against its noise (docs/calibration.md §4, "Validation
/// against its noise"). A validation misfit V (the relative misfit, Σ e_rel² / count) of an
/// ensemble's centre carries that centre's noise: its noise floor F (relative_noise_floor)
/// is what a model equal to the DEM's expected response scores in expectation. The goal
/// (kValidationMisfitGoal) applies to the systematic part, V − F, not to V.
///
/// The data are the compared points of the validation set, in blocks b = (run group,
/// measure) of K_b points in cycle order; each point has its e_rel and its floor
/// contribution f_i (the variance of e_rel under the null, from the pooled sample standard
/// deviation of the n_b samples); f_b is a block's mean, C = Σ K_b.
///
/// The noise's correlation. Along a block it is AR(1) with the lag-1 correlation φ_b of
/// the samples' deviations from their mean (the noise itself, whatever the model; the
/// residuals would read a smooth model error as correlation), so that a sum of K_b squared
/// noises has the variance 2 f_b² Q_b with
///     Q_b = tr R_b² = Σ_ij φ_b^(2|i−j|)     (K_b for independent points, K_b² for φ = 1).
/// Between blocks it cannot be estimated from 2–5 samples, and blocks of one sample share it
/// (a softer sample has a larger γ_N, resilient strain and dissipation, at every amplitude it
/// is run at): blocks whose groups share a sample (a known /meta sample_seed) form a *unit*
/// and count as fully correlated, the worst case — within a unit standard deviations add
/// (Cov ≤ sd sd), between units variances do. Exact when a unit's blocks share one noise.
///
/// Noise test. Under the null (model = expected response) e_rel = −(noise of the centre),
/// and C·V = Σ e² and C·F = Σ f_i are independent (the mean and the variances of normal
/// samples are); as scaled χ² (Satterthwaite), with the sums over units u of blocks b,
///     ν1 = (Σ_b K_b f_b)² / Σ_u (Σ_{b∈u} f_b √Q_b)²,
///     ν2 = (Σ_b K_b f_b)² / Σ_u (Σ_{b∈u} f_b √(Q_b/(n_b − 1)))²,
/// and T = V/F ~ F(ν1, ν2): exactly F(K, K(n − 1)) for one block of independent points.
/// The test passes (consistent with noise) when T ≤ the 95 % quantile.
///
/// Systematic part. With e_i = b_i + η_i (b the model's systematic error, η the noise):
///     D = V − F,   E[D] = Σ b_i² / C,
///     Var D_b = [4 f_b b_bᵀ R_b b_b + 2 f_b² Q_b n_b / (n_b − 1)] / C²
/// per block (the cross term 2 b·η, whose effective count is the mean's, K(1 − φ)/(1 + φ) for a
/// constant b; then the noise's own χ² and the floor's), combined as above; b_bᵀ R_b b_b is
/// estimated by e_bᵀ R_b e_b − f_b Q_b (unbiased; at least 0). SE = √Var D.
/// Decision: pass when D + 1.645 SE ≤ goal, fail when D − 1.645 SE > goal, else undecided;
/// then the samples per amplitude that would decide it: the smallest n' at which the bound
/// on the goal's side reaches it with D where it is, each block's f_b scaled by n_b/n' (SE
/// falls as 1/√n' where the systematic term dominates, n' = n (1.645 SE / |D − goal|)², and
/// faster where the noise term does).

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace shakedown::calibration {

/// The acceptance goal of the validation misfit's systematic part (relative, scale-free).
constexpr double kValidationMisfitGoal = 0.05;
/// The level of the noise test: a model equal to the DEM's expected response passes it with
/// this probability.
constexpr double kNoiseTestLevel = 0.95;
/// The one-sided 95 % normal quantile of the decision's bounds D ± 1.645 SE.
constexpr double kDecisionQuantile = 1.6448536269514722;
/// Samples per amplitude beyond which deciding counts as out of reach (reported as "more
/// than" it): a DEM study runs tens of samples at most.
constexpr int kSamplesOutOfReach = 1000;

/// One compared point of a set of runs, as the misfit computes it (compare_points in
/// fit.hpp): the points of one block (group, measure) come in their order along the cycles.
struct ComparedPoint {
  int group = 0;    ///< the run group (ensemble or single run) among the set's
  int measure = 0;  ///< the measure (index into measure_names()): with group, its block
  double relative_residual = 0.0;  ///< e_rel = w (model − centre) / s_rel [1]
  /// The point's share of the noise floor: the variance of e_rel if the model were the
  /// expected response, (w s / s_rel)² [1]; 0 when there is no noise estimate (a single
  /// run, or samples that agree exactly).
  double floor = 0.0;
  int samples = 1;  ///< n, the group's samples
  /// The samples' /meta sample_seed (−1 unknown), in the order of `deviations`: groups that
  /// share a known one share that sample's noise.
  std::vector<std::int64_t> sample_seeds;
  /// Each sample's deviation from the samples' mean at this point, in e_rel's units
  /// (w (x_k − x̄) / s_rel); empty for a single run. The noise's correlation along the
  /// block is estimated from them.
  std::vector<double> deviations;
};

/// What the verdict says.
enum class ValidationDecision { pass, fail, undecided, not_judged };
/// "pass", "fail", "undecided", "not judged".
std::string to_string(ValidationDecision decision);

/// One judged block (group, measure) of a verdict.
struct VerdictBlock {
  int group = 0, measure = 0;
  int unit = 0;         ///< blocks of one unit share samples: counted as fully correlated
  long points = 0;      ///< K_b
  int samples = 0;      ///< n_b
  double misfit = 0.0;  ///< Σ e² / K_b
  double floor = 0.0;   ///< f_b, the mean floor contribution
  double lag1 = 0.0;    ///< φ_b
  double squared_correlation_sum = 0.0;  ///< Q_b (K_b²/Q_b independent points)
  double systematic_form = 0.0;          ///< b_bᵀ R_b b_b, estimated (≥ 0)
};

/// The validation misfit against its noise (the file comment gives the statistics).
struct ValidationVerdict {
  ValidationDecision decision = ValidationDecision::not_judged;
  std::string reason;  ///< why it is not judged (empty when it is)
  long points = 0;     ///< compared points judged: those with a noise estimate
  /// Compared points without a noise estimate (single runs, samples that agree exactly):
  /// left out of every figure below.
  long points_left_out = 0;
  double misfit = std::numeric_limits<double>::quiet_NaN();       ///< V over the points
  double noise_floor = std::numeric_limits<double>::quiet_NaN();  ///< F over the points
  /// The smallest and largest lag-1 correlation φ_b of the noise over the blocks.
  double lag1_min = std::numeric_limits<double>::quiet_NaN();
  double lag1_max = std::numeric_limits<double>::quiet_NaN();
  // The noise test.
  double ratio = std::numeric_limits<double>::quiet_NaN();  ///< T = V/F
  double nu1 = std::numeric_limits<double>::quiet_NaN();    ///< effective independent points
  double nu2 = std::numeric_limits<double>::quiet_NaN();    ///< degrees of freedom of F
  double critical_value = std::numeric_limits<double>::quiet_NaN();  ///< F(ν1, ν2) quantile
  /// T ≤ critical_value: the misfit is what noise alone gives at kNoiseTestLevel.
  bool consistent_with_noise = false;
  // The systematic part.
  double systematic = std::numeric_limits<double>::quiet_NaN();  ///< D = V − F
  double std_error = std::numeric_limits<double>::quiet_NaN();   ///< SE(D)
  double goal = kValidationMisfitGoal;
  std::vector<VerdictBlock> judged;  ///< the blocks judged, in the order (group, measure)
  int units = 0;                     ///< units of blocks sharing samples
  int samples = 0;                   ///< samples per amplitude now: the most of any judged group
  /// Undecided: the samples per amplitude that would decide it (0 otherwise); with
  /// out_of_reach, more than kSamplesOutOfReach would be needed (or no number decides it).
  int samples_needed = 0;
  bool out_of_reach = false;
};

/// Q = Σ_{i,j<K} φ^(2|i−j|) = tr R², R the AR(1) correlation matrix of K points with lag-1
/// correlation φ (|φ| ≤ 1): the variance of a sum of K squared unit normals is 2Q.
double squared_correlation_sum(int points, double lag1);
/// K²/Q: the independent points a sum of K squared AR(1) variates is worth (K for φ = 0,
/// 1 for |φ| = 1; K (1 − φ²)/(1 + φ²) for K ≫ 1/(1 − φ²)).
double effective_points(int points, double lag1);
/// The lag-1 correlation of the noise along one block's K points (in order), from the
/// points' deviations d_ik (point i, sample k), pooled over the samples:
///     (K + 1)/K · Σ_k Σ_{i<K} d_ik d_(i+1)k / √(Σ_k Σ_{i<K} d_ik² · Σ_k Σ_{i>1} d_ik²),
/// clipped to [−1, 1] (the factor takes out the estimator's bias, about −φ/K); 0 when fewer
/// than 2 points or no deviations.
double noise_lag1_correlation(const std::vector<ComparedPoint>& block);
/// The `probability` quantile of Fisher's F distribution with (ν1, ν2) degrees of freedom
/// (real, > 0; Boost.Math).
double f_quantile(double nu1, double nu2, double probability);
/// SE(D) with `samples` per amplitude in every group, D's systematic part fixed (each block's
/// floor scaled by n_b / samples).
double projected_std_error(const ValidationVerdict& verdict, int samples);

/// Judges the compared points of a validation set (any measures, any order of the blocks;
/// within a block, in cycle order). Not judged when nothing is compared, or no point has a
/// noise estimate; a point with a non-finite residual makes it not judged.
ValidationVerdict judge_validation(const std::vector<ComparedPoint>& points,
                                   double goal = kValidationMisfitGoal);
/// A verdict not judged, for `reason`.
ValidationVerdict validation_not_judged(std::string reason);
/// Not judged because the model is infeasible on the runs; `why` is the misfit's first
/// infeasibility ("file: what happened (detail) …"), kept without its parenthesised detail.
ValidationVerdict validation_infeasible(const std::string& why);

/// The verdict in one sentence for the report's answer and the terminal: T with its test,
/// D ± SE against the goal, the decision and, undecided, the samples that would decide it.
std::string validation_verdict_text(const ValidationVerdict& verdict);

}  // namespace shakedown::calibration
