#include "calibration/detail/report_json.hpp"

#include "calibration/detail/limits_json.hpp"

#include <nlohmann/json.hpp>

#include <climits>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace shakedown::calibration {

namespace {

const auto jnum = limits_json::number;
const auto estimate_json = limits_json::estimate;
const auto amplitude_verdict_json = limits_json::amplitude_verdict;

using json = nlohmann::ordered_json;

const char* const kBracketKeys[] = {"elastic",  "shakedown",       "ratcheting",
                                    "collapse", "melan_shakedown", "melan_failure"};

json bracket_json(const plasticity::LimitBracket& b) {
  return json{{"name", b.name},
              {"location", plasticity::to_string(b.location)},
              {"low", jnum(b.low)},
              {"high", jnum(b.high)},
              {"estimate", jnum(b.estimate)},
              {"below", plasticity::to_string(b.below)},
              {"above", plasticity::to_string(b.above)},
              {"runs", b.runs}};
}

json progress_json(const std::vector<ProgressPoint>& progress) {
  json a = json::array();
  for (const ProgressPoint& p : progress)
    a.push_back({{"evaluation", p.evaluation},
                 {"seconds", jnum(p.seconds)},
                 {"misfit", jnum(p.misfit)},
                 {"best", jnum(p.best)},
                 {"stage", p.stage}});
  return a;
}

json interval_json(const AmplitudeInterval& iv) {
  json per_sample = json::array();
  for (const SampleInterval& s : iv.per_sample)
    per_sample.push_back(json{{"seed", s.seed}, {"low", jnum(s.low)}, {"high", jnum(s.high)}});
  return json{{"name", iv.name},
              {"per_sample", per_sample},
              {"low", jnum(iv.low)},
              {"high", jnum(iv.high)},
              {"found", iv.found},
              {"monotone", iv.monotone},
              {"confidence_low", jnum(iv.confidence_low)},
              {"confidence_high", jnum(iv.confidence_high)},
              {"samples_low", iv.samples_low},
              {"samples_high", iv.samples_high},
              {"estimate", estimate_json(iv.estimate)}};
}

/// The model's onset against the DEM's (report_data.hpp): `agreement` the outcome,
/// `agrees` true inside the interval or consistent with a bound, false outside, null when
/// not decided or not compared; the grid's offset from the verdicts' bracket beside.
json comparison_json(const OnsetComparison& c) {
  return json{{"agreement", to_string(c.outcome)},
              {"agrees", c.agrees()      ? json(true)
                         : c.disagrees() ? json(false)
                                         : json(nullptr)},
              {"text", c.text},
              {"model_low", c.compared() ? jnum(c.low) : json(nullptr)},
              {"model_high", c.compared() ? jnum(c.high) : json(nullptr)},
              {"grid_offset", c.grid_offset == INT_MAX ? json(nullptr) : json(c.grid_offset)},
              {"grid", c.grid_text}};
}

/// The validation misfit judged against its noise (validation_verdict.hpp); `text` is the
/// answer's sentence.
json validation_json(const ValidationVerdict& v, const std::string& text) {
  const bool judged = v.decision != ValidationDecision::not_judged;
  json blocks = json::array();
  for (const VerdictBlock& b : v.judged)
    blocks.push_back({{"group", b.group},
                      {"measure", b.measure < static_cast<int>(measure_names().size())
                                      ? json(measure_names()[b.measure])
                                      : json(b.measure)},
                      {"unit", b.unit},
                      {"points", b.points},
                      {"samples", b.samples},
                      {"V", jnum(b.misfit)},
                      {"F", jnum(b.floor)},
                      {"lag1", jnum(b.lag1)},
                      {"effective_points", jnum(static_cast<double>(b.points) * b.points /
                                                b.squared_correlation_sum)}});
  return json{
      {"decision", to_string(v.decision)},
      {"reason", judged ? json(nullptr) : json(v.reason)},
      {"points", v.points},
      {"points_left_out", v.points_left_out},
      {"units", v.units},
      {"V", jnum(v.misfit)},
      {"F", jnum(v.noise_floor)},
      {"T", jnum(v.ratio)},
      {"nu1", jnum(v.nu1)},
      {"nu2", jnum(v.nu2)},
      {"lag1_min", jnum(v.lag1_min)},
      {"lag1_max", jnum(v.lag1_max)},
      {"level", kNoiseTestLevel},
      {"critical_value", jnum(v.critical_value)},
      {"noise_test", judged ? json(v.consistent_with_noise ? "pass" : "reject") : json(nullptr)},
      {"D", jnum(v.systematic)},
      {"SE", jnum(v.std_error)},
      {"goal", v.goal},
      {"quantile", kDecisionQuantile},
      {"samples", v.samples},
      {"samples_needed", v.samples_needed > 0 ? json(v.samples_needed) : json(nullptr)},
      {"out_of_reach", v.out_of_reach},
      {"text", text},
      {"blocks", blocks}};
}

/// The answer: the same as the report's first section.
json answer_json(const ReportData& d) {
  json onsets = json::array();
  for (const OnsetView& o : d.onsets) {
    json e{{"name", o.name}};
    e["dem"] = o.dem ? interval_json(*o.dem) : json(nullptr);
    if (o.model) {
      json m = bracket_json(*o.model);
      if (o.percentiles) {
        m["p16"] = jnum((*o.percentiles)[0]);
        m["p50"] = jnum((*o.percentiles)[1]);
        m["p84"] = jnum((*o.percentiles)[2]);
      }
      e["model"] = m;
    } else {
      e["model"] = nullptr;
    }
    e["by_dem_rules"] = o.rule.name.empty() || std::isnan(o.rule.estimate)
                            ? json(nullptr)
                            : json{{"low", jnum(o.rule.low)},
                                   {"high", jnum(o.rule.high)},
                                   {"estimate", jnum(o.rule.estimate)},
                                   {"found", o.rule.found},
                                   {"comparison", comparison_json(o.by_rules)}};
    e["comparison"] = comparison_json(o.own);
    e["range_overlaps"] = o.range_overlaps;
    onsets.push_back(e);
  }
  json a{{"verdict", d.verdict},
         {"verdict_by_dem_rules", d.verdict_by_rules},
         {"agreement", d.agreement.empty() ? json(nullptr) : json(d.agreement)},
         {"onsets_compared", d.counts.compared},
         {"onsets_inside", d.counts.inside},
         {"onsets_within_bound", d.counts.within_bound},
         {"onsets_disagreeing", d.counts.disagreeing},
         {"onsets_undecided", d.counts.undecided},
         {"onsets", onsets},
         {"caveats", d.caveats},
         {"ensemble", d.ensemble}};
  if (!d.validation.empty())
    a["validation"] = validation_json(d.input->fit->validation_verdict, d.validation);
  if (d.input->dem_limits && d.input->reference) {
    const ReferenceLimits& ref = *d.input->reference;
    // dem_limits' estimate, with its width (high / low) beside it.
    const auto estimate = [](const OnsetEstimate& e, double width) {
      if (e.runs <= 0) return json(nullptr);
      json j = estimate_json(e);
      j["width"] = jnum(width);
      return j;
    };
    json rows = json::array();
    for (const ReferenceComparison& c : compare_with_reference(*d.input->dem_limits, ref))
      rows.push_back({{"onset", to_string(c.onset)},
                      {"here", estimate(c.here, c.width_here)},
                      {"reference", estimate(c.reference, c.width_reference)},
                      {"relation", to_string(c.relation)}});
    a["reference"] = {
        {"file", ref.file}, {"runs", ref.runs}, {"samples", ref.samples}, {"onsets", rows}};
  }
  if (d.input->model_limits) {
    a["melan_shakedown"] = jnum(d.input->model_limits->best.melan_shakedown.estimate);
    a["melan_failure"] = jnum(d.input->model_limits->best.melan_failure.estimate);
    // With a threshold on the recall: the static ratcheting limit (null without one).
    const plasticity::LimitBracket& ratcheting = d.input->model_limits->best.melan_ratcheting;
    a["melan_ratcheting"] = ratcheting.found() ? jnum(ratcheting.estimate) : json();
  }
  return a;
}

/// One DEM run, with its comparison with the model if it has one.
json run_json(const RunView& v) {
  const DemRun& run = *v.run;
  const RunComparison* c = v.comparison;
  json r{{"file", run.file},
         {"label", v.label},
         {"sample_seed", run.sample_seed},
         {"amplitude", jnum(run.amplitude)},
         {"p0", jnum(run.p0)},
         {"period", jnum(run.period)},
         {"cycles", run.cycles},
         {"complete", run.complete},
         {"collapsed", run.collapsed},
         {"status", run.status},
         {"quasi_static", run.quasi_static},
         {"quasi_static_summary", run.quasi_static_summary},
         {"role", v.role}};
  if (c) {
    json by = json::object();
    for (std::size_t m = 0; m < measure_names().size() && m < c->misfit_by_measure.size(); ++m)
      by[measure_names()[m]] = jnum(c->misfit_by_measure[m]);
    r["misfit"] = jnum(c->misfit);
    r["relative_misfit"] = jnum(c->relative_misfit);
    r["ensemble_size"] = c->ensemble_size;
    r["compared_cycles"] = c->compared_cycles;
    r["feasible"] = c->feasible;
    r["misfit_by_measure"] = by;
    if (c->tail_first > 0)
      r["tail_rate"] = {{"first_cycle", c->tail_first},
                        {"model", jnum(c->model_tail_rate)},
                        {"dem", jnum(c->dem_tail_rate)},
                        {"dem_std_error", jnum(c->dem_tail_rate_error)}};
    if (std::isfinite(c->dem_collapse_strain))
      r["collapse"] = {{"dem_strain", jnum(c->dem_collapse_strain)},
                       {"model_strain", jnum(c->model_collapse_strain)},
                       {"model_collapsed", c->model_collapsed}};
    r["model_status"] = c->model.message;
    r["model_cycles"] = c->model.cycles_done;
  }
  return r;
}

/// The fit's parameters: value, unit, bounds and scale when fitted, standard errors.
json parameters_json(const std::vector<ParameterView>& parameters) {
  json params = json::array();
  for (const ParameterView& p : parameters) {
    json e{{"name", p.name}, {"value", jnum(p.value)}, {"fitted", p.fitted}};
    if (const std::optional<Parameter> id = find_parameter(p.name))
      e["unit"] = descriptor(*id).unit;
    if (p.spec && p.spec->fitted) {
      e["lower"] = jnum(p.spec->lower);
      e["upper"] = jnum(p.spec->upper);
      e["scale"] = p.spec->log_scale ? "log" : "linear";
    }
    if (p.fitted) {
      e["std_error"] = jnum(p.std_error);
      e["relative_std_error"] = jnum(p.relative);
      e["undetermined"] = p.undetermined;
      e["at_bound"] = p.at_bound.empty() ? json(nullptr) : json(p.at_bound);
    }
    params.push_back(e);
  }
  return params;
}

json correlation_json(const Identifiability& id) {
  json corr = json::array();
  for (Eigen::Index r = 0; r < id.correlation.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < id.correlation.cols(); ++c)
      row.push_back(jnum(id.correlation(r, c)));
    corr.push_back(row);
  }
  return corr;
}

/// The fit: status, misfits, optimiser, parameters and their identifiability, progress.
json fit_json(const FitResult& f, const std::optional<FitSpec>& spec,
              const std::vector<ParameterView>& params) {
  const Identifiability& id = f.identifiability;
  json sv = json::array();
  for (double s : id.singular_values) sv.push_back(jnum(s));
  json confounded = json::array();
  for (const auto& [a, b] : id.confounded) confounded.push_back({a, b});
  return {{"status", to_string(f.status)},
          {"message", f.message},
          {"misfit", jnum(f.misfit)},
          {"validation_misfit", jnum(f.validation_misfit)},
          {"relative_misfit", jnum(f.relative_misfit)},
          {"validation_relative_misfit", jnum(f.validation_relative_misfit)},
          {"relative_noise_floor", jnum(f.relative_noise_floor)},
          {"validation_relative_noise_floor", jnum(f.validation_relative_noise_floor)},
          {"ensemble_centre", spec ? json(to_string(spec->centre)) : json(nullptr)},
          {"evaluations", f.evaluations},
          {"infeasible", f.infeasible},
          {"seconds", jnum(f.seconds)},
          {"global_algorithm", f.global_algorithm},
          {"local_algorithm", f.local_algorithm},
          {"parameters", parameters_json(params)},
          {"fitted_parameters", id.names},
          {"correlation", correlation_json(id)},
          {"singular_values", sv},
          {"undetermined", id.undetermined},
          {"confounded", confounded},
          {"residuals", id.residuals},
          {"progress", progress_json(f.progress)}};
}

/// One DEM run's regime and the measures it was judged by.
json classification_json(const DemClassification& c) {
  return {{"file", c.file},
          {"amplitude", jnum(c.amplitude)},
          {"regime", to_string(c.regime)},
          {"reason", c.reason},
          {"sliding_fraction", jnum(c.sliding_fraction)},
          {"lambda", jnum(c.lambda)},
          {"rate", jnum(c.rate)},
          {"steady_rate", jnum(c.steady_rate)},
          {"rate_ratio", jnum(c.rate_ratio)},
          {"burst_cycles", c.burst_cycles},
          {"burst_strain", jnum(c.burst_strain)},
          {"decay", jnum(c.decay)},
          {"cycles", c.cycles},
          {"arctan",
           {{"fitted", c.arctan.fitted},
            {"a", jnum(c.arctan.a)},
            {"b", jnum(c.arctan.b)},
            {"c", jnum(c.arctan.c)},
            {"d", jnum(c.arctan.d)},
            {"rms", jnum(c.arctan.rms)},
            {"first", c.arctan.first},
            {"last", c.arctan.last}}}};
}

/// The DEM's side: regimes per amplitude and per run, and the onsets they bracket.
json dem_limits_json(const DemLimits& limits) {
  json cls = json::array();
  for (const DemClassification& c : limits.runs) cls.push_back(classification_json(c));
  json lim = json::array();
  for (const AmplitudeInterval& iv : limits.limits) lim.push_back(interval_json(iv));
  json amps = json::array();
  for (const AmplitudeVerdict& v : limits.amplitudes) amps.push_back(amplitude_verdict_json(v));
  return {{"amplitudes", amps},
          {"classifications", cls},
          {"limits", lim},
          {"monotone", limits.monotone},
          {"inversions", limits.inversions}};
}

/// The model's side: the best fit's limits, their spread over the parameter samples, the
/// amplitudes classified.
json model_limits_json(const ModelLimits& m) {
  json best = json::object();
  const plasticity::LimitBracket* bs[] = {&m.best.elastic,         &m.best.shakedown,
                                          &m.best.ratcheting,      &m.best.collapse,
                                          &m.best.melan_shakedown, &m.best.melan_failure};
  for (std::size_t i = 0; i < 6; ++i) best[kBracketKeys[i]] = bracket_json(*bs[i]);
  json pct = json::object();
  for (std::size_t i = 0; i < m.names.size() && i < m.percentiles.size(); ++i)
    pct[m.names[i]] = {
        {"p16", jnum(m.percentiles[i][0])},
        {"p50", jnum(m.percentiles[i][1])},
        {"p84", jnum(m.percentiles[i][2])},
        {"found_fraction", i < m.found_fraction.size() ? jnum(m.found_fraction[i]) : json()}};
  json samples = json::array();
  for (const plasticity::LimitSample& s : m.best.samples)
    samples.push_back({{"amplitude", jnum(s.amplitude)},
                       {"regime", plasticity::to_string(s.regime)},
                       {"clear", s.clear},
                       {"confidence", jnum(s.confidence)}});
  return {{"best", best},
          {"percentiles", pct},
          {"parameter_samples", m.samples},
          {"failed_samples", m.failed},
          {"p0", jnum(m.p0)},
          {"period", jnum(m.period)},
          {"evaluations", m.best.evaluations},
          {"runs", m.best.runs},
          {"unclear", m.best.unclear},
          {"monotone", m.best.monotone},
          {"integrator", plasticity::to_string(m.best.integrator)},
          {"amplitudes_classified", samples},
          {"seconds", jnum(m.seconds)}};
}

/// The model's ratcheting rate against the amplitude, with its regime by the DEM's rules.
json rates_json(const std::vector<RatePoint>& rates) {
  json a = json::array();
  for (const RatePoint& p : rates)
    a.push_back({{"amplitude", jnum(p.amplitude)},
                 {"rate", jnum(p.rate)},
                 {"collapsed", p.collapsed},
                 {"regime_by_dem_rules", p.classified ? json(to_string(p.regime)) : json()}});
  return a;
}

json algorithms_json(const std::vector<AlgorithmComparison>& algorithms) {
  json a = json::array();
  for (const AlgorithmComparison& c : algorithms)
    a.push_back({{"global_algorithm", c.global_algorithm},
                 {"local_algorithm", c.local_algorithm},
                 {"misfit", jnum(c.misfit)},
                 {"seconds", jnum(c.seconds)},
                 {"evaluations", c.evaluations},
                 {"status", to_string(c.status)},
                 {"progress", progress_json(c.progress)}});
  return a;
}

/// The seconds of each phase, and of the plots when they were drawn.
json timings_json(const ReportInput& in, const ReportFigures* figures) {
  json t = json::object();
  for (const auto& [phase, seconds] : in.timings) t[phase] = jnum(seconds);
  if (figures != nullptr) t["report plots"] = jnum(figures->seconds);
  return t;
}

/// Every figure: its image, caption and what it shows (or the amplitude it belongs to).
json figures_json(const ReportFigures& figures) {
  json f = json::array();
  const auto add = [&](const std::optional<ReportFigure>& fig, const std::string& what) {
    if (fig) f.push_back({{"image", fig->image}, {"caption", fig->caption}, {"what", what}});
  };
  add(figures.regime_map, "regime map");
  add(figures.progress, "fit progress");
  add(figures.algorithms, "algorithms");
  for (const AmplitudeFigures& a : figures.amplitudes)
    for (const ReportFigure& fig : a.figures)
      f.push_back(
          {{"image", fig.image}, {"caption", fig.caption}, {"amplitude", jnum(a.amplitude)}});
  return f;
}

}  // namespace

std::string render_report_json(const ReportData& d, const ReportFigures* figures) {
  const ReportInput& in = *d.input;
  json j;
  j["title"] = in.title;
  j["status"] = d.status;
  j["interrupted"] = in.interrupted;
  j["question"] = d.question;
  j["answer"] = answer_json(d);
  j["command"] = in.command;
  j["notes"] = in.notes;
  j["units"] = {
      {"stress", d.stress_unit}, {"time", d.time_unit}, {"strain", "1, compression positive"}};
  j["measures"] = measure_names();
  json runs = json::array();
  for (const RunView& v : d.runs) runs.push_back(run_json(v));
  j["runs"] = runs;
  if (in.fit) j["fit"] = fit_json(*in.fit, in.spec, d.parameters);
  j["model_toml"] = plasticity::to_toml(in.model);
  if (in.dem_limits) j["dem_limits"] = dem_limits_json(*in.dem_limits);
  if (in.model_limits) j["model_limits"] = model_limits_json(*in.model_limits);
  if (!in.model_rates.empty()) j["model_ratcheting_rates"] = rates_json(in.model_rates);
  if (!in.algorithms.empty()) j["algorithms"] = algorithms_json(in.algorithms);
  j["timings"] = timings_json(in, figures);
  if (figures != nullptr) j["figures"] = figures_json(*figures);
  return j.dump(2) + "\n";
}

}  // namespace shakedown::calibration
