// The sweep report's report.json: every number of the report, the answer first. The
// onsets, verdicts and classifications carry the field names of the calibration report's
// "dem_limits" (report_json.cpp), so one reader serves both.
#include <nlohmann/json.hpp>

#include <cmath>

#include "calibration/detail/limits_json.hpp"
#include "calibration/sweep_report_data.hpp"

namespace shakedown::calibration {

namespace {

using json = nlohmann::ordered_json;
const auto jnum = limits_json::number;
const auto estimate_json = limits_json::estimate;

json onset_json(const AmplitudeInterval& iv) {
  json per_sample = json::array();
  for (const SampleInterval& s : iv.per_sample)
    per_sample.push_back(json{{"seed", s.seed}, {"low", jnum(s.low)}, {"high", jnum(s.high)}});
  const auto agreeing = [](double confidence, int samples) {
    return samples > 0 && std::isfinite(confidence) ? json(std::lround(confidence * samples))
                                                    : json(0);
  };
  return json{{"name", iv.name},
              {"estimate", estimate_json(iv.estimate)},
              {"bracket",
               {{"low", jnum(iv.low)},
                {"high", jnum(iv.high)},
                {"found", iv.found},
                {"monotone", iv.monotone},
                {"samples_low", iv.samples_low},
                {"agreeing_low", agreeing(iv.confidence_low, iv.samples_low)},
                {"samples_high", iv.samples_high},
                {"agreeing_high", agreeing(iv.confidence_high, iv.samples_high)},
                {"confidence_low", jnum(iv.confidence_low)},
                {"confidence_high", jnum(iv.confidence_high)}}},
              {"per_sample", per_sample}};
}

json arctan_json(const ArctanFit& a) {
  return json{{"fitted", a.fitted},
              {"a", jnum(a.a)},
              {"b", jnum(a.b)},
              {"c", jnum(a.c)},
              {"d", jnum(a.d)},
              {"rms", jnum(a.rms)},
              {"rms_relative", jnum(a.rms_relative)},
              {"first", a.first},
              {"last", a.last},
              {"note", a.note}};
}

json power_law_json(const LambdaPowerLaw& l, const DemLimits& limits) {
  json files = json::array();
  for (std::size_t i : l.runs) files.push_back(limits.runs[i].file);
  return json{{"fitted", l.fit.fitted},
              {"exponent", jnum(l.fit.exponent)},
              {"std_error", jnum(l.fit.std_error)},
              {"prefactor", jnum(l.fit.prefactor)},
              {"rms_ln", jnum(l.fit.rms_ln)},
              {"amplitude_min", jnum(l.fit.x_min)},
              {"amplitude_max", jnum(l.fit.x_max)},
              {"points", l.fit.points},
              {"limit", jnum(l.limit)},
              {"note", l.fit.note},
              {"viscous_lambda", jnum(l.viscous_lambda)},
              {"viscous_runs", l.viscous_runs},
              {"files", files}};
}

}  // namespace

std::string render_sweep_json(const SweepReportData& d, const SweepFigures* figures) {
  const SweepReportInput& in = *d.input;
  json j;
  j["title"] = in.title;
  j["kind"] = "dem sweep report";
  j["sweep_folder"] = in.folder;
  j["question"] = d.question;
  json onsets = json::array();
  for (const AmplitudeInterval& iv : d.limits.limits) onsets.push_back(onset_json(iv));
  j["answer"] = {{"summary", d.answer},
                 {"onsets", onsets},
                 {"monotone", d.limits.monotone},
                 {"inversions", d.limits.inversions},
                 {"ensemble", d.ensemble},
                 {"samples_max", d.limits.samples_max},
                 {"notes", d.notes}};
  j["command"] = in.command;
  j["units"] = {
      {"stress", d.stress_unit},
      {"time", d.time_unit},
      {"strain", "1, compression positive: gamma = eps2 - eps1, eps_i = (L_i0 - L_i)/L_i0"},
      {"amplitude", "1, relative to P0: sigma2 cycles between P0 and P0 (1 + amplitude)"},
      {"Lambda", "1, loop dissipation / loading work of the cycle"},
      {"sliding_fraction", "1, largest fraction of sliding contacts in the cycle"}};
  j["loading"] = {{"p0", jnum(d.p0)},
                  {"period", jnum(d.period)},
                  {"cycles_min", d.cycles_min},
                  {"cycles_max", d.cycles_max}};
  j["seeds"] = d.seeds;
  json amplitudes = json::array();
  for (const AmplitudeVerdict& v : d.limits.amplitudes)
    amplitudes.push_back(limits_json::amplitude_verdict(v));
  j["amplitudes"] = amplitudes;
  json runs = json::array();
  for (const SweepRunView& v : d.runs) {
    const DemRun& r = *v.run;
    json e{{"file", r.file},
           {"name", v.name},
           {"sample_seed", r.sample_seed},
           {"amplitude", jnum(r.amplitude)},
           {"cycles", r.cycles},
           {"complete", r.complete},
           {"collapsed", r.collapsed},
           {"status", r.status},
           {"quasi_static", r.quasi_static_judged ? json(r.quasi_static) : json(nullptr)},
           {"quasi_static_summary", r.quasi_static_summary}};
    if (const DemClassification* c = v.classification) {
      e["regime"] = to_string(c->regime);
      e["reason"] = c->reason;
      e["sliding_fraction"] = jnum(c->sliding_fraction);
      e["lambda_final"] = jnum(c->lambda);
      e["rate"] = jnum(c->rate);
      e["steady_rate"] = jnum(c->steady_rate);
      e["rate_ratio"] = jnum(c->rate_ratio);
      e["burst_cycles"] = c->burst_cycles;
      e["burst_strain"] = jnum(c->burst_strain);
      e["decay"] = jnum(c->decay);
      e["resilient_strain"] = jnum(c->resilient_strain);
      e["tail_first"] = c->tail_first;
      e["arctan"] = arctan_json(c->arctan);
    } else {
      e["regime"] = nullptr;
    }
    runs.push_back(e);
  }
  j["runs"] = runs;
  j["lambda_power_law"] = power_law_json(d.lambda, d.limits);
  j["excluded"] = d.limits.excluded;
  j["rate_dependent"] = d.rate_dependent;
  json f = json::array();
  if (figures != nullptr)
    for (const SweepFigure* fig : figures->all())
      f.push_back({{"image", fig->image}, {"caption", fig->caption}, {"what", fig->what}});
  j["figures"] = f;
  return j.dump(2) + "\n";
}

}  // namespace shakedown::calibration
