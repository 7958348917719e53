#pragma once
/// @file
/// The misfit's internals (calibration/fit.hpp, "Misfit"), shared by the three sources
/// that evaluate it: fit_misfit.cpp (compare_runs), fit_optimizer.cpp (the objective) and
/// identifiability.cpp (the residual Jacobian). Not part of the public API.

#include <atomic>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "calibration/fit.hpp"
#include "calibration/validation_verdict.hpp"

namespace shakedown::calibration::detail {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The five per-cycle measures, as /cycles column names, in measure_names() order.
constexpr int kCycleMeasures = 5;
const char* const kCycleColumn[kCycleMeasures] = {"gamma", "dgamma_dN", "resilient_strain",
                                                  "loop_dissipation", "eps_v"};
constexpr int kLoops = 5;     ///< index of "loops" in measure_names()
constexpr int kTailRate = 6;  ///< index of "tail_rate": one residual per group
constexpr int kCollapse = 7;  ///< index of "collapse": one residual per collapsed group
constexpr int kMeasures = 8;

double weight(const FitSpec& spec, int m);

/// Thrown through the objective when the interrupt flag stops a model run.
struct Interrupted {};

/// What one group of runs (an ensemble of samples with one loading, or a single run)
/// contributes, precomputed once per set of runs. The model runs once per group, along
/// the first member's path.
struct PreparedGroup {
  std::vector<const DemRun*> members;  ///< ≥ 1, in the order of the set
  std::vector<int> indices;            ///< the members' indices in the set
  int cycles = 0;                      ///< complete cycles, the same in every member
  /// The compared data per measure and cycle N (index N − 1): the member's values for a
  /// single run, the ensemble centre (mean or median, FitSpec::centre) for an ensemble.
  std::vector<std::vector<double>> dem;
  /// The residual scale per measure (0 = not compared): single run s_{m,r}, the data RMS
  /// after the floor; ensemble the standard error of its centre (σ_m/√n for the mean), or the
  /// floored data RMS where the samples agree exactly (σ_m = 0).
  double scale[kMeasures] = {};
  /// The relative misfit's scale: the data RMS of `dem` after the floor (0 = not compared);
  /// for tail_rate the RMS of the members' tail rates after the floor.
  double relative_scale[kMeasures] = {};
  /// σ_m: the RMS over the compared cycles (loop samples) of the sample standard deviation
  /// across the members; for tail_rate that of the members' tail rates (NaN for a single
  /// run).
  double noise[kMeasures] = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
  int samples = 0;  ///< history samples per cycle
  /// Loop comparison points: first member's history row, cycle N; and the compared loop
  /// value there, γ(t) − γ at the cycle's start (the ensemble centre).
  std::vector<std::pair<std::size_t, int>> loop_points;
  std::vector<double> dem_loop;
  /// tail_rate: the tail's first cycle (0: not compared; the tail ends at `cycles`), the
  /// compared DEM tail rate d (the run's, or the centre of the members') and its standard
  /// error (a single run's own, an ensemble's from its spread and its members' errors; 0 if
  /// none is known). scale[kTailRate] is that error for an ensemble that has one, else the
  /// relative scale.
  int tail_first = 0;
  double dem_tail_rate = kNaN;
  double dem_tail_rate_error = 0.0;
  /// collapse: the DEM runs collapsed during cycle cycles + 1, and their strain there γ_c
  /// (NaN when they did not collapse).
  bool collapsed = false;
  double dem_collapse_strain = kNaN;
  /// The noise floor's sum over the compared points (relative_noise_floor) and their count.
  double floor_sum = 0.0;
  long floor_count = 0;
  /// Per measure, what the validation verdict reads of each compared point: its share of the
  /// floor, (w s / s_rel)² (0 without a noise estimate), and the members' deviations from
  /// their mean in e_rel's units, w (x_k − x̄) / s_rel, point-major (deviations[m][i n + k],
  /// point i, member k; empty for a single run).
  double point_floor[kMeasures] = {};
  std::vector<double> deviations[kMeasures];
};

struct Prepared {
  std::vector<PreparedGroup> groups;
  int threads = 1;  ///< groups evaluated at a time
};
/// The groups, scales and comparison points of `runs` (every problem an Error naming the
/// file).
Prepared prepare(const FitSpec& spec, const std::vector<DemRun>& runs);

/// Runs and compares the model on every prepared group (in parallel, summed in the order of
/// the groups, so the result does not depend on the thread count). Returns Σ e² / count, or
/// the infeasible misfit; residuals (if given) receive every e in a fixed order. With
/// `comparisons` the per-run results (and the model's response with its history at the
/// DEM samples) are kept, one per member of every group, in the order of the set's runs.
/// With `points` every compared point (ComparedPoint, for judge_validation) is kept, in the
/// order of the residuals (none when infeasible).
struct Evaluation {
  double misfit = 0.0;
  double relative_misfit = 0.0;  ///< Σ e_rel² / count (NaN if infeasible)
  bool feasible = true;
  std::string why;  ///< the first infeasibility
};
Evaluation evaluate(const FitSpec& spec, const Prepared& prepared,
                    const plasticity::ModelParameters& model, bool fitted, bool keep_history,
                    const std::atomic<bool>* interrupt, std::vector<double>* residuals,
                    std::vector<RunComparison>* comparisons, int only_group = -1,
                    std::vector<ComparedPoint>* points = nullptr);

/// relative_noise_floor (fit.hpp) of a prepared set.
double relative_noise_floor(const Prepared& prepared);

/// `u` clipped to [0, 1] (NaN → 1/2).
double checked_unit(double u);

}  // namespace shakedown::calibration::detail
