#include "pipeline/model_jobs.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/printf.h>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "common/plot.hpp"
#include "common/table.hpp"

namespace shakedown::pipeline {

namespace {

namespace fs = std::filesystem;
using namespace shakedown::plasticity;

/// The kind of a `model accuracy` folder (io::StagedFolder's marker).
constexpr const char* kAccuracyReport = "model accuracy";

/// An option left at its "not given" value (−∞).
bool given(double option) {
  return !(std::isinf(option) && option < 0.0);
}

/// The shortest relaxation time over the period below which a viscoplastic run is
/// hopeless: CVODE's steps per cycle grow as the period over the relaxation time once the
/// overstress switches on and off within a step. Measured on examples/model_10_surfaces.toml
/// with cvode-bdf, one cycle: τ/T = 1.25e-10 takes 6e3 steps, 1.25e-11 7.7e5 steps,
/// 1.25e-12 2.7e6 steps; at 1.25e-14, 1.4e6 steps did not finish a third of a cycle.
constexpr double kMinRelaxationFraction = 1e-11;

/// Throws Error (before any work) if a viscoplastic model's relaxation time η_v c₁ is so far
/// below the period that the run cannot end, naming model.viscosity and its useful range.
void check_relaxation_time(const ModelParameters& model, const LoadPath& path,
                           const IntegrationOptions& io) {
  if (!(model.viscosity > 0.0) || io.integrator == Integrator::exact) return;
  const double c1 = element_compliances(model).front();
  if (!(std::isfinite(c1) && c1 > 0.0)) return;
  const double fraction = model.viscosity * c1 / path.period;
  if (fraction >= kMinRelaxationFraction) return;
  throw Error(fmt::format(
      "model.viscosity = {:g} gives a relaxation time η_v c₁ = {:.3g} [time], {:.3g} of the "
      "period {:g}: below {:g} of it the viscoplastic run takes millions of steps per cycle "
      "(hours); use model.viscosity = 0 (the rate-independent limit it approaches) or at least "
      "{:.3g}",
      model.viscosity, model.viscosity * c1, fraction, path.period, kMinRelaxationFraction,
      kMinRelaxationFraction * path.period / c1));
}

IntegrationOptions integration_of(const ModelJob& job, const ModelParameters& model,
                                  const LoadPath& path, const Console& console) {
  IntegrationOptions io;
  if (job.integrator.empty()) {
    io.integrator =
        exact_supports(model, path, nullptr) ? Integrator::exact : Integrator::cvode_bdf;
  } else {
    io.integrator = parse_integrator(job.integrator);
  }
  if (given(job.rtol)) io.relative_tolerance = job.rtol;
  if (given(job.atol)) io.absolute_tolerance = job.atol;
  require(job.samples >= 0 && job.samples <= 100000,
          fmt::format("--samples = {} must be in 0 … 100000", job.samples));
  require(static_cast<double>(job.samples) * path.cycles <= 5e7,
          fmt::format("--samples {} × {} cycles = {:.3g} history rows is more than the 5e7 this "
                      "program holds in memory: lower --samples (0 keeps only the cycles table)",
                      job.samples, path.cycles, static_cast<double>(job.samples) * path.cycles));
  io.samples_per_cycle = job.samples;
  io.interrupt = console.interrupt;
  check_relaxation_time(model, path, io);
  return io;
}

/// A plot of one error of the accuracy study against run time, a series per integrator and
/// formulation.
void plot_accuracy(const AccuracyStudy& s, const ModelParameters& model, const std::string& which,
                   const std::string& image, const Console& console) {
  plot::Figure f;
  f.title = fmt::format("{} error after {} cycles vs exact ({:.2g} ms/run), {}",
                        which == "gamma" ? "gamma_N" : "loop dissipation", s.cycles,
                        1e3 * s.reference_seconds, model.name);
  f.x_label = "run time per model run [s]";
  f.y_label = "relative error [1]";
  f.log_x = f.log_y = true;
  for (const std::string integrator : {"cvode-bdf", "cvode-adams"}) {
    for (const std::string formulation : {"rate-independent", "viscoplastic"}) {
      plot::Series series;
      series.label = fmt::format(
          "{} {} ({})", integrator, formulation,
          formulation == "viscoplastic" ? "rtol 1e-8, tau/period varies" : "rtol varies");
      series.dashed = formulation == "viscoplastic";
      for (const AccuracyCase& c : s.cases) {
        if (c.integrator != integrator || c.formulation != formulation) continue;
        series.x.push_back(c.seconds);
        series.y.push_back(which == "gamma" ? c.gamma_error : c.dissipation_error);
      }
      f.series.push_back(series);
    }
  }
  std::string why;
  if (!plot::render(f, image, &why)) console.tell("warning: no plot: " + why);
}

}  // namespace

LoadPath model_job_path(const ModelJob& job, const ModelParameters& model) {
  if (!job.path_file.empty()) {
    LoadPath path = load_path(job.path_file);
    if (job.cycles > 0) {
      path.cycles = job.cycles;
      check_path_length(path, fmt::format("--cycles {} with --path {}", job.cycles, job.path_file));
    }
    if (path.stress_unit != model.stress_unit || path.time_unit != model.time_unit)
      throw Error(
          fmt::format("{} is in stress unit \"{}\" and time unit \"{}\", the model {} in "
                      "\"{}\" and \"{}\": set model.stress_unit / model.time_unit to the "
                      "path's units (and its parameters in them)",
                      job.path_file, path.stress_unit, path.time_unit, job.model_file,
                      model.stress_unit, model.time_unit));
    return path;
  }
  LoadPath path =
      cyclic_biaxial_path(job.p0, job.amplitude, job.period, job.cycles > 0 ? job.cycles : 100);
  path.stress_unit = model.stress_unit;
  path.time_unit = model.time_unit;
  return path;
}

ModelRunOutcome run_model(const ModelJob& job, const Console& console) {
  const std::string out =
      job.output.empty() ? fs::path(job.model_file).stem().string() + "_run.h5" : job.output;
  io::check_output_file(out);
  const ModelParameters model = load_model(job.model_file, job.overrides);
  const LoadPath path = model_job_path(job, model);
  const IntegrationOptions io = integration_of(job, model, path, console);
  io::OutputPlan plan;  // every name checked and locked until the files are written
  plan.input(job.model_file);
  plan.input(job.path_file);
  plan.input(path.source_file);
  declare_response_outputs(plan, out, job.csv);
  plan.claim();
  if (!job.quiet)
    console.tell(fmt::sprintf("%s, %d surfaces (%s form%s), %s, %s", model.name, model.size(),
                              model.form == SurfaceForm::stress ? "stress" : "stress-ratio",
                              model.rate_independent()
                                  ? ", rate independent"
                                  : fmt::format(", viscosity {:g}", model.viscosity),
                              path.description, to_string(io.integrator)));
  ModelRunOutcome outcome;
  outcome.response = simulate(model, path, io);
  const Response& r = outcome.response;
  outcome.written = publish_response(out, model, path, r, job.csv);
  if (r.cycles_done > 0) {
    const auto& c = r.cycles;
    console.tell(fmt::sprintf(
        "cycle %d: gamma_N = %.6g, dgamma/dN = %.4g, loop dissipation = %.4g %s, Lambda = %.4g",
        r.cycles_done, c.values("gamma").back(), c.values("dgamma_dN").back(),
        c.values("loop_dissipation").back(), path.stress_unit, c.values("Lambda").back()));
  }
  console.tell(fmt::sprintf("%s after %d cycles in %s (%ld steps, %ld events); wrote %s", r.message,
                            r.cycles_done, format_duration(r.wall_seconds), r.steps, r.events,
                            outcome.written));
  if (outcome.written != out)
    console.tell(out +
                 " holds a finished run, which is kept: a stopped run never replaces a finished "
                 "one");
  if (r.status == RunStatus::numerical_failure) outcome.exit_status = 3;
  if (r.status == RunStatus::interrupted) outcome.exit_status = 130;
  return outcome;
}

AccuracyStudy run_model_accuracy(const ModelJob& job, const Console& console) {
  const ModelParameters model = load_model(job.model_file, job.overrides);
  ModelJob with_cycles = job;
  if (with_cycles.cycles == 0) with_cycles.cycles = job.quick ? 5 : 20;
  const LoadPath path = model_job_path(with_cycles, model);
  AccuracyOptions ao;
  if (job.quick) {
    ao.tolerances = {1e-3, 1e-6, 1e-9};
    ao.relaxation_fractions = {1e-2, 1e-4};
    ao.min_timing_seconds = 0.0;
  }
  const fs::path final_dir = job.output.empty() ? fs::path("model_accuracy") : fs::path(job.output);
  io::OutputPlan plan;
  plan.input(job.model_file);
  plan.input(job.path_file);
  plan.input(path.source_file);
  plan.report_folder(final_dir.string(), kAccuracyReport);
  plan.claim();
  // Locked and staged before the study; written under <folder>.partial and moved into
  // place: never half of a new study over an old one.
  io::StagedFolder out(final_dir.string(), kAccuracyReport);
  const fs::path dir = out.staging();
  console.tell(fmt::sprintf("%s, %d surfaces, %s", model.name, model.size(), path.description));
  AccuracyStudy s = run_accuracy_study(model, path, ao);
  console.print(fmt::sprintf("%-12s %-17s %8s %11s %11s %11s %11s %9s", "integrator", "formulation",
                             "rtol", "tau/period", "err gamma_N", "err loop D", "ms/run", "steps"));
  for (const AccuracyCase& c : s.cases)
    console.print(fmt::sprintf("%-12s %-17s %8.0e %11.1e %11.2e %11.2e %11.4g %9ld%s", c.integrator,
                               c.formulation, c.relative_tolerance, c.relaxation_fraction,
                               c.gamma_error, c.dissipation_error, 1e3 * c.seconds, c.steps,
                               c.status == "complete" ? "" : "  " + c.status));
  console.print(s.recommendation);
  write_accuracy_csv((dir / "accuracy.csv").string(), s);
  for (const char* which : {"gamma", "dissipation"})
    plot_accuracy(s, model, which, (dir / fmt::format("error_{}_vs_time.svg", which)).string(),
                  console);
  out.commit();
  console.tell(fmt::format("wrote {}/accuracy.csv and the plots", final_dir.string()));
  return s;
}

ShakedownLimits run_model_limits(const ModelJob& job, const Console& console) {
  const ModelParameters model = load_model(job.model_file, job.overrides);
  LimitOptions lo;
  lo.amplitude_min = job.amplitude_min;
  lo.amplitude_max = job.amplitude_max;
  lo.relative_tolerance = job.limit_tolerance;
  lo.run.max_cycles = job.max_cycles;
  lo.run.first_cycles = std::min(lo.run.first_cycles, job.max_cycles);
  if (!job.integrator.empty()) lo.run.integrator = parse_integrator(job.integrator);
  if (given(job.rtol)) lo.run.integration.relative_tolerance = job.rtol;
  if (given(job.atol)) lo.run.integration.absolute_tolerance = job.atol;
  lo.run.integration.interrupt = console.interrupt;
  io::OutputPlan plan;
  if (!job.output.empty()) {
    io::check_output_file(job.output);
    plan.input(job.model_file);
    plan.file(job.output);
    plan.claim();
  }
  lo.progress = [&](const LimitSample& s, int evaluations) {
    console.update(fmt::format("evaluation {}: amplitude {:.6g}: {}{}", evaluations, s.amplitude,
                               to_string(s.regime), s.clear ? "" : " (unclear)"));
    if (console.interrupted())
      throw Error("interrupted during the limit search; nothing was written");
  };
  console.tell(fmt::sprintf("%s, DEM path P0 = %g, period %g, amplitudes %g … %g, tolerance %g",
                            model.name, job.p0, job.period, job.amplitude_min, job.amplitude_max,
                            job.limit_tolerance));
  ShakedownLimits l = find_limits(model, job.p0, job.period, lo);
  console.done();
  console.print(fmt::sprintf("%-22s %-12s %14s %14s %14s  %s", "transition", "where", "low", "high",
                             "estimate", "regimes below / above"));
  std::vector<const LimitBracket*> brackets = {&l.elastic,  &l.shakedown,       &l.ratcheting,
                                               &l.collapse, &l.melan_shakedown, &l.melan_failure};
  if (model.recall_threshold.on()) brackets.push_back(&l.melan_ratcheting);
  for (const LimitBracket* b : brackets)
    console.print(fmt::sprintf("%-22s %-12s %14.8g %14.8g %14.8g  %s / %s", b->name,
                               to_string(b->location), b->low, b->high, b->estimate,
                               to_string(b->below), to_string(b->above)));
  console.print(fmt::sprintf(
      "%d amplitudes classified with %s, %d runs, %d unclear, regimes %s with the amplitude, %s",
      l.evaluations, to_string(l.integrator), l.runs, l.unclear,
      l.monotone ? "monotone" : "NOT monotone", format_duration(l.wall_seconds)));
  if (job.output.empty()) return l;
  Table t("limit_samples", "every amplitude the limit search classified");
  t.add_column("amplitude", "1", "relative amplitude Delta sigma");
  t.add_column("regime", "1",
               "0 elastic, 1 elastic shakedown, 2 plastic shakedown, 3 ratcheting, 4 "
               "incremental collapse, 5 undetermined");
  t.add_column("clear", "1", "1 if the classification was unambiguous");
  t.add_column("confidence", "1", "decades between the fitted limit and its threshold");
  t.add_column("runs", "1", "model runs it took");
  for (const LimitSample& s : l.samples)
    t.append_row({s.amplitude, static_cast<double>(static_cast<int>(s.regime)), s.clear ? 1.0 : 0.0,
                  s.confidence, static_cast<double>(s.runs)});
  io::write_csv(job.output, t);
  console.tell("wrote " + job.output);
  return l;
}

}  // namespace shakedown::pipeline
