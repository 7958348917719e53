#pragma once
/// @file
/// `shakedown dem converge` as a library call: from one prepared (or loaded) sample, one
/// amplitude at doubling loading periods until the measures after K cycles stop changing
/// (dem/protocols/converge.hpp), then the converged period at other time-step factors if asked;
/// every run written, the study's table (converge.csv) and plot (converge.svg), the table and the
/// smallest converged and quasi-static periods as the console's answer.
///
/// Folder: packing.h5 (a prepared sample), run_t0_<period>_f_<factor>.h5 per run,
/// converge.csv, converge.svg.

#include <string>

#include "dem/protocols/converge.hpp"
#include "dem/scene/scene.hpp"
#include "pipeline/console.hpp"

namespace shakedown::pipeline {

/// A study as `shakedown dem converge` is given it; the scene holds the rest (its loading
/// period is the first one run).
struct ConvergeJob {
  double amplitude = 0.1;         ///< Δσ of every run [1], > 0 … 100
  int cycles = 15;                ///< K: cycles per run
  double tolerance = 0.05;        ///< largest relative change of a converged period
  double lambda_floor = 0.1;      ///< Λ changes are relative to at least this
  int max_doublings = 6;          ///< periods up to t0 · 2^max_doublings
  std::string time_step_factors;  ///< "0.05,0.025": the converged period again at these
  std::string folder;             ///< the output folder; "" converge
  int jobs = 0;                   ///< runs at a time; 0: one per core
};

/// What run_converge() did.
struct ConvergeOutcome {
  dem::ConvergenceStudy study;
  std::string table;  ///< converge.csv, written
  /// 0 converged; 1 not converged up to the longest period; 130 interrupted.
  int exit_status = 0;
};

/// Runs the study, telling its progress on `console`, whose interrupt stops it (the runs done
/// are written, and the table). Throws Error for bad input before any work.
ConvergeOutcome run_converge(const dem::Scene& scene, const ConvergeJob& job,
                             const Console& console);

}  // namespace shakedown::pipeline
