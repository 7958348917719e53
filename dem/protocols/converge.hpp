#pragma once
/// @file
/// Convergence in the loading period (and optionally the time step) of a cyclic run:
/// from one packing, the same amplitude at periods t0, 2 t0, 4 t0, … until the measures
/// after K cycles stop changing (docs/dem.md, "Is a run quasi-static?").
///
/// Measures of a run after K cycles: γ_K (permanent deviatoric strain at the end of cycle
/// K), Λ (median Λ_N over the last max(1, K/3) cycles) and the resilient strain (median
/// over the same cycles). The change from the run at period P/2 to the run at P is
///   γ:          |γ_K(P) − γ_K(P/2)| / max(|γ_K(P)|, |γ_K(P/2)|, resilient strain(P))
///   Λ:          |Λ(P) − Λ(P/2)| / max(|Λ(P)|, |Λ(P/2)|, lambda_floor)
///   resilient:  |ε_r(P) − ε_r(P/2)| / max(ε_r(P), ε_r(P/2))
/// (the floors keep a drift of γ_K far below the loop, or a Λ near zero, from being
/// judged as a relative change of noise). The smallest converged period is the first P/2
/// whose three changes to P are all within the tolerance; the smallest quasi-static period
/// the first that is converged and passes the quasi-static criterion
/// (dem/protocols/quasi_static.hpp). A run that failed numerically at a short period is a row that
/// is not converged.

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "common/table.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {

/// What the study runs and how it judges.
struct ConvergenceOptions {
  double amplitude = 0.1;                 ///< Δσ of every run
  int cycles = 15;                        ///< K
  double tolerance = 0.05;                ///< largest relative change of a converged period
  double lambda_floor = 0.1;              ///< Λ changes are relative to at least this
  int max_doublings = 6;                  ///< periods up to t0 · 2^max_doublings
  std::vector<double> time_step_factors;  ///< extra runs at the converged period
  int jobs = 1;                           ///< runs at a time (one thread each)
  const std::atomic<bool>* interrupt = nullptr;
  /// Called (from the calling thread) when a run is done, e.g. to write it.
  std::function<void(const Scene&, const RunResult&)> on_run;
  /// Progress of each running run (from worker threads: must be thread-safe).
  std::function<void(double period, const CycleProgress&)> progress;
};

/// One run of the study.
struct ConvergenceRow {
  double period = 0.0;                                ///< loading period [time]
  double time_step_factor = 0.0;                      ///< integration.time_step_factor of the run
  double gamma = 0.0, lambda = 0.0, resilient = 0.0;  ///< measures after K cycles
  /// Changes against the run before it (half the period, or the converged period at the
  /// scene's factor for a time-step row); NaN for the first run.
  double change_gamma = NAN, change_lambda = NAN, change_resilient = NAN;
  bool converged = false;  ///< all three changes within the tolerance
  RunResult result;
};

/// The study: rows in the order run (periods, then time-step factors).
struct ConvergenceStudy {
  std::vector<ConvergenceRow> rows;
  /// Smallest period whose measures agree with those at twice the period; NaN if none.
  double converged_period = NAN;
  /// Smallest period that is converged and passes the quasi-static criterion (the study
  /// doubles until it finds one); NaN if none.
  double quasi_static_period = NAN;
  bool interrupted = false;
  /// One row per run: period, factor, measures, changes, the run's quasi-static verdict.
  [[nodiscard]] Table table(const std::string& time_unit) const;
};

/// The measures after K cycles of a finished run (see the file comment).
void measures_after_cycles(const RunResult& run, double* gamma, double* lambda, double* resilient);

/// Runs the study on `packing` (the scene's loading.period is t0).
ConvergenceStudy run_convergence(const Scene& scene, const Packing& packing,
                                 const ConvergenceOptions& options);

}  // namespace shakedown::dem
