// Calibration from Python: the DEM's regimes over a set of run files, the model's rate curve
// by the DEM's rules (the two sides of the regime map), and a fit from a fit file with its
// report, returned as report.json's structure.
#include <algorithm>
#include <optional>

#include <fmt/format.h>
#include <pybind11/stl.h>

#include "calibration/dem_run.hpp"
#include "calibration/fit.hpp"
#include "calibration/model_rates.hpp"
#include "calibration/regimes.hpp"
#include "calibration/report.hpp"
#include "common/output.hpp"
#include "pipeline/console.hpp"
#include "pipeline/dem_limits_job.hpp"
#include "pipeline/fit_job.hpp"
#include "python/convert.hpp"

namespace shakedown::python {

namespace {

using namespace shakedown::calibration;

py::dict dem_regimes(const std::vector<std::string>& files) {
  const DemLimits limits = dem_limits(load_dem_runs(pipeline::dem_run_files(files, "dem_regimes")));
  py::list runs;
  for (const DemClassification& c : limits.runs) {
    py::dict d;
    d["file"] = c.file;
    d["amplitude"] = c.amplitude;
    d["regime"] = to_string(c.regime);
    d["reason"] = c.reason;
    d["rate"] = c.rate;
    d["rate_ratio"] = c.rate_ratio;
    d["sliding_fraction"] = c.sliding_fraction;
    d["lambda"] = c.lambda;
    d["cycles"] = c.cycles;
    runs.append(d);
  }
  std::vector<double> amplitude, samples, agreeing, rate_mean, rate_std, rate_min, rate_max;
  py::list regime;
  for (const AmplitudeVerdict& v : limits.amplitudes) {
    amplitude.push_back(v.amplitude);
    samples.push_back(v.samples);
    agreeing.push_back(v.agreeing);
    rate_mean.push_back(v.rate_mean);
    rate_std.push_back(v.rate_std);
    rate_min.push_back(v.rate_min);
    rate_max.push_back(v.rate_max);
    regime.append(to_string(v.regime));
  }
  py::dict amplitudes;
  amplitudes["amplitude"] = to_array(amplitude);
  amplitudes["regime"] = regime;
  amplitudes["samples"] = to_array(samples);
  amplitudes["agreeing"] = to_array(agreeing);
  amplitudes["rate_mean"] = to_array(rate_mean);
  amplitudes["rate_std"] = to_array(rate_std);
  amplitudes["rate_min"] = to_array(rate_min);
  amplitudes["rate_max"] = to_array(rate_max);
  py::list onsets;
  for (const AmplitudeInterval& iv : limits.limits) {
    py::dict d;
    d["name"] = iv.name;
    d["low"] = iv.low;
    d["high"] = iv.high;
    d["found"] = iv.found;
    d["monotone"] = iv.monotone;
    d["confidence_low"] = iv.confidence_low;
    d["confidence_high"] = iv.confidence_high;
    onsets.append(d);
  }
  py::dict d;
  d["runs"] = runs;
  d["amplitudes"] = amplitudes;
  d["onsets"] = onsets;
  d["monotone"] = limits.monotone;
  d["inversions"] = limits.inversions;
  d["excluded"] = limits.excluded;
  return d;
}

py::dict model_rates(const plasticity::ModelParameters& model, double p0, double period, int cycles,
                     const std::vector<double>& amplitudes, std::optional<std::string> integrator) {
  plasticity::IntegrationOptions o;
  if (integrator) o.integrator = plasticity::parse_integrator(*integrator);
  const InterruptGuard guard;
  o.interrupt = guard.flag();
  const std::vector<RatePoint> curve = run_released(
      guard, {}, [&] { return model_ratcheting_rates(model, p0, period, cycles, amplitudes, o); });
  std::vector<double> amplitude, rate, collapsed;
  py::list regime;
  for (const RatePoint& p : curve) {
    amplitude.push_back(p.amplitude);
    rate.push_back(p.rate);
    collapsed.push_back(p.collapsed ? 1.0 : 0.0);
    regime.append(p.classified ? py::cast(to_string(p.regime)) : py::none());
  }
  py::list onsets;
  for (const RuleOnset& r : onsets_by_dem_rules(curve)) {
    py::dict d;
    d["name"] = r.name;
    d["low"] = r.low;
    d["high"] = r.high;
    d["estimate"] = r.estimate;
    d["found"] = r.found;
    onsets.append(d);
  }
  py::dict d;
  d["amplitude"] = to_array(amplitude);
  d["rate"] = to_array(rate);
  d["collapsed"] = to_array(collapsed);
  d["regime"] = regime;
  d["onsets"] = onsets;
  d["interrupted"] = guard.interrupted();
  raise_if_signalled(guard, "the model's rate curve was interrupted");
  return d;
}

/// `shakedown fit`'s chain (pipeline::run_fit) on a fit file: the report written to `output`
/// if given. Returns report.json's text, the lines the command line prints (warnings
/// included) and the folder written (None without output).
py::tuple fit(FitSpec spec, const std::optional<std::string>& output, int limit_samples,
              const std::optional<std::string>& start_from, py::object progress) {
  pipeline::FitJob job;
  job.fit_file = spec.source;
  job.title = "Calibration: " + spec.source;
  job.command = "shakedown.fit(" + spec.source + ")";
  job.output = output.value_or("");
  job.output_option = "output";
  job.start_from = start_from.value_or("");
  job.limit_samples = limit_samples;
  const InterruptGuard guard;
  const Callback on_point(std::move(progress), guard);
  // The model runs of the rate curve stop on Ctrl-C too (the fit's stop through options).
  spec.integration.interrupt = guard.flag();
  job.spec = std::move(spec);
  FitOptions options;
  options.interrupt = guard.flag();
  options.progress = [&](const ProgressPoint& p) {
    on_point.call_with([&] {
      py::dict d;
      d["evaluation"] = p.evaluation;
      d["seconds"] = p.seconds;
      d["misfit"] = p.misfit;
      d["best"] = p.best;
      d["stage"] = p.stage;
      return py::make_tuple(d);
    });
  };
  std::vector<std::string> lines;  // told from run_fit's own thread only
  pipeline::Console console;
  console.interrupt = guard.flag();
  console.say = [&lines](const std::string& line) { lines.push_back(line); };
  const pipeline::FitOutcome done = run_released(
      guard, {&on_point}, [&] { return pipeline::run_fit(std::move(job), options, console); });
  std::string kept = "the best point so far was not kept (no output given)";
  if (!done.folder.empty())
    kept = fmt::format("the report of the best point so far is in {}, marked interrupted",
                       done.folder);
  raise_if_signalled(guard, fmt::format("the fit was interrupted after {} evaluations; {}",
                                        done.report.fit ? done.report.fit->evaluations : 0, kept));
  return py::make_tuple(report_json(done.report), lines,
                        done.folder.empty() ? py::object(py::none()) : py::cast(done.folder));
}

}  // namespace

void bind_calibration(py::module_& m) {
  m.def("dem_regimes", &dem_regimes, py::arg("run_files"),
        "The DEM side of the limits over a set of run files, or folders of them (a sweep, as "
        "`shakedown dem limits` takes them; an ensemble when several seeds share an "
        "amplitude): {runs: [{file, amplitude, regime, reason, rate, …}], amplitudes: "
        "{amplitude, regime, samples, agreeing, rate_mean, rate_std, rate_min, rate_max}, "
        "onsets: [{name, low, high, found, …}], monotone, inversions, excluded}.");
  m.def("model_rates", &model_rates, py::arg("model"), py::arg("p0"), py::arg("period"),
        py::arg("cycles"), py::arg("amplitudes"), py::arg("integrator") = py::none(),
        "The model's mean ratcheting rate along the DEM path at each amplitude, each run "
        "classified by the DEM's rules (the model's curve of the regime map): {amplitude, "
        "rate, collapsed: array, regime: [name or None], onsets: [{name, low, high, estimate, "
        "found}]}.");
  m.def("_fit", &fit, py::arg("spec"), py::arg("output"), py::arg("limit_samples"),
        py::arg("start_from"), py::arg("progress"));
}

}  // namespace shakedown::python
