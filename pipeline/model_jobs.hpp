#pragma once
/// @file
/// `shakedown model run|limits|accuracy` as library calls: the nested-surface model along a
/// path (a path file, a DEM run's applied path, or the DEM loading from P0, Δσ and the
/// period), its shakedown limits on the DEM path, and its integrators' error against run
/// time. The names of every file a call writes are claimed (io::OutputPlan) before any work.

#include <limits>
#include <string>
#include <vector>

#include "pipeline/console.hpp"
#include "plasticity/accuracy.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"
#include "plasticity/shakedown.hpp"

namespace shakedown::pipeline {

/// The options of `shakedown model …`, as given; each call uses those of its command.
struct ModelJob {
  std::string model_file;
  std::vector<std::string> overrides;  ///< keys of the model file, "key=value"
  /// A path file (TOML with a [path] table, or a DEM run whose applied path is rebuilt); "":
  /// the DEM loading from p0, amplitude, period and cycles.
  std::string path_file;
  double p0 = 6e-4;         ///< confining pressure P0 of the DEM path [stress]
  double amplitude = 0.01;  ///< relative amplitude Δσ of the DEM path [1]
  double period = 1000.0;   ///< load period [time]
  int cycles = 0;           ///< cycles; 0: the path file's, or 100 (accuracy: 20, quick 5)
  std::string integrator;   ///< "exact", "cvode-bdf", "cvode-adams"; "": exact where it applies
  /// CVODE's tolerances; −∞: not given (the integrator's default). Any value given, even a
  /// bad one, is passed on and checked where it is used.
  double rtol = -std::numeric_limits<double>::infinity();
  double atol = -std::numeric_limits<double>::infinity();
  int samples = 100;   ///< run: history rows per cycle (0: the cycles table only)
  std::string output;  ///< run: the run file; limits: a CSV; accuracy: the folder
  bool csv = false;    ///< run: also the CSV tables
  bool quiet = false;  ///< run: no line on the model and path
  bool quick = false;  ///< accuracy: a few settings only
  double amplitude_min = 1e-8, amplitude_max = 10.0;  ///< limits: Δσ searched
  double limit_tolerance = 1e-3;  ///< limits: relative width of each limit's bracket
  int max_cycles = 640;           ///< limits: most cycles run to classify one amplitude
};

/// The path a job runs: its path file (with `cycles` if given; in the model's units, else an
/// Error says so), or the DEM loading in the model's units.
plasticity::LoadPath model_job_path(const ModelJob& job, const plasticity::ModelParameters& model);

/// What run_model() did.
struct ModelRunOutcome {
  plasticity::Response response;
  std::string written;  ///< the run file written
  int exit_status = 0;  ///< 0 finished (or collapsed), 3 numerical failure, 130 interrupted
};

/// `shakedown model run`: the model along the job's path from the virgin state, the run file
/// written (plasticity::publish_response: a stopped run never replaces a finished one), what
/// happened told on `console`, whose interrupt stops the run. Throws Error for bad input
/// before any work (a viscoplastic model whose relaxation time is hopelessly short among
/// them).
ModelRunOutcome run_model(const ModelJob& job, const Console& console);

/// `shakedown model limits`: the model's shakedown limits on the DEM path (bisection in Δσ),
/// the table of brackets as the console's answer, every amplitude classified written to
/// `output` as CSV if given. The console's interrupt stops the search with an Error (nothing
/// written).
plasticity::ShakedownLimits run_model_limits(const ModelJob& job, const Console& console);

/// `shakedown model accuracy`: the error of γ_N and of the loop dissipation against run time
/// for every integrator, as the console's answer, accuracy.csv and two plots, written into the
/// folder `output` ("" model_accuracy) staged and moved into place.
plasticity::AccuracyStudy run_model_accuracy(const ModelJob& job, const Console& console);

}  // namespace shakedown::pipeline
