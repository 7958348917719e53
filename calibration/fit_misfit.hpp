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

namespace shakedown::calibration::detail {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The five per-cycle measures, as /cycles column names, in measure_names() order.
constexpr int kCycleMeasures = 5;
const char* const kCycleColumn[kCycleMeasures] = {"gamma", "dgamma_dN", "resilient_strain",
                                                  "loop_dissipation", "eps_v"};
constexpr int kLoops = 5;  ///< index of "loops" in measure_names()
constexpr int kMeasures = 6;

double weight(const FitSpec& spec, int m);

/// Thrown through the objective when the interrupt flag stops a model run.
struct Interrupted {};

/// What one DEM run contributes, precomputed once per set of runs.
struct PreparedRun {
  const DemRun* run = nullptr;
  std::vector<const std::vector<double>*> dem;   ///< the kCycleColumn columns
  double scale[kMeasures] = {0, 0, 0, 0, 0, 0};  ///< s_{m,r} after the floor (0 = skipped)
  int samples = 0;                               ///< history samples per cycle
  /// Loop comparison points: DEM history row, cycle N.
  std::vector<std::pair<std::size_t, int>> loop_points;
};

struct Prepared {
  std::vector<PreparedRun> runs;
};
/// The scales and comparison points of `runs` (every problem an Error naming the file).
Prepared prepare(const FitSpec& spec, const std::vector<DemRun>& runs);

/// Runs and compares the model on every prepared run. Returns Σ e² / count, or the
/// infeasible misfit; residuals (if given) receive every e in a fixed order. With
/// `comparisons` the per-run results (and the model's response with its history at the
/// DEM samples) are kept.
struct Evaluation {
  double misfit = 0.0;
  bool feasible = true;
  std::string why;  ///< the first infeasibility
};
Evaluation evaluate(const FitSpec& spec, const Prepared& prepared,
                    const plasticity::ModelParameters& model, bool fitted, bool keep_history,
                    const std::atomic<bool>* interrupt, std::vector<double>* residuals,
                    std::vector<RunComparison>* comparisons);

/// `u` clipped to [0, 1] (NaN → 1/2).
double checked_unit(double u);

}  // namespace shakedown::calibration::detail
