// `shakedown model …`: run the nested-surface model along a path, find its shakedown
// limits, and measure its integrators' error against run time.
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "common/plot.hpp"
#include "plasticity/accuracy.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"
#include "plasticity/shakedown.hpp"

namespace shakedown::cli {

namespace {

namespace fs = std::filesystem;
using namespace shakedown::plasticity;

/// The kind of a `model accuracy` folder (io::StagedFolder's marker).
constexpr const char* kAccuracyReport = "model accuracy";

struct ModelOptions {
  std::string model_path;
  std::vector<std::string> overrides;  ///< --set: keys of the model file
  std::string path_file;
  double p0 = 6e-4, amplitude = 0.01, period = 1000.0;
  int cycles = 0;
  std::string integrator;
  // −∞ = not given (the integrator's default); any value given, even a bad one, is passed
  // on and checked where it is used, so `--rtol -1` or `--rtol nan` is an input error.
  double rtol = -std::numeric_limits<double>::infinity(),
         atol = -std::numeric_limits<double>::infinity();
  int samples = 100;
  std::string output;
  bool csv = false, quiet = false, quick = false;
  double amplitude_min = 1e-8, amplitude_max = 10.0, limit_tolerance = 1e-3;
  int max_cycles = 640;
};

/// An option left at its "not given" value (−∞).
bool given(double option) {
  return !(std::isinf(option) && option < 0.0);
}

/// The path: a file (--path) or the DEM loading from --p0/--amplitude/--period/--cycles.
/// The units: the default path takes the model's; a path from a file must agree with them.
LoadPath path_of(const ModelOptions& o, const ModelParameters& model) {
  if (!o.path_file.empty()) {
    LoadPath path = load_path(o.path_file);
    if (o.cycles > 0) {
      path.cycles = o.cycles;
      check_path_length(path, fmt::format("--cycles {} with --path {}", o.cycles, o.path_file));
    }
    if (path.stress_unit != model.stress_unit || path.time_unit != model.time_unit)
      throw Error(
          fmt::format("{} is in stress unit \"{}\" and time unit \"{}\", the model {} in "
                      "\"{}\" and \"{}\": set model.stress_unit / model.time_unit to the "
                      "path's units (and its parameters in them)",
                      o.path_file, path.stress_unit, path.time_unit, o.model_path,
                      model.stress_unit, model.time_unit));
    return path;
  }
  LoadPath path = cyclic_biaxial_path(o.p0, o.amplitude, o.period, o.cycles > 0 ? o.cycles : 100);
  path.stress_unit = model.stress_unit;
  path.time_unit = model.time_unit;
  return path;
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

IntegrationOptions integration_of(const ModelOptions& o, const ModelParameters& model,
                                  const LoadPath& path) {
  IntegrationOptions io;
  if (o.integrator.empty()) {
    io.integrator =
        exact_supports(model, path, nullptr) ? Integrator::exact : Integrator::cvode_bdf;
  } else {
    io.integrator = parse_integrator(o.integrator);
  }
  if (given(o.rtol)) io.relative_tolerance = o.rtol;
  if (given(o.atol)) io.absolute_tolerance = o.atol;
  require(o.samples >= 0 && o.samples <= 100000,
          fmt::format("--samples = {} must be in 0 … 100000", o.samples));
  require(static_cast<double>(o.samples) * path.cycles <= 5e7,
          fmt::format("--samples {} × {} cycles = {:.3g} history rows is more than the 5e7 this "
                      "program holds in memory: lower --samples (0 keeps only the cycles table)",
                      o.samples, path.cycles, static_cast<double>(o.samples) * path.cycles));
  io.samples_per_cycle = o.samples;
  io.interrupt = &g_interrupted;
  check_relaxation_time(model, path, io);
  return io;
}

void run_command(const ModelOptions& o) {
  const std::string out =
      o.output.empty() ? fs::path(o.model_path).stem().string() + "_run.h5" : o.output;
  io::check_output_file(out);
  const ModelParameters model = load_model(o.model_path, o.overrides);
  const LoadPath path = path_of(o, model);
  const IntegrationOptions io = integration_of(o, model, path);
  io::OutputPlan plan;  // every name checked and locked until the files are written
  plan.input(o.model_path);
  plan.input(o.path_file);
  plan.input(path.source_file);
  declare_response_outputs(plan, out, o.csv);
  plan.claim();
  if (!o.quiet)
    std::fprintf(
        stderr, "shakedown model: %s, %d surfaces (%s form%s), %s, %s\n", model.name.c_str(),
        model.size(), model.form == SurfaceForm::stress ? "stress" : "stress-ratio",
        model.rate_independent() ? ", rate independent"
                                 : fmt::format(", viscosity {:g}", model.viscosity).c_str(),
        path.description.c_str(), to_string(io.integrator).c_str());
  const Response r = simulate(model, path, io);
  const std::string written = publish_response(out, model, path, r, o.csv);
  if (r.cycles_done > 0) {
    const auto& c = r.cycles;
    std::fprintf(stderr,
                 "shakedown model: cycle %d: gamma_N = %.6g, dgamma/dN = %.4g, loop dissipation "
                 "= %.4g %s, Lambda = %.4g\n",
                 r.cycles_done, c.values("gamma").back(), c.values("dgamma_dN").back(),
                 c.values("loop_dissipation").back(), path.stress_unit.c_str(),
                 c.values("Lambda").back());
  }
  std::fprintf(stderr,
               "shakedown model: %s after %d cycles in %s (%ld steps, %ld events); wrote %s\n",
               r.message.c_str(), r.cycles_done, format_duration(r.wall_seconds).c_str(), r.steps,
               r.events, written.c_str());
  if (written != out)
    std::fprintf(stderr,
                 "shakedown model: %s holds a finished run, which is kept: a stopped run never "
                 "replaces a finished one\n",
                 out.c_str());
  if (r.status == RunStatus::numerical_failure) set_exit_status(3);
  if (r.status == RunStatus::interrupted) set_exit_status(130);
}

void accuracy_command(const ModelOptions& o) {
  const ModelParameters model = load_model(o.model_path, o.overrides);
  ModelOptions oo = o;
  if (oo.cycles == 0) oo.cycles = o.quick ? 5 : 20;
  const LoadPath path = path_of(oo, model);
  AccuracyOptions ao;
  if (o.quick) {
    ao.tolerances = {1e-3, 1e-6, 1e-9};
    ao.relaxation_fractions = {1e-2, 1e-4};
    ao.min_timing_seconds = 0.0;
  }
  const fs::path final_dir = o.output.empty() ? fs::path("model_accuracy") : fs::path(o.output);
  io::OutputPlan plan;
  plan.input(o.model_path);
  plan.input(o.path_file);
  plan.input(path.source_file);
  plan.report_folder(final_dir.string(), kAccuracyReport);
  plan.claim();
  // Locked and staged before the study; written under <folder>.partial and moved into
  // place: never half of a new study over an old one.
  io::StagedFolder out(final_dir.string(), kAccuracyReport);
  const fs::path dir = out.staging();
  std::fprintf(stderr, "shakedown model accuracy: %s, %d surfaces, %s\n", model.name.c_str(),
               model.size(), path.description.c_str());
  const AccuracyStudy s = run_accuracy_study(model, path, ao);
  std::printf("%-12s %-17s %8s %11s %11s %11s %11s %9s\n", "integrator", "formulation", "rtol",
              "tau/period", "err gamma_N", "err loop D", "ms/run", "steps");
  for (const AccuracyCase& c : s.cases)
    std::printf("%-12s %-17s %8.0e %11.1e %11.2e %11.2e %11.4g %9ld%s\n", c.integrator.c_str(),
                c.formulation.c_str(), c.relative_tolerance, c.relaxation_fraction, c.gamma_error,
                c.dissipation_error, 1e3 * c.seconds, c.steps,
                c.status == "complete" ? "" : ("  " + c.status).c_str());
  std::printf("%s\n", s.recommendation.c_str());
  write_accuracy_csv((dir / "accuracy.csv").string(), s);
  for (const char* which : {"gamma", "dissipation"}) {
    plot::Figure f;
    f.title = fmt::format("{} error after {} cycles vs exact ({:.2g} ms/run), {}",
                          which == std::string("gamma") ? "gamma_N" : "loop dissipation", s.cycles,
                          1e3 * s.reference_seconds, model.name);
    f.x_label = "run time per model run [s]";
    f.y_label = "relative error [1]";
    f.log_x = f.log_y = true;
    for (const char* integrator : {"cvode-bdf", "cvode-adams"}) {
      for (const char* formulation : {"rate-independent", "viscoplastic"}) {
        plot::Series series;
        series.label =
            fmt::format("{} {} ({})", integrator, formulation,
                        formulation == std::string("viscoplastic") ? "rtol 1e-8, tau/period varies"
                                                                   : "rtol varies");
        series.dashed = formulation == std::string("viscoplastic");
        for (const AccuracyCase& c : s.cases) {
          if (c.integrator != integrator || c.formulation != formulation) continue;
          series.x.push_back(c.seconds);
          series.y.push_back(which == std::string("gamma") ? c.gamma_error : c.dissipation_error);
        }
        f.series.push_back(series);
      }
    }
    std::string why;
    const std::string image = (dir / fmt::format("error_{}_vs_time.svg", which)).string();
    if (!plot::render(f, image, &why))
      std::fprintf(stderr, "shakedown model accuracy: warning: no plot: %s\n", why.c_str());
  }
  out.commit();
  std::fprintf(stderr, "shakedown model accuracy: wrote %s/accuracy.csv and the plots\n",
               final_dir.string().c_str());
}

void limits_command(const ModelOptions& o) {
  const ModelParameters model = load_model(o.model_path, o.overrides);
  LimitOptions lo;
  lo.amplitude_min = o.amplitude_min;
  lo.amplitude_max = o.amplitude_max;
  lo.relative_tolerance = o.limit_tolerance;
  lo.run.max_cycles = o.max_cycles;
  lo.run.first_cycles = std::min(lo.run.first_cycles, o.max_cycles);
  if (!o.integrator.empty()) lo.run.integrator = parse_integrator(o.integrator);
  if (given(o.rtol)) lo.run.integration.relative_tolerance = o.rtol;
  if (given(o.atol)) lo.run.integration.absolute_tolerance = o.atol;
  lo.run.integration.interrupt = &g_interrupted;
  io::OutputPlan plan;
  if (!o.output.empty()) {
    io::check_output_file(o.output);
    plan.input(o.model_path);
    plan.file(o.output);
    plan.claim();
  }
  ProgressPrinter printer(5.0, o.quiet);
  lo.progress = [&](const LimitSample& s, int evaluations) {
    printer.update(fmt::format("evaluation {}: amplitude {:.6g}: {}{}", evaluations, s.amplitude,
                               to_string(s.regime), s.clear ? "" : " (unclear)"));
    if (g_interrupted) throw Error("interrupted during the limit search; nothing was written");
  };
  std::fprintf(stderr,
               "shakedown model limits: %s, DEM path P0 = %g, period %g, amplitudes %g … %g, "
               "tolerance %g\n",
               model.name.c_str(), o.p0, o.period, o.amplitude_min, o.amplitude_max,
               o.limit_tolerance);
  const ShakedownLimits l = find_limits(model, o.p0, o.period, lo);
  printer.finish();
  std::printf("%-22s %-12s %14s %14s %14s  %s\n", "transition", "where", "low", "high", "estimate",
              "regimes below / above");
  std::vector<const LimitBracket*> brackets = {&l.elastic,  &l.shakedown,       &l.ratcheting,
                                               &l.collapse, &l.melan_shakedown, &l.melan_failure};
  if (model.recall_threshold.on()) brackets.push_back(&l.melan_ratcheting);
  for (const LimitBracket* b : brackets)
    std::printf("%-22s %-12s %14.8g %14.8g %14.8g  %s / %s\n", b->name.c_str(),
                to_string(b->location).c_str(), b->low, b->high, b->estimate,
                to_string(b->below).c_str(), to_string(b->above).c_str());
  std::printf(
      "%d amplitudes classified with %s, %d runs, %d unclear, regimes %s with the "
      "amplitude, %s\n",
      l.evaluations, to_string(l.integrator).c_str(), l.runs, l.unclear,
      l.monotone ? "monotone" : "NOT monotone", format_duration(l.wall_seconds).c_str());
  if (!o.output.empty()) {
    Table t("limit_samples", "every amplitude the limit search classified");
    t.add_column("amplitude", "1", "relative amplitude Delta sigma");
    t.add_column("regime", "1",
                 "0 elastic, 1 elastic shakedown, 2 plastic shakedown, 3 ratcheting, 4 "
                 "incremental collapse, 5 undetermined");
    t.add_column("clear", "1", "1 if the classification was unambiguous");
    t.add_column("confidence", "1", "decades between the fitted limit and its threshold");
    t.add_column("runs", "1", "model runs it took");
    for (const LimitSample& s : l.samples)
      t.append_row({s.amplitude, static_cast<double>(static_cast<int>(s.regime)),
                    s.clear ? 1.0 : 0.0, s.confidence, static_cast<double>(s.runs)});
    io::write_csv(o.output, t);
    std::fprintf(stderr, "shakedown model limits: wrote %s\n", o.output.c_str());
  }
}

}  // namespace

void add_model_commands(CLI::App& app) {
  auto* model_app = app.add_subcommand("model", "nested-surface kinematic-hardening model");
  model_app->require_subcommand(1);
  auto options = std::make_shared<ModelOptions>();
  auto common = [options](CLI::App* sub, bool with_path) {
    sub->add_option("model", options->model_path, "TOML model file")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("--set", options->overrides,
                    "override a model key, e.g. --set elasticity.shear_modulus=200 (repeatable)");
    CLI::Option* path = nullptr;
    CLI::Option* amplitude = nullptr;
    if (with_path) {
      path = sub->add_option("--path", options->path_file,
                             "path file: TOML with a [path] table, or a DEM run (.h5) whose "
                             "applied path is rebuilt; default: the DEM loading from "
                             "--p0/--amplitude/--period");
      amplitude =
          sub->add_option("--amplitude", options->amplitude, "relative amplitude Delta sigma")
              ->check(number_in(0.0, 100.0));
      sub->add_option("--cycles", options->cycles, "number of cycles (1 … 10000000)")
          ->check(CLI::Range(1, 10'000'000));
    }
    CLI::Option* p0 =
        sub->add_option("--p0", options->p0, "confining pressure P0 of the DEM path [stress]")
            ->check(positive_number());
    CLI::Option* period = sub->add_option("--period", options->period, "load period [time]")
                              ->check(positive_number());
    // A path file gives its own amplitude, pressure and period: these options would be
    // silently ignored beside it.
    if (path)
      for (CLI::Option* o : {amplitude, p0, period}) path->excludes(o);
    sub->add_option("--integrator", options->integrator,
                    "exact, cvode-bdf or cvode-adams (default: exact where it applies)");
    sub->add_option("--rtol", options->rtol, "CVODE relative tolerance (default 1e-8)");
    sub->add_option("--atol", options->atol, "CVODE absolute tolerance on strains (default 1e-12)");
    sub->add_flag("-q,--quiet", options->quiet, "no progress output");
  };
  auto* run = model_app->add_subcommand("run", "run the model along a stress or strain path");
  common(run, true);
  run->add_option("--samples", options->samples, "history rows per cycle (0: cycles only)");
  run->add_option("-o,--output", options->output, "HDF5 output (default: <model>_run.h5)");
  run->add_flag("--csv", options->csv, "also write <output>_history.csv and _cycles.csv");
  run->callback([options] { run_command(*options); });

  auto* limits = model_app->add_subcommand(
      "limits", "shakedown limits of the model on the DEM path: bisection in Delta sigma");
  common(limits, false);
  limits->add_option("--min", options->amplitude_min, "smallest Delta sigma searched (1e-8)")
      ->check(positive_number());
  limits->add_option("--max", options->amplitude_max, "largest Delta sigma searched (10)")
      ->check(positive_number());
  limits
      ->add_option("--tolerance", options->limit_tolerance,
                   "relative width of each limit's bracket (1e-3)")
      ->check(number_in(1e-12, 0.5));
  limits
      ->add_option("--max-cycles", options->max_cycles,
                   "most cycles run to classify one amplitude (3 … 1000000; 640)")
      ->check(CLI::Range(3, 1'000'000));
  limits->add_option("-o,--output", options->output, "CSV of every amplitude classified");
  limits->callback([options] { limits_command(*options); });

  auto* accuracy = model_app->add_subcommand(
      "accuracy", "error of gamma_N and loop dissipation against run time, every integrator");
  common(accuracy, true);
  accuracy->add_option("-o,--output", options->output, "output folder (default: model_accuracy)");
  accuracy->add_flag("--quick", options->quick, "a few settings only (CI smoke test)");
  accuracy->callback([options] { accuracy_command(*options); });
}

}  // namespace shakedown::cli
