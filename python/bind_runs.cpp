// Runs from Python: the model along a path (run, classification, limits, Melan's check), a
// DEM run and a sweep, and DEM run files read back into the same structures. Every run
// releases the GIL and stops on Ctrl-C as the command line does (InterruptGuard).
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>

#include <fmt/format.h>
#include <pybind11/stl.h>

#include "calibration/dem_run.hpp"
#include "calibration/ensemble.hpp"
#include "common/error.hpp"
#include "common/output.hpp"
#include "dem/io/run_files.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/protocols/sweep.hpp"
#include "pipeline/option_values.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/response.hpp"
#include "plasticity/shakedown.hpp"
#include "python/convert.hpp"

namespace shakedown::python {

namespace {

namespace fs = std::filesystem;
using namespace shakedown::plasticity;

// ---------------------------------------------------------------------------------------
// The model
// ---------------------------------------------------------------------------------------

py::dict response_dict(const Response& r) {
  py::dict d;
  d["history"] = table_columns(r.history);
  d["cycles"] = table_columns(r.cycles);
  d["units"] = units_of(r.history, r.cycles);
  d["status"] = to_string(r.status);
  d["message"] = r.message;
  d["complete"] = r.complete();
  d["interrupted"] = r.status == RunStatus::interrupted;
  d["cycles_done"] = r.cycles_done;
  d["integrator"] = r.integrator;
  d["strain_limit"] = r.strain_limit;
  d["wall_seconds"] = r.wall_seconds;
  d["steps"] = r.steps;
  d["events"] = r.events;
  return d;
}

/// The integrator: the one named, else exact where it applies and CVODE BDF elsewhere (the
/// rule of choose_integrator, which `shakedown model run` also follows).
Integrator integrator_for(const std::optional<std::string>& name, const ModelParameters& model,
                          const LoadPath& path) {
  if (name) return parse_integrator(*name);
  return choose_integrator(model, path, ClassifiedRunOptions{});
}

IntegrationOptions integration_options(const std::optional<double>& rtol,
                                       const std::optional<double>& atol) {
  IntegrationOptions o;
  if (rtol) o.relative_tolerance = *rtol;
  if (atol) o.absolute_tolerance = *atol;
  return o;
}

py::dict bracket_dict(const LimitBracket& b) {
  py::dict d;
  d["location"] = to_string(b.location);
  d["found"] = b.found();
  d["low"] = b.low;
  d["high"] = b.high;
  d["estimate"] = b.estimate;
  d["below"] = to_string(b.below);
  d["above"] = to_string(b.above);
  d["runs"] = b.runs;
  return d;
}

py::dict limits_dict(const ShakedownLimits& l) {
  py::dict d;
  d["elastic"] = bracket_dict(l.elastic);
  d["shakedown"] = bracket_dict(l.shakedown);
  d["ratcheting"] = bracket_dict(l.ratcheting);
  d["collapse"] = bracket_dict(l.collapse);
  d["melan_shakedown"] = bracket_dict(l.melan_shakedown);
  d["melan_failure"] = bracket_dict(l.melan_failure);
  d["melan_ratcheting"] = bracket_dict(l.melan_ratcheting);
  std::vector<double> amplitude, regime, clear, confidence, runs;
  for (const LimitSample& s : l.samples) {
    amplitude.push_back(s.amplitude);
    regime.push_back(static_cast<int>(s.regime));
    clear.push_back(s.clear ? 1.0 : 0.0);
    confidence.push_back(s.confidence);
    runs.push_back(s.runs);
  }
  py::dict samples;
  samples["amplitude"] = to_array(amplitude);
  samples["regime"] = to_array(regime);
  samples["clear"] = to_array(clear);
  samples["confidence"] = to_array(confidence);
  samples["runs"] = to_array(runs);
  d["samples"] = samples;
  d["integrator"] = to_string(l.integrator);
  d["evaluations"] = l.evaluations;
  d["runs"] = l.runs;
  d["unclear"] = l.unclear;
  d["monotone"] = l.monotone;
  d["wall_seconds"] = l.wall_seconds;
  return d;
}

py::dict melan_dict(const MelanResult& r) {
  py::dict d;
  d["verdict"] = to_string(r.verdict);
  d["radius"] = r.radius;
  d["centre"] = r.centre;
  d["margin"] = r.margin;
  d["x_min"] = r.x_min;
  d["x_max"] = r.x_max;
  d["backstress"] = r.backstress;
  d["backstress_bound"] = r.backstress_bound;
  d["outer_limit"] = r.outer_limit;
  d["elastic_from_virgin"] = r.elastic_from_virgin;
  d["ratchet_free"] = r.ratchet_free;
  d["explanation"] = r.explanation;
  return d;
}

void bind_model_runs(py::module_& m) {
  m.def(
      "run_model",
      // The model and the path by value: copied while the GIL is held, so a script that
      // changes the Path (its cycles) while the run goes on changes neither the run nor the
      // file it writes.
      [](const ModelParameters model, const LoadPath path, std::optional<std::string> integrator,
         std::optional<double> rtol, std::optional<double> atol, int samples_per_cycle,
         double collapse_strain, const std::optional<std::string>& output, bool csv) {
        IntegrationOptions o = integration_options(rtol, atol);
        o.integrator = integrator_for(integrator, model, path);
        o.samples_per_cycle = samples_per_cycle;
        o.collapse_strain = collapse_strain;
        // As `shakedown model run`: every name checked and locked, a run that did not
        // finish never over a finished one, the tables with the file or not at all.
        io::OutputPlan plan;
        if (output) {
          io::check_output_file(*output, "output");
          plan.input(path.source_file);
          declare_response_outputs(plan, *output, csv);
          plan.claim("output");
        }
        const InterruptGuard guard;
        o.interrupt = guard.flag();
        std::string written;
        const Response r = run_released(guard, {}, [&] {
          Response response = simulate(model, path, o);
          if (output) written = publish_response(*output, model, path, response, csv);
          return response;
        });
        py::dict d = response_dict(r);
        d["output"] = output ? py::cast(written) : py::none();
        raise_if_signalled(guard, output ? fmt::format("{}; {} holds the run, marked incomplete",
                                                       r.message, written)
                                         : r.message);
        return d;
      },
      py::arg("model"), py::arg("path"), py::arg("integrator") = py::none(),
      py::arg("rtol") = py::none(), py::arg("atol") = py::none(),
      py::arg("samples_per_cycle") = 100, py::arg("collapse_strain") = 0.5,
      py::arg("output") = py::none(), py::arg("csv") = false,
      "Runs the model along the path from the virgin state (`shakedown model run`), writing "
      "the run file to output if given (and its CSV tables with csv). Returns {history, "
      "cycles: {column: array}, units, status, message, complete, interrupted, cycles_done, "
      "integrator, output, …}. integrator: \"exact\", \"cvode-bdf\", \"cvode-adams\" or None "
      "(exact where it applies). Ctrl-C stops the run; the file, if asked for, is written "
      "marked incomplete, then KeyboardInterrupt is raised.");
  m.def(
      "classify_model",
      [](const ModelParameters model, const LoadPath path, std::optional<std::string> integrator,
         int first_cycles, int max_cycles) {
        ClassifiedRunOptions o;
        if (integrator) o.integrator = parse_integrator(*integrator);
        o.first_cycles = first_cycles;
        o.max_cycles = max_cycles;
        const InterruptGuard guard;
        o.integration.interrupt = guard.flag();
        const ClassifiedRun run =
            run_released(guard, {}, [&] { return run_until_classified(model, path, o); });
        py::dict d;
        d["regime"] = to_string(run.classification.regime);
        d["clear"] = run.classification.clear;
        d["confidence"] = run.classification.confidence;
        d["reason"] = run.classification.reason;
        d["integrator"] = to_string(run.integrator);
        d["runs"] = run.runs;
        d["response"] = response_dict(run.response);
        raise_if_signalled(
            guard, "the incremental shakedown check was interrupted: " + run.response.message);
        return d;
      },
      py::arg("model"), py::arg("path"), py::arg("integrator") = py::none(),
      py::arg("first_cycles") = 20, py::arg("max_cycles") = 640,
      "The incremental shakedown check: runs 20, 40, … cycles until the regime is clear. "
      "Returns {regime, clear, confidence, reason, integrator, runs, response}.");
  m.def(
      "model_limits",
      [](const ModelParameters& model, double p0, double period, double amplitude_min,
         double amplitude_max, double tolerance, int max_cycles,
         std::optional<std::string> integrator, py::object progress) {
        LimitOptions o;
        o.amplitude_min = amplitude_min;
        o.amplitude_max = amplitude_max;
        o.relative_tolerance = tolerance;
        o.run.max_cycles = max_cycles;
        o.run.first_cycles = std::min(o.run.first_cycles, max_cycles);
        if (integrator) o.run.integrator = parse_integrator(*integrator);
        const InterruptGuard guard;
        o.run.integration.interrupt = guard.flag();
        const Callback callback(std::move(progress), guard);
        o.progress = [&](const LimitSample& s, int evaluations) {
          callback(s.amplitude, to_string(s.regime), evaluations);
          if (guard.interrupted()) throw Error("interrupted during the limit search");
        };
        py::dict d = limits_dict(
            run_released(guard, {&callback}, [&] { return find_limits(model, p0, period, o); }));
        raise_if_signalled(guard, "interrupted during the limit search");
        return d;
      },
      py::arg("model"), py::arg("p0"), py::arg("period"), py::arg("amplitude_min") = 1e-8,
      py::arg("amplitude_max") = 10.0, py::arg("tolerance") = 1e-3, py::arg("max_cycles") = 640,
      py::arg("integrator") = py::none(), py::arg("progress") = py::none(),
      "The model's shakedown limits on the DEM path (`shakedown model limits`): {elastic, "
      "shakedown, ratcheting, collapse, melan_shakedown, melan_failure, melan_ratcheting: "
      "{location, found, low, high, estimate, below, above, runs}, samples: {amplitude, regime "
      "(0 elastic … 5 undetermined), clear, confidence, runs: array}, …}. progress(amplitude, "
      "regime, evaluations) is called after every evaluation. Ctrl-C raises KeyboardInterrupt.");
  m.def(
      "melan_check",
      [](const ModelParameters& model, const LoadPath& path, int cycle, int samples_per_cycle) {
        MelanOptions o;
        o.cycle = cycle;
        o.samples_per_cycle = samples_per_cycle;
        return melan_dict(melan_check(model, path, o));
      },
      py::arg("model"), py::arg("path"), py::arg("cycle") = 1, py::arg("samples_per_cycle") = 4000,
      "Melan's static check of one cycle of a stress path: {verdict, margin, backstress, "
      "ratchet_free, explanation, …}.");
}

// ---------------------------------------------------------------------------------------
// The DEM
// ---------------------------------------------------------------------------------------

py::dict run_dict(const dem::RunResult& r) {
  py::dict d;
  d["history"] = table_columns(r.history);
  d["cycles"] = table_columns(r.cycles);
  d["units"] = units_of(r.history, r.cycles);
  d["status"] = r.status;
  d["complete"] = r.complete;
  d["collapsed"] = r.collapsed;
  d["interrupted"] = r.status.starts_with("interrupted");
  d["cycles_done"] = r.cycles_done;
  d["steps_per_cycle"] = r.steps_per_cycle;
  d["time_step"] = r.time_step.dt;
  d["wall_seconds"] = r.wall_seconds;
  py::dict qs;
  qs["judged"] = r.quasi_static.judged;
  qs["quasi_static"] = r.quasi_static.quasi_static;
  qs["summary"] = r.quasi_static.summary;
  d["quasi_static"] = qs;
  py::dict prep;
  prep["source"] = r.preparation.source;
  prep["packing_fraction"] = r.preparation.packing_fraction;
  prep["coordination_number"] = r.preparation.coordination_number;
  prep["time"] = r.preparation.time;
  d["preparation"] = prep;
  return d;
}

py::dict progress_dict(const dem::CycleProgress& p) {
  py::dict d;
  d["cycle"] = p.cycle;
  d["cycles"] = p.cycles;
  d["gamma"] = p.gamma;
  d["lambda"] = p.lambda;
  d["elapsed_seconds"] = p.elapsed_seconds;
  return d;
}

py::dict run_dem(const dem::Scene& scene, const std::optional<std::string>& output, bool csv,
                 py::object progress, py::object preparation_progress) {
  // As `shakedown dem run`: every name checked and locked (the checkpoint's too).
  io::OutputPlan plan;
  if (output) {
    io::check_output_file(*output, "output");
    plan.input(scene.source);
    plan.input(scene.preparation.from_file);
    dem::declare_run_outputs(plan, *output, scene, csv, /*lock=*/true);
    plan.claim("output");
  }
  std::string written;
  const InterruptGuard guard;
  const Callback on_cycle(std::move(progress), guard);
  const Callback on_preparation(std::move(preparation_progress), guard);
  const dem::RunResult result =
      run_released(guard, {&on_cycle, &on_preparation}, [&]() -> dem::RunResult {
        const dem::Packing packing =
            dem::make_sample(scene, [&](const std::string& phase, double t, double ke) {
              on_preparation(phase, t, ke);
              if (guard.interrupted())
                throw Error("interrupted while preparing the sample; nothing was written");
            });
        dem::System system = dem::system_from_packing(scene, packing);
        dem::RunOptions options;
        options.preparation = packing.report;
        options.interrupt = guard.flag();
        if (on_cycle.active())
          options.progress = [&](const dem::CycleProgress& p) {
            on_cycle.call_with([&] { return py::make_tuple(progress_dict(p)); });
          };
        dem::RunResult r = dem::run_cyclic_test(system, scene, options);
        if (output) written = dem::publish_run(*output, scene, r, csv);
        return r;
      });
  py::dict d = run_dict(result);
  d["output"] = output ? py::cast(written) : py::none();
  raise_if_signalled(guard, output ? fmt::format("{}; {} holds the cycles done, marked incomplete",
                                                 result.status, written)
                                   : result.status);
  return d;
}

py::dict sweep(const dem::Scene& scene, const std::vector<double>& amplitudes,
               const std::string& folder, const std::optional<std::vector<std::uint64_t>>& seeds,
               int jobs, bool csv, py::object progress) {
  require(!amplitudes.empty(), "sweep: give at least one amplitude");
  pipeline::check_amplitudes(amplitudes, "amplitudes");
  const bool ensemble = seeds.has_value();
  require(!ensemble || !seeds->empty(), "sweep: seeds is empty; give at least one, or None");
  if (ensemble) pipeline::check_seeds(*seeds, "seeds");
  require(!ensemble || scene.preparation.from_file.empty(),
          scene.source + ": seeds prepares one sample per seed, but preparation.from_file = \"" +
              scene.preparation.from_file + "\" loads one; remove one of the two");
  const std::vector<std::uint64_t> sample_seeds =
      ensemble ? *seeds : std::vector<std::uint64_t>{scene.grains.seed};
  if (jobs <= 0) jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // As `dem sweep`: every name the runs and samples write checked against the inputs (the
  // scene, the packing it loads) and the folder locked, before any work.
  std::error_code ec;
  const fs::path parent = fs::path(io::without_trailing_slash(folder)).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec)
    throw Error(fmt::format("cannot create the folder {} (for {}): {}", parent.string(), folder,
                            ec.message()));
  if (fs::exists(folder, ec) && !fs::is_directory(folder, ec))
    throw Error(
        fmt::format("folder {} is an existing file, not a folder; give another folder", folder));
  io::OutputPlan plan;
  plan.input(scene.source);
  plan.input(scene.preparation.from_file);
  plan.folder(folder);
  dem::declare_sweep_outputs(plan, scene, sample_seeds, ensemble, amplitudes, folder, csv);
  plan.claim("folder");
  std::vector<dem::SweepSample> samples;
  for (std::uint64_t seed : sample_seeds)
    samples.push_back({seed, nullptr, dem::sweep_sample_folder(folder, seed, ensemble)});
  const std::vector<char> every(samples.size(), 1);
  const InterruptGuard guard;
  const Callback on_cycle(std::move(progress), guard);
  std::vector<dem::Packing> packings;
  const std::vector<dem::SweepRun> runs = run_released(guard, {&on_cycle}, [&] {
    packings = dem::prepare_sweep_samples(
        scene, samples, every, every, jobs, [&](std::size_t, const std::string&, double, double) {
          if (guard.interrupted())
            throw Error("interrupted while preparing the samples; nothing was written");
        });
    return dem::run_sweep(
        scene, samples, amplitudes, jobs, csv,
        [&](std::size_t k, const dem::CycleProgress& p) {
          on_cycle.call_with([&] {
            py::dict d = progress_dict(p);
            d["seed"] = sample_seeds[k / amplitudes.size()];
            d["amplitude"] = amplitudes[k % amplitudes.size()];
            d["run"] = k;
            return py::make_tuple(d);
          });
        },
        guard.flag());
  });
  py::list out;
  std::vector<std::string> finished;
  for (const dem::SweepRun& r : runs) {
    py::dict d = r.output.empty() ? py::dict() : run_dict(r.result);
    d["seed"] = r.seed;
    d["amplitude"] = r.amplitude;
    d["started"] = !r.output.empty();
    d["output"] = r.output.empty() ? py::none() : py::cast(r.output);
    out.append(d);
    if (!r.output.empty() && (r.result.complete || r.result.collapsed))
      finished.push_back(r.output);
  }
  py::dict d;
  d["runs"] = out;
  d["summary"] = table_columns(dem::sweep_summary(runs));
  d["finished"] = finished;
  d["interrupted"] = guard.interrupted();
  if (ensemble && !finished.empty())
    d["ensemble"] =
        table_columns(calibration::ensemble_summary(calibration::load_dem_runs(finished)));
  const std::size_t started = static_cast<std::size_t>(std::count_if(
      runs.begin(), runs.end(), [](const dem::SweepRun& r) { return !r.output.empty(); }));
  raise_if_signalled(guard, fmt::format("the sweep into {} was interrupted: {} of {} runs "
                                        "finished, {} stopped early (their files marked "
                                        "incomplete), {} not started",
                                        folder, finished.size(), runs.size(),
                                        started - finished.size(), runs.size() - started));
  return d;
}

void bind_dem_runs(py::module_& m) {
  m.def("run_dem", &run_dem, py::arg("scene"), py::arg("output") = py::none(),
        py::arg("csv") = false, py::arg("progress") = py::none(),
        py::arg("preparation_progress") = py::none(),
        "Prepares the scene's sample (or loads preparation.from_file) and runs its cyclic "
        "biaxial test (`shakedown dem run`), writing the run file to output if given. Returns "
        "{history, cycles: {column: array}, units, status, complete, collapsed, interrupted, "
        "cycles_done, quasi_static, preparation, output, …}. progress({cycle, cycles, gamma, "
        "lambda, elapsed_seconds}) after every cycle, preparation_progress(phase, t, "
        "kinetic_energy) during the preparation. Ctrl-C ends the run after the current step "
        "batch, writes the file marked incomplete (status \"interrupted at cycle N\"), as on "
        "the command line, then raises KeyboardInterrupt (Python's SIGINT handler runs: one "
        "that raises nothing gets the result back, marked interrupted). An exception in a "
        "callback stops the run the same way and is raised.");
  m.def("sweep", &sweep, py::arg("scene"), py::arg("amplitudes"), py::arg("folder"),
        py::arg("seeds") = py::none(), py::arg("jobs") = 0, py::arg("csv") = false,
        py::arg("progress") = py::none(),
        "Amplitudes × samples from prepared samples, `jobs` runs at a time (0: one per core), "
        "as `shakedown dem sweep` (seeds None: one sample at the scene's seed, runs in folder; "
        "else one per seed in folder/seed_<s>/). Returns {runs: [per run: seed, amplitude, "
        "started, output and run_dem's fields], summary: {column: array} (sweep_summary.csv's "
        "table), ensemble: the per-amplitude table over the seeds, finished: [files], "
        "interrupted}. progress(dict) gets run_dem's fields plus seed, amplitude, run. The "
        "names it writes are claimed first, as `dem sweep` claims them (none may be an input: "
        "the scene, preparation.from_file; the folder locked). Ctrl-C stops every run, writes "
        "each marked incomplete, then raises KeyboardInterrupt, as run_dem does.");
  m.def(
      "read_model_run",
      [](const std::string& path) {
        const ResponseFile f = read_response(path);
        py::dict d = response_dict(f.response);
        d["output"] = path;
        d["model"] = parse_model(f.model_toml, path + ":/meta/model");
        d["model_toml"] = f.model_toml;
        d["path"] = f.path_description;
        d["p0"] = f.p0;
        d["amplitude"] = f.amplitude;
        d["period"] = f.period;
        d["cycles_requested"] = f.cycles_requested;
        d["stress_unit"] = f.stress_unit;
        d["time_unit"] = f.time_unit;
        return d;
      },
      py::arg("path"),
      "A model run file (`shakedown model run`, run_model(output=…)) read back into run_model's "
      "structure (history, cycles, units, status, message, complete, interrupted, cycles_done, "
      "integrator, strain_limit, …), with the model it ran (model: a Model, model_toml), the "
      "path's description (path), p0, amplitude, period, cycles_requested and the units.");
  m.def(
      "read_run", [](const std::string& path) { return run_dict(dem::read_run(path)); },
      py::arg("path"),
      "A DEM run file read back (dem::read_run) into run_dem's structure: history, cycles, "
      "units, status, complete, collapsed, quasi_static, ….");
}

}  // namespace

void bind_runs(py::module_& m) {
  bind_model_runs(m);
  bind_dem_runs(m);
}

}  // namespace shakedown::python
