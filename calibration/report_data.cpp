#include "calibration/report_data.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <utility>

namespace shakedown::calibration {

namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Relative standard error above which a parameter is called poorly determined.
constexpr double kRelativeErrorGoal = 0.5;

const RunComparison* comparison_for(const std::vector<RunComparison>& all, const DemRun& run) {
  for (const RunComparison& c : all)
    if (c.file == run.file) return &c;
  for (const RunComparison& c : all)  // a comparison built without the file name
    if (c.file.empty() && c.amplitude == run.amplitude) return &c;
  return nullptr;
}

const DemClassification* classification_for(const ReportInput& in, const DemRun& run) {
  if (!in.dem_limits) return nullptr;
  for (const DemClassification& c : in.dem_limits->runs)
    if (c.file == run.file || (c.file.empty() && c.amplitude == run.amplitude)) return &c;
  return nullptr;
}

const std::array<double, 3>* percentiles_of(const ModelLimits& m, Onset onset) {
  const std::string key = model_limit_name(onset);
  for (std::size_t i = 0; i < m.names.size() && i < m.percentiles.size(); ++i)
    if (m.names[i] == key) return &m.percentiles[i];
  return nullptr;
}

/// The interval index of x among the sorted amplitudes: #{a < x} (a ≥ x lies above it).
int interval_index(const std::vector<double>& amplitudes, double x) {
  return static_cast<int>(std::lower_bound(amplitudes.begin(), amplitudes.end(), x) -
                          amplitudes.begin());
}

/// Offset in intervals of the sweep of `estimate` from the DEM's interval ending at `high`.
int offset_of(const std::vector<double>& amplitudes, double high, double estimate) {
  return interval_index(amplitudes, estimate) - interval_index(amplitudes, high);
}

std::string agreement_text(int offset) {
  return offset == 0 ? "inside"
         : std::abs(offset) == 1
             ? (offset > 0 ? "next interval up" : "next interval down")
             : fmt::format("{} intervals {}", std::abs(offset), offset > 0 ? "up" : "down");
}

void compare_onset(OnsetView& o, const std::vector<double>& amplitudes) {
  if (o.dem == nullptr || amplitudes.empty()) {
    o.agreement = "—";
    return;
  }
  if (o.model != nullptr) {
    o.offset = offset_of(amplitudes, o.dem->high, o.model->estimate);
    o.agrees = std::abs(o.offset) <= 1;
    o.agreement = agreement_text(o.offset);
    if (o.percentiles != nullptr)
      o.range_overlaps = (*o.percentiles)[0] <= o.dem->high && (*o.percentiles)[2] > o.dem->low;
  } else {
    o.agreement = "—";
  }
  if (std::isfinite(o.rule.estimate) && !o.rule.name.empty()) {
    o.rule_offset =
        offset_of(amplitudes, o.dem->high, std::isinf(o.rule.high) ? o.rule.high : o.rule.estimate);
    o.rule_agrees = std::abs(o.rule_offset) <= 1;
    o.rule_agreement = agreement_text(o.rule_offset);
  }
}

/// The comparisons the report shows: the input's, else the fit's fitting then validation runs.
std::vector<RunComparison> comparisons_of(const ReportInput& in) {
  std::vector<RunComparison> comparisons = in.comparisons;
  if (comparisons.empty() && in.fit) {
    comparisons = in.fit->fitting;
    comparisons.insert(comparisons.end(), in.fit->validation.begin(), in.fit->validation.end());
  }
  return comparisons;
}

std::map<double, int> runs_per_amplitude(const std::vector<DemRun>& runs) {
  std::map<double, int> count;
  for (const DemRun& run : runs) ++count[run.amplitude];
  return count;
}

/// The runs as the report shows them. An amplitude run on several samples is an ensemble; its
/// runs are told apart by seed. `comparisons` is the report's own (the views point into it).
std::vector<RunView> run_views(const ReportInput& in,
                               const std::vector<RunComparison>& comparisons) {
  std::map<double, int> per_amplitude = runs_per_amplitude(in.runs);
  std::map<std::string, int> tags;
  std::vector<RunView> views;
  for (const DemRun& run : in.runs) {
    RunView v;
    v.run = &run;
    v.comparison = comparison_for(comparisons, run);
    v.classification = classification_for(in, run);
    v.role = v.comparison == nullptr ? "—"
             : v.comparison->fitted  ? "fitting"
             : in.fit                ? "validation"
                                     : "compared";
    const bool several = per_amplitude[run.amplitude] > 1;
    v.label = fmt::format("Δσ = {}", report_number(run.amplitude));
    v.tag = fmt::format("amp_{:g}", run.amplitude);
    if (several && run.sample_seed >= 0) {
      v.label += fmt::format(", seed {}", run.sample_seed);
      v.tag += fmt::format("_seed_{}", run.sample_seed);
    }
    // Two runs that still share a tag (unknown seeds) are numbered.
    const int seen = tags[v.tag]++;
    if (seen > 0) {
      v.tag += fmt::format("_{}", seen + 1);
      v.label += fmt::format(" (run {})", seen + 1);
    }
    views.push_back(v);
  }
  return views;
}

/// The sweep's amplitudes, sorted and distinct: the verdicts', else the classified runs'.
std::vector<double> sweep_amplitudes(const DemLimits& limits) {
  std::vector<double> amplitudes;
  for (const AmplitudeVerdict& v : limits.amplitudes) amplitudes.push_back(v.amplitude);
  if (amplitudes.empty())  // limits built without verdicts: the runs' amplitudes
    for (const DemClassification& c : limits.runs) amplitudes.push_back(c.amplitude);
  std::sort(amplitudes.begin(), amplitudes.end());
  amplitudes.erase(std::unique(amplitudes.begin(), amplitudes.end()), amplitudes.end());
  return amplitudes;
}

/// The onsets from both sides: the DEM's, each compared with the model's, or the model's alone
/// without DEM limits.
std::vector<OnsetView> onset_views(const ReportInput& in) {
  std::vector<OnsetView> onsets;
  const std::vector<RuleOnset> rules = onsets_by_dem_rules(in.model_rates);
  const auto rule_for = [&](Onset onset) {
    for (const RuleOnset& r : rules)
      if (r.onset == onset) return r;
    RuleOnset none;
    none.estimate = kNaN;
    return none;
  };
  if (in.dem_limits) {
    const std::vector<double> amplitudes = sweep_amplitudes(*in.dem_limits);
    for (const AmplitudeInterval& iv : in.dem_limits->limits) {
      OnsetView o;
      o.name = iv.name;
      o.onset = iv.onset;
      o.dem = &iv;
      o.rule = rule_for(iv.onset);
      if (in.model_limits) {
        o.model = &model_limit(in.model_limits->best, o.onset);
        o.percentiles = percentiles_of(*in.model_limits, o.onset);
      }
      compare_onset(o, amplitudes);
      onsets.push_back(o);
    }
  } else if (in.model_limits) {
    for (const Onset onset : kOnsets) {
      OnsetView o;
      o.name = to_string(onset);
      o.onset = onset;
      o.model = &model_limit(in.model_limits->best, onset);
      o.percentiles = percentiles_of(*in.model_limits, onset);
      o.agreement = "—";
      onsets.push_back(o);
    }
  }
  return onsets;
}

/// How many onsets the model's own limit search compared, and of those agreed.
struct StrictCount {
  int compared = 0, agreeing = 0;
};

/// Counts the onsets compared and agreeing, by the verdict's comparison (into `d`) and by the
/// model's own limit search (returned).
StrictCount count_agreement(ReportData& d) {
  StrictCount strict;
  for (const OnsetView& o : d.onsets) {
    if (o.offset != INT_MAX) {
      ++strict.compared;
      if (o.agrees) ++strict.agreeing;
    }
    const int offset = d.verdict_by_rules ? o.rule_offset : o.offset;
    if (offset != INT_MAX) {
      ++d.onsets_compared;
      if (std::abs(offset) <= 1) ++d.onsets_agreeing;
    }
  }
  return strict;
}

/// The fit's parameters with their status; empty without a fit.
std::vector<ParameterView> parameter_views(const ReportInput& in) {
  std::vector<ParameterView> parameters;
  if (!in.fit) return parameters;
  const FitResult& fit = *in.fit;
  const Identifiability& id = fit.identifiability;
  for (std::size_t i = 0; i < parameter_names().size() && i < fit.parameters.size(); ++i) {
    ParameterView p;
    p.name = parameter_names()[i];
    p.value = fit.parameters[i];
    if (in.spec)
      for (const ParameterSpec& ps : in.spec->parameters)
        if (ps.name == p.name) p.spec = &ps;
    p.std_error = kNaN;
    for (std::size_t j = 0; j < id.names.size() && j < id.std_error.size(); ++j)
      if (id.names[j] == p.name) p.std_error = id.std_error[j];
    p.fitted = p.spec ? p.spec->fitted : !std::isnan(p.std_error);
    p.relative = p.fitted && p.value != 0.0 ? p.std_error / std::abs(p.value) : kNaN;
    p.undetermined =
        std::find(id.undetermined.begin(), id.undetermined.end(), p.name) != id.undetermined.end();
    for (const BoundHit& b : fit.at_bound)
      if (b.name == p.name) p.at_bound = b.upper ? "upper" : "lower";
    parameters.push_back(p);
  }
  return parameters;
}

/// The question the report answers, with the loading path of its runs.
std::string question_text(const ReportInput& in, const ReportData& d) {
  const std::string path = in.runs.empty()
                               ? std::string()
                               : fmt::format(" (confining stress P0 = {} {}, load period {} {})",
                                             report_number(in.runs.front().p0), d.stress_unit,
                                             report_number(in.runs.front().period), d.time_unit);
  return "Under repeated loading σ_2 = P0 [1 + Δσ (1 − cos 2πt/t0)/2]" + path +
         ", does the sample shake down or ratchet, and at which load amplitude "
         "Δσ does that "
         "change? Answered by the DEM (regimes of the sweep) and by the fitted "
         "model (its "
         "limits), side by side.";
}

/// The answer in one sentence: whether the two sides agree on every onset compared.
std::string verdict_text(const ReportInput& in, const ReportData& d, StrictCount strict) {
  if (d.onsets_compared == 0 && strict.compared == 0)
    return in.dem_limits ? "The model's limits were not computed, so the two sides "
                           "cannot be "
                           "compared."
                         : "No DEM sweep is given, so only the model's limits are shown.";
  std::vector<std::string> off;
  for (const OnsetView& o : d.onsets) {
    const int offset = d.verdict_by_rules ? o.rule_offset : o.offset;
    if (offset != INT_MAX && std::abs(offset) > 1)
      off.push_back(fmt::format("{} ({})", o.name, agreement_text(offset)));
  }
  const std::string how = d.verdict_by_rules
                              ? "the model's regimes judged by the DEM's rules lie inside the "
                                "DEM's interval or the next one"
                              : "the model's limits lie inside the DEM's interval or the next one";
  std::string verdict =
      d.onsets_agreeing == d.onsets_compared
          ? fmt::format("AGREE: for all {} onsets, {}.", d.onsets_compared, how)
          : fmt::format("DO NOT AGREE: {} of {} onsets agree ({}); off: {}.", d.onsets_agreeing,
                        d.onsets_compared, how, fmt::join(off, "; "));
  if (d.verdict_by_rules && strict.compared > 0)
    verdict += fmt::format(
        " The model's own limit search, which calls any "
        "ratchet however small ratcheting, "
        "agrees on {} of {}.",
        strict.agreeing, strict.compared);
  return verdict;
}

/// How well the ensemble brackets an onset: the samples' own onsets, where they differ, and
/// whether the model's onset lies within their spread. Nothing when the samples agree.
std::optional<std::string> ensemble_caveat(const OnsetView& o, bool verdict_by_rules) {
  if (!o.dem || o.dem->per_sample.empty()) return std::nullopt;
  std::vector<std::pair<std::pair<double, double>, std::vector<std::int64_t>>> groups;
  double low = std::numeric_limits<double>::infinity(), high = 0.0;
  for (const SampleInterval& s : o.dem->per_sample) {
    low = std::min(low, s.low);
    high = std::max(high, s.high);
    auto g = std::find_if(groups.begin(), groups.end(), [&](const auto& e) {
      return e.first == std::pair{s.low, s.high};
    });
    if (g == groups.end()) {
      groups.push_back({{s.low, s.high}, {}});
      g = groups.end() - 1;
    }
    g->second.push_back(s.seed);
  }
  if (groups.size() < 2) return std::nullopt;
  std::vector<std::string> parts;
  for (const auto& [interval, seeds] : groups)
    parts.push_back(fmt::format("{} (seed{} {})", interval_text(interval.first, interval.second),
                                seeds.size() > 1 ? "s" : "", fmt::join(seeds, ", ")));
  std::string model;
  const bool by_rules = verdict_by_rules && o.rule_offset != INT_MAX;
  const double m_low = by_rules ? o.rule.low : (o.model ? o.model->low : kNaN);
  const double m_high = by_rules ? o.rule.high : (o.model ? o.model->high : kNaN);
  if (std::isfinite(m_low) && !std::isnan(m_high)) {
    // The samples whose own interval (a, b] the model's (m_low, m_high] meets.
    std::vector<std::int64_t> met;
    for (const SampleInterval& s : o.dem->per_sample)
      if (m_high > s.low && m_low < s.high) met.push_back(s.seed);
    model = fmt::format("; the model's{}, {}, {}", by_rules ? " (by the DEM's rules)" : "",
                        interval_text(m_low, m_high),
                        met.empty() ? "meets no sample's interval"
                                    : fmt::format("meets the interval of seed{} {}",
                                                  met.size() > 1 ? "s" : "", fmt::join(met, ", ")));
  }
  return fmt::format(
      "The samples do not share one onset of {}: their own onsets are {}{}. "
      "The ensemble "
      "brackets this onset only to {}; more samples per amplitude narrow it.",
      o.name, fmt::join(parts, ", "), model, interval_text(low, high));
}

/// The validation misfit against its goal, judged on the scale-free misfit (data-RMS-scaled),
/// which an ensemble's noise-scaled χ² is not.
std::optional<std::string> validation_caveat(const FitResult& fit, bool ensemble) {
  const double v = fit.validation_relative_misfit;
  const double floor = fit.validation_relative_noise_floor;
  std::string noise;
  if (ensemble && floor > 0.0) {
    // The floor falls as 1/n: the samples per amplitude that would bring it under the goal.
    int samples = 1;
    for (const RunComparison& c : fit.validation) samples = std::max(samples, c.ensemble_size);
    noise = fmt::format(
        ". The ensembles' own noise sets its floor: a model equal to the DEM's "
        "expected "
        "response would score about {} on these samples{}",
        report_number(floor),
        floor > kValidationMisfitGoal
            ? fmt::format(", so the goal is below what {} samples per "
                          "amplitude can show "
                          "(about {} would bring the floor under it)",
                          samples,
                          report_number(std::ceil(samples * floor / kValidationMisfitGoal)))
            : std::string());
  }
  if (!std::isfinite(v)) return std::nullopt;
  // Judged against its noise, the goal applies to the systematic part (the answer's sentence).
  const std::string goal =
      fit.validation_verdict.decision != ValidationDecision::not_judged
          ? fmt::format(
                "the goal of {} applies to its systematic part, judged against its "
                "noise above",
                kValidationMisfitGoal)
          : fmt::format("{} the goal of {}", v <= kValidationMisfitGoal ? "within" : "ABOVE",
                        kValidationMisfitGoal);
  return fmt::format(
      "Validation misfit {} (relative, scale-free) on the amplitudes not "
      "fitted ({}){}{}.",
      report_number(v), goal,
      ensemble ? fmt::format("; against the ensembles' noise it is χ² = {}",
                             report_number(fit.validation_misfit))
               : std::string(),
      noise);
}

/// Validation runs that compare nothing (they closed no cycle from first_cycle on, e.g.
/// collapsed first): the misfit does not cover them, per amplitude.
std::optional<std::string> uncovered_validation_caveat(const ReportInput& in) {
  std::map<double, std::pair<int, int>> uncovered;  // amplitude → (compare nothing, runs)
  int left_out = 0;
  for (const RunComparison& c : in.fit->validation) {
    auto& [none, all] = uncovered[c.amplitude];
    ++all;
    if (c.compared_cycles == 0) {
      ++none;
      ++left_out;
    }
  }
  std::vector<std::string> gaps;
  for (const auto& [amplitude, counts] : uncovered)
    if (counts.first > 0)
      gaps.push_back(fmt::format("{} of {} at amplitude {}", counts.first, counts.second,
                                 report_number(amplitude)));
  if (gaps.empty()) return std::nullopt;
  return fmt::format(
      "The validation misfit leaves out {} validation run(s): "
      "{} close no cycle from cycle "
      "{} on, so they have nothing to compare (a run that "
      "collapses in its first cycles "
      "closes none).",
      left_out, fmt::join(gaps, ", "), in.spec ? in.spec->first_cycle : 1);
}

/// The fitted parameters the data do not determine, and those on a bound.
void add_parameter_caveats(ReportData& d) {
  std::vector<std::string> poor, bound;
  for (const ParameterView& p : d.parameters) {
    if (!p.fitted) continue;
    if (p.undetermined || !(p.relative < kRelativeErrorGoal))
      poor.push_back(fmt::format("{} (relative standard error {}{})", p.name,
                                 report_number(p.relative, 2),
                                 p.undetermined ? ", a near-singular direction" : ""));
    if (!p.at_bound.empty()) bound.push_back(fmt::format("{} ({} bound)", p.name, p.at_bound));
  }
  d.caveats.push_back(
      poor.empty() ? fmt::format("Every fitted parameter is determined (relative standard error "
                                 "below {}).",
                                 kRelativeErrorGoal)
                   : fmt::format("Not determined by the data (relative standard error ≥ {}): "
                                 "{}. Fix them or give the data that constrains them.",
                                 kRelativeErrorGoal, fmt::join(poor, "; ")));
  if (!bound.empty())
    d.caveats.push_back(
        fmt::format("On a bound: {}: the optimum may lie beyond it; widen the "
                    "bounds or the model lacks a "
                    "term the data need.",
                    fmt::join(bound, "; ")));
}

/// The DEM runs a rate-independent model cannot follow; nothing when every run is quasi-static.
std::optional<std::string> rate_dependence_caveat(const std::vector<DemRun>& runs) {
  int dynamic = 0;
  for (const DemRun& run : runs)
    if (!run.collapsed && run.quasi_static_judged && !run.quasi_static) ++dynamic;
  if (dynamic == 0) return std::nullopt;
  return fmt::format(
      "{} of {} DEM runs are rate-dependent (fail the "
      "quasi-static criterion): a "
      "rate-independent model cannot follow them.",
      dynamic, runs.size());
}

}  // namespace

std::string report_number(double x, int digits) {
  if (std::isnan(x)) return "—";
  if (std::isinf(x)) return x > 0 ? "∞" : "−∞";
  return fmt::format("{:.{}g}", x, digits);
}

std::string interval_text(double low, double high) {
  return fmt::format("({}, {}]", report_number(low), report_number(high));
}

ReportData report_data(const ReportInput& in) {
  ReportData d;
  d.input = &in;
  const bool failed = in.fit && in.fit->status == FitStatus::failed;
  d.status = in.interrupted ? "interrupted" : (failed ? "failed" : "complete");
  d.stress_unit = !in.runs.empty() && !in.runs.front().stress_unit.empty()
                      ? in.runs.front().stress_unit
                      : in.model.stress_unit;
  d.time_unit = in.runs.empty() ? in.model.time_unit : in.runs.front().time_unit;
  d.comparisons = comparisons_of(in);
  for (const auto& [amplitude, runs] : runs_per_amplitude(in.runs))
    d.ensemble = d.ensemble || runs > 1;
  d.runs = run_views(in, d.comparisons);
  d.onsets = onset_views(in);
  // The verdict compares the DEM's rules on both sides wherever the model has a rate curve.
  d.verdict_by_rules = std::any_of(d.onsets.begin(), d.onsets.end(),
                                   [](const OnsetView& o) { return o.rule_offset != INT_MAX; });
  const StrictCount strict = count_agreement(d);
  d.parameters = parameter_views(in);
  d.question = question_text(in, d);
  d.verdict = verdict_text(in, d, strict);
  if (in.fit && !in.fit->validation.empty())
    d.validation = validation_verdict_text(in.fit->validation_verdict);

  const auto add = [&d](std::optional<std::string> caveat) {
    if (caveat) d.caveats.push_back(std::move(*caveat));
  };
  for (const OnsetView& o : d.onsets) add(ensemble_caveat(o, d.verdict_by_rules));
  if (in.fit) {
    add(validation_caveat(*in.fit, d.ensemble));
    add(uncovered_validation_caveat(in));
    add_parameter_caveats(d);
  }
  add(rate_dependence_caveat(in.runs));
  return d;
}

}  // namespace shakedown::calibration
