#include "plasticity/response.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "common/cycle_measures.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "common/version.hpp"

namespace shakedown::plasticity {

namespace {

Table make_history(const ModelParameters& m, const LoadPath& path, int samples_per_cycle) {
  const std::string S = path.stress_unit, T = path.time_unit;
  const std::string X = m.form == SurfaceForm::stress ? S : "1";
  Table h("history", fmt::format("time history of the model run, sampled {} times per cycle",
                                 samples_per_cycle));
  h.add_column("t", T, "time since the start of the path");
  h.add_column("sigma1", S, "stress normal to x, p - q (compression positive)");
  h.add_column("sigma2", S, "stress normal to y, p + q (compression positive)");
  h.add_column("eps1", "1", "strain (eps_v - gamma)/2, compression positive");
  h.add_column("eps2", "1", "strain (eps_v + gamma)/2, compression positive");
  h.add_column("eps_v", "1", "volumetric strain eps1 + eps2, compaction positive");
  h.add_column("gamma", "1", "deviatoric strain eps2 - eps1");
  h.add_column("p", S, "mean stress (sigma1 + sigma2)/2");
  h.add_column("q", S, "deviatoric stress (sigma2 - sigma1)/2");
  h.add_column("gamma_p", "1", "plastic (permanent) deviatoric strain");
  h.add_column("eps_v_p", "1", "plastic volumetric strain (dilatancy coupling)");
  h.add_column("active_surfaces", "1",
               "number of surfaces on which the stress point sits and slides (0 = elastic)");
  h.add_column("flow_direction", "1", "+1 / -1 direction of plastic flow, 0 elastic");
  h.add_column("plastic_work", S, "cumulative plastic work int (q dgamma_p + p deps_v_p)");
  h.add_column("dissipation", S, "cumulative dissipation (plastic work - stored energy)");
  h.add_column("stored_energy", S, "cumulative energy stored in the backstresses");
  for (int j = 0; j < m.size(); ++j)
    h.add_column(fmt::format("alpha_{}", j + 1), X,
                 fmt::format("backstress (centre) of surface {}, in {}", j + 1,
                             m.form == SurfaceForm::stress ? "q" : "q/p"));
  // Columns of the optional terms only when they are on (outputs without them unchanged).
  if (m.recall_fading.on())
    h.add_column("kappa", "1",
                 "accumulated plastic shear strain (recall fades with it, docs/plasticity.md)");
  if (m.recall_threshold.has_memory())
    for (int j = 0; j < m.size(); ++j)
      h.add_column(fmt::format("threshold_{}", j + 1), X,
                   fmt::format("recall threshold of surface {} (grows with the excursions of its "
                               "centre, docs/plasticity.md)",
                               j + 1));
  if (m.densification.on())
    h.add_column("eps_c", "1",
                 "densification strain: hardening radii are R_j0 (1 + h eps_c) "
                 "(docs/plasticity.md)");
  return h;
}

Table make_cycles(const LoadPath& path) {
  const std::string S = path.stress_unit;
  Table c("cycles", "per-cycle measures of the model run (cycle N: (N-1) T .. N T)");
  add_cycle_columns(c, S, path.time_unit);
  c.add_column("plastic_work", S, "plastic work during the cycle");
  c.add_column("dissipation", S, "dissipation during the cycle (integrated on its own)");
  c.add_column("stored_energy_change", S, "change of the energy stored in the backstresses");
  c.add_column("energy_residual", S, "plastic_work - dissipation - stored_energy_change");
  c.add_column("max_active_surfaces", "1", "most surfaces sliding at once during the cycle");
  return c;
}

enum StopKind : unsigned char { kSample = 1, kHalf = 2, kEnd = 4 };

}  // namespace

Recorder::Recorder(const ModelParameters& model, const LoadPath& path, int samples_per_cycle)
    : model_(&model), path_(&path), samples_per_cycle_(std::max(0, samples_per_cycle)) {
  history_ = make_history(model, path, samples_per_cycle_);
  cycles_ = make_cycles(path);
  // A common integer grid of L points per cycle holds the samples and the half cycle, so
  // coinciding times are one stop and no time drifts by repeated addition.
  const long spc = samples_per_cycle_;
  const long grid = spc == 0 ? 2 : (spc % 2 == 0 ? spc : 2 * spc);
  const long per_sample = spc == 0 ? 0 : grid / spc;
  stops_.reserve(static_cast<std::size_t>(path.cycles) * (spc + 2) + 1);
  stops_.push_back(0.0);
  kinds_.push_back(kSample);
  for (long n = 0; n < path.cycles; ++n) {
    for (long i = 1; i <= grid; ++i) {
      unsigned char kind = 0;
      if (per_sample > 0 && i % per_sample == 0) kind |= kSample;
      if (2 * i == grid) kind |= kHalf;
      if (i == grid) kind |= kEnd;
      if (!kind) continue;
      stops_.push_back(path.period * (static_cast<double>(n) +
                                      static_cast<double>(i) / static_cast<double>(grid)));
      kinds_.push_back(kind);
    }
  }
}

void Recorder::observe_extremum(const State& s) {
  gamma_max_ = std::max(gamma_max_, s.gamma);
  q_min_ = std::min(q_min_, s.q);
  q_max_ = std::max(q_max_, s.q);
  max_active_ = std::max(max_active_, s.active);
}

void Recorder::start_cycle(const State& s) {
  gamma_max_ = s.gamma;
  q_min_ = q_max_ = s.q;
  max_active_ = s.active;
  work_dev_start_ = s.work_dev;
  work_total_start_ = s.work_total;
  plastic_work_start_ = s.plastic_work;
  dissipation_start_ = s.dissipation;
  stored_start_ = s.stored_energy;
}

int Recorder::observe(const State& s) {
  require(next_ < stops_.size(), "Recorder::observe called after the last stop time");
  const unsigned char kind = kinds_[next_];
  const bool first = next_ == 0;
  ++next_;
  if (first) {
    start_cycle(s);
  } else {
    observe_extremum(s);
  }
  if ((kind & kSample) && samples_per_cycle_ > 0) {
    row_.assign({s.t, s.p - s.q, s.p + s.q, 0.5 * (s.eps_v - s.gamma), 0.5 * (s.eps_v + s.gamma),
                 s.eps_v, s.gamma, s.p, s.q, s.gamma_p, s.eps_v_p, static_cast<double>(s.active),
                 static_cast<double>(s.direction), s.plastic_work, s.dissipation, s.stored_energy});
    row_.insert(row_.end(), s.backstress.begin(), s.backstress.end());
    if (model_->recall_fading.on()) row_.push_back(s.kappa);
    if (model_->recall_threshold.has_memory())
      row_.insert(row_.end(), s.threshold.begin(), s.threshold.end());
    if (model_->densification.on()) row_.push_back(s.eps_c);
    history_.append_row(row_);
  }
  if (kind & kHalf) work_dev_half_ = s.work_dev;
  if (kind & kEnd) {
    CycleMeasures m;
    m.cycle = cycles_done_ + 1;
    m.t_end = s.t;
    m.gamma = s.gamma;
    m.eps_v = s.eps_v;
    m.gamma_max = gamma_max_;
    m.q_range = q_max_ - q_min_;
    m.loop_dissipation = s.work_dev - work_dev_start_;
    m.loop_dissipation_total = s.work_total - work_total_start_;
    m.loading_work = work_dev_half_ - work_dev_start_;
    row_ = cycle_row(m, gamma_prev_, eps_v_prev_);
    const double plastic = s.plastic_work - plastic_work_start_;
    const double dissipated = s.dissipation - dissipation_start_;
    const double stored = s.stored_energy - stored_start_;
    row_.insert(row_.end(), {plastic, dissipated, stored, plastic - dissipated - stored,
                             static_cast<double>(max_active_)});
    cycles_.append_row(row_);
    ++cycles_done_;
    gamma_prev_ = s.gamma;
    eps_v_prev_ = s.eps_v;
    start_cycle(s);
  }
  return cycles_done_;
}

Response Recorder::finish(RunStatus status, std::string message, std::string integrator,
                          const State& final_state) {
  Response r;
  r.history = std::move(history_);
  r.cycles = std::move(cycles_);
  r.status = status;
  r.message = std::move(message);
  r.cycles_done = cycles_done_;
  r.integrator = std::move(integrator);
  r.final_state = final_state;
  return r;
}

std::string to_string(RunStatus status) {
  switch (status) {
    case RunStatus::complete:
      return "complete";
    case RunStatus::collapse:
      return "collapse";
    case RunStatus::numerical_failure:
      return "numerical failure";
    case RunStatus::interrupted:
      return "interrupted";
  }
  return "unknown";
}

void write_response(const std::string& h5_path, const ModelParameters& model, const LoadPath& path,
                    const Response& r, io::PendingFiles* pending) {
  io::H5Writer out(h5_path);
  out.write_attributes(
      "/meta", {{"program", std::string("shakedown ") + kVersion},
                {"kind", std::string(kModelRunKind)},
                {"stress_unit", path.stress_unit},
                {"time_unit", path.time_unit},
                {"energy_unit", path.stress_unit + " (energy per unit volume)"},
                {"sign_convention",
                 std::string("compression positive: gamma = eps2 - eps1, eps_v = eps1 + eps2, "
                             "q = (sigma2 - sigma1)/2, p = (sigma1 + sigma2)/2")},
                {"complete", static_cast<std::int64_t>(r.complete())},
                {"collapsed", static_cast<std::int64_t>(r.status == RunStatus::collapse)},
                {"status", r.message},
                {"run_status", to_string(r.status)},
                {"cycles_done", static_cast<std::int64_t>(r.cycles_done)},
                {"integrator", r.integrator},
                {"wall_seconds", r.wall_seconds},
                {"relative_tolerance", r.relative_tolerance},
                {"absolute_tolerance", r.absolute_tolerance},
                {"steps", static_cast<std::int64_t>(r.steps)},
                {"rhs_evaluations", static_cast<std::int64_t>(r.rhs_evaluations)},
                {"events", static_cast<std::int64_t>(r.events)},
                {"strain_limit", static_cast<std::int64_t>(r.strain_limit)},
                {"cycles_requested", static_cast<std::int64_t>(path.cycles)},
                {"period", path.period},
                {"p0", path.p0},
                {"amplitude", path.amplitude}});
  out.write_text("/meta", "model", to_toml(model), "the model's parameters (TOML)");
  out.write_text("/meta", "path", path.description, "the loading path");
  out.write_table("/history", r.history);
  out.write_table("/cycles", r.cycles);
  out.commit(pending);
}

ResponseFile read_response(const std::string& h5_path) {
  const io::H5Reader in(h5_path);
  const std::string kind =
      in.has_attribute("/meta", "kind") ? in.read_string_attribute("/meta", "kind") : "";
  if (kind != kModelRunKind)
    throw Error(fmt::format(
        "{} is not a model run file (/meta kind = \"{}\", not \"{}\"){}", h5_path, kind,
        kModelRunKind, kind == run_file::kDemKind ? "; it is a DEM run file: read it as one" : ""));
  ResponseFile f;
  Response& r = f.response;
  r.history = in.read_table("/history");
  r.cycles = in.read_table("/cycles");
  const std::string status = in.read_string_attribute("/meta", "run_status");
  bool known = false;
  for (const RunStatus s : {RunStatus::complete, RunStatus::collapse, RunStatus::numerical_failure,
                            RunStatus::interrupted})
    if (to_string(s) == status) {
      r.status = s;
      known = true;
    }
  if (!known)
    throw Error(
        fmt::format("{}: /meta run_status = \"{}\" is not one of complete, collapse, "
                    "numerical failure, interrupted: the file is damaged",
                    h5_path, status));
  r.message = in.read_string_attribute("/meta", "status");
  r.cycles_done = static_cast<int>(in.read_int_attribute("/meta", "cycles_done"));
  r.integrator = in.read_string_attribute("/meta", "integrator");
  r.wall_seconds = in.read_double_attribute("/meta", "wall_seconds");
  r.relative_tolerance = in.read_double_attribute("/meta", "relative_tolerance");
  r.absolute_tolerance = in.read_double_attribute("/meta", "absolute_tolerance");
  r.steps = in.read_int_attribute("/meta", "steps");
  r.rhs_evaluations = in.read_int_attribute("/meta", "rhs_evaluations");
  r.events = in.read_int_attribute("/meta", "events");
  // Optional: a file without them reads as no strain cap and cycles_requested 0.
  if (in.has_attribute("/meta", "strain_limit"))
    r.strain_limit = in.read_int_attribute("/meta", "strain_limit") != 0;
  if (in.has_attribute("/meta", "cycles_requested"))
    f.cycles_requested = static_cast<int>(in.read_int_attribute("/meta", "cycles_requested"));
  f.model_toml = in.read_text("/meta", "model");
  f.path_description = in.read_text("/meta", "path");
  f.stress_unit = in.read_string_attribute("/meta", "stress_unit");
  f.time_unit = in.read_string_attribute("/meta", "time_unit");
  f.period = in.read_double_attribute("/meta", "period");
  f.p0 = in.read_double_attribute("/meta", "p0");
  f.amplitude = in.read_double_attribute("/meta", "amplitude");
  require(static_cast<int>(r.cycles.rows()) == r.cycles_done,
          fmt::format("{}: /cycles has {} rows but /meta cycles_done = {}", h5_path,
                      r.cycles.rows(), r.cycles_done));
  return f;
}

std::vector<std::string> response_csv_paths(const std::string& h5_path) {
  std::filesystem::path stem(h5_path);
  stem.replace_extension();
  return {stem.string() + "_history.csv", stem.string() + "_cycles.csv"};
}

void write_response_csv(const std::string& h5_path, const Response& r, io::PendingFiles* pending) {
  const std::vector<std::string> paths = response_csv_paths(h5_path);
  io::write_csv(paths[0], r.history, pending);
  io::write_csv(paths[1], r.cycles, pending);
}

void declare_response_outputs(io::OutputPlan& plan, const std::string& output, bool csv) {
  for (const std::string& file : {output, io::incomplete_path(output)}) {
    plan.file(file);
    if (csv)
      for (const std::string& table : response_csv_paths(file)) plan.file(table);
  }
}

std::string publish_response(const std::string& output, const ModelParameters& model,
                             const LoadPath& path, const Response& response, bool csv) {
  std::string file = io::result_path(output, finished(response));
  io::PendingFiles pending;
  write_response(file, model, path, response, &pending);
  if (csv) write_response_csv(file, response, &pending);
  pending.publish();
  return file;
}

}  // namespace shakedown::plasticity
