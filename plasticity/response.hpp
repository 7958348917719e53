#pragma once
/// @file
/// What a model run produces, in the same shape as a DEM run (dem/protocols/biaxial.hpp): a
/// sampled /history and a per-cycle /cycles table whose shared columns have the same
/// names, units and definitions (common/cycle_measures.hpp), plus the model's own
/// columns. Written to HDF5 (atomically) and CSV.

#include <atomic>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "common/table.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"

namespace shakedown::io {
class OutputPlan;
class PendingFiles;
}  // namespace shakedown::io

namespace shakedown::plasticity {

/// The material state at one time. Strains and stresses compression positive.
struct State {
  double t = 0.0;
  double p = 0.0, q = 0.0;              ///< [stress]
  double eps_v = 0.0, gamma = 0.0;      ///< total strains [1]
  double eps_v_p = 0.0, gamma_p = 0.0;  ///< plastic parts [1]
  std::vector<double> backstress;       ///< α_j, innermost first [x]
  /// The recall thresholds a_j(t) with memory (model.hpp), innermost first [x]; empty without.
  std::vector<double> threshold;
  double kappa = 0.0;  ///< accumulated plastic shear strain ∫ Σ_j |dγ_j| (recall fading) [1]
  double eps_c = 0.0;  ///< densification strain ∫ ⟨D⟩ Σ_hardening |dγ_j| (densification) [1]
  int active = 0;      ///< surfaces on which the stress point sits and slides
  int direction = 0;   ///< +1 / −1 direction of the current flow, 0 elastic
  // Cumulative integrals from t = 0 [stress = energy per unit volume]:
  double work_dev = 0.0;       ///< ∫ q dγ
  double work_total = 0.0;     ///< ∫ (p dε_v + q dγ)
  double plastic_work = 0.0;   ///< ∫ (q dγ^p + p dε_v^p)
  double dissipation = 0.0;    ///< ∫ dissipation rate (model.hpp), integrated on its own
  double stored_energy = 0.0;  ///< ∫ stored-energy rate (stress form: Σ c_j α_j²/2)
};

/// How a run ended.
enum class RunStatus {
  complete,           ///< every cycle of the path ran
  collapse,           ///< incremental collapse: failure surface or saturated recall reached
                      ///< under stress control, or |strain| beyond collapse_strain
  numerical_failure,  ///< the integrator failed (message says where, when, what to try)
  interrupted,        ///< stopped by the interrupt flag
};

/// "complete", "collapse", "numerical failure", "interrupted".
std::string to_string(RunStatus status);

/// The output of one run. Tables hold everything up to where the run stopped.
struct Response {
  Table history;
  Table cycles;
  RunStatus status = RunStatus::complete;
  std::string message = "complete";  ///< one sentence: what ended the run and when
  int cycles_done = 0;
  std::string integrator;  ///< "exact", "cvode-bdf", "cvode-adams"
  double wall_seconds = 0.0;
  /// CVODE's tolerances of the run (NaN for the exact integrator, which has none).
  double relative_tolerance = NAN, absolute_tolerance = NAN;
  long rhs_evaluations = 0, steps = 0, events = 0;  ///< integrator statistics
  State final_state;
  /// With status collapse: true if the run stopped only because |γ| or |ε_v| passed
  /// IntegrationOptions::collapse_strain (a cap on the run, not a limit of the material:
  /// steady ratcheting reaches it too, given enough cycles); false for the failure surface
  /// or saturated recall.
  bool strain_limit = false;
  [[nodiscard]] bool complete() const { return status == RunStatus::complete; }
};

/// Collects the history (at sample times) and the per-cycle table (at cycle ends) from
/// the states an integrator reports at the times of stop_times(), in order.
class Recorder {
 public:
  /// samples_per_cycle = 0 records no history (fastest; cycles only).
  Recorder(const ModelParameters& model, const LoadPath& path, int samples_per_cycle);

  /// Every time at which the integrator must call observe(): t = 0, the samples, each
  /// half cycle and each cycle end. Sorted, unique, last = path end.
  [[nodiscard]] const std::vector<double>& stop_times() const { return stops_; }

  /// Reports the state at stop_times()[k] for k = 0, 1, … in order (state.t must equal it).
  /// Returns the number of completed cycles so far.
  int observe(const State& state);

  /// Called by integrators at any other time (events) so that within-cycle extrema
  /// (max γ) see every turning point. Does not record a history row.
  void observe_extremum(const State& state);

  /// Finishes the tables; `status`, `message` say how the run ended.
  Response finish(RunStatus status, std::string message, std::string integrator,
                  const State& final_state);

  [[nodiscard]] int cycles_done() const { return cycles_done_; }

 private:
  /// The state `s` begins a cycle: extrema and the integrals' starting values.
  void start_cycle(const State& s);

  const ModelParameters* model_;
  const LoadPath* path_;
  int samples_per_cycle_;
  std::vector<double> stops_;
  std::vector<unsigned char> kinds_;
  std::vector<double> row_;
  std::size_t next_ = 0;
  Table history_, cycles_;
  int cycles_done_ = 0;
  double gamma_prev_ = 0.0, eps_v_prev_ = 0.0;
  double gamma_max_ = 0.0, q_min_ = 0.0, q_max_ = 0.0;
  double work_dev_start_ = 0.0, work_total_start_ = 0.0, work_dev_half_ = 0.0;
  double plastic_work_start_ = 0.0, dissipation_start_ = 0.0, stored_start_ = 0.0;
  int max_active_ = 0;
};

/// /meta kind of a model run file.
inline constexpr const char* kModelRunKind = "nested-surface model run";

/// Writes `/meta` (units, sign convention, status, model TOML, path description and cycles,
/// integrator and its statistics), `/history` and `/cycles` to HDF5 via a `.partial` file
/// renamed on success. With `pending`, the file is renamed into place by its publish()
/// (io::PendingFiles).
void write_response(const std::string& h5_path, const ModelParameters& model, const LoadPath& path,
                    const Response& response, io::PendingFiles* pending = nullptr);

/// A model run file read back (read_response).
struct ResponseFile {
  /// The tables, status, message, cycles_done, integrator, tolerances, statistics and
  /// strain_limit as the run returned them; final_state is not stored (left default).
  Response response;
  std::string model_toml;        ///< /meta/model: parse_model() reads it back to the model
  std::string path_description;  ///< /meta/path
  std::string stress_unit, time_unit;
  double period = 0.0;               ///< the path's cycle length T [time]
  double p0 = 0.0, amplitude = 0.0;  ///< the DEM path's P0 and Δσ (0 for other paths)
  /// The cycles the path asked for; 0 for a file that does not store them.
  int cycles_requested = 0;
};

/// Reads what write_response wrote. Throws Error naming the file if it is not a model run
/// file (its /meta kind; a DEM run file is named as one), is damaged, or its /cycles rows
/// disagree with /meta cycles_done.
ResponseFile read_response(const std::string& h5_path);
/// The CSV tables of `x.h5`: `x_history.csv` and `x_cycles.csv` beside it.
std::vector<std::string> response_csv_paths(const std::string& h5_path);
/// Writes the response_csv_paths(h5_path) tables (renamed by `pending` if given).
void write_response_csv(const std::string& h5_path, const Response& response,
                        io::PendingFiles* pending = nullptr);

/// A run that finished: complete, or ended by incremental collapse (a result too).
inline bool finished(const Response& response) {
  return response.status == RunStatus::complete || response.status == RunStatus::collapse;
}

/// Declares in `plan` every name a model run writing `output` may write: the file and with
/// `csv` its tables, under `output` and its incomplete name (io::incomplete_path), locked.
void declare_response_outputs(io::OutputPlan& plan, const std::string& output, bool csv);

/// Writes the response and, with `csv`, its tables together (io::PendingFiles), under
/// io::result_path(output, finished(response)): a run that did not finish never replaces a
/// finished one. Returns the file written.
std::string publish_response(const std::string& output, const ModelParameters& model,
                             const LoadPath& path, const Response& response, bool csv);

}  // namespace shakedown::plasticity
