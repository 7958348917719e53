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

std::string grid_text(int offset) {
  return offset == 0 ? "inside"
         : std::abs(offset) == 1
             ? (offset > 0 ? "next interval up" : "next interval down")
             : fmt::format("{} intervals {}", std::abs(offset), offset > 0 ? "up" : "down");
}

/// The model's onset (low = high: a number; else a bracket or a bound) against the DEM's
/// estimate: its outcome and text (see report_data.hpp).
void judge_against_estimate(const OnsetEstimate& e, OnsetComparison& c) {
  const bool interval = e.placement == OnsetPlacement::estimated;
  if (e.runs == 0 || e.placement == OnsetPlacement::unplaced) {
    c.outcome = OnsetAgreement::undecided;
    c.text = "not decided: the DEM's runs do not place this onset";
    return;
  }
  // The DEM's range: the interval, a bound's half-line (low 0 or high ∞), or "between".
  const double low = e.low, high = e.high;
  const std::string range = interval ? fmt::format("the {:g} % interval", 100.0 * e.level)
                            : e.placement == OnsetPlacement::between ? std::string("the range")
                                                                     : std::string("the bound");
  if (low <= c.low && c.high <= high) {
    c.outcome = interval ? OnsetAgreement::inside : OnsetAgreement::within_bound;
    c.text = interval ? "agrees: inside " + range : "consistent with " + range;
  } else if (c.high < low || c.low > high) {
    c.outcome = interval ? OnsetAgreement::outside : OnsetAgreement::beyond_bound;
    c.text = fmt::format("DISAGREES: {} {}", c.high < low ? "below" : "above", range);
  } else {  // a model's bound or bracket straddles an end of the DEM's range
    c.outcome = OnsetAgreement::undecided;  // first: model_onset_text reads it
    c.text = fmt::format("not decided: the model's onset, {}, reaches into {}", model_onset_text(c),
                         range);
  }
}

/// Compares the model's onset, low = high = a number, a bracket or a bound, with the DEM's
/// `dem`.
OnsetComparison compare_with_dem(const AmplitudeInterval& dem,
                                 const std::vector<double>& amplitudes, double low, double high) {
  OnsetComparison c;
  c.low = low;
  c.high = high;
  judge_against_estimate(dem.estimate, c);
  if (!amplitudes.empty()) {
    // On the grid a bound counts as its open end (∞ above the model's range).
    c.grid_offset = offset_of(amplitudes, dem.high, high);
    c.grid_text = grid_text(c.grid_offset);
  }
  return c;
}

void compare_onset(OnsetView& o, const std::vector<double>& amplitudes) {
  if (o.dem == nullptr) return;
  const double inf = std::numeric_limits<double>::infinity();
  if (o.model != nullptr) {
    const plasticity::LimitBracket& m = *o.model;
    const double low = m.location == plasticity::LimitLocation::below_range   ? 0.0
                       : m.location == plasticity::LimitLocation::above_range ? m.low
                                                                              : m.estimate;
    const double high = m.location == plasticity::LimitLocation::below_range   ? m.high
                        : m.location == plasticity::LimitLocation::above_range ? inf
                                                                               : m.estimate;
    o.own = compare_with_dem(*o.dem, amplitudes, low, high);
    const OnsetEstimate& e = o.dem->estimate;
    if (o.percentiles != nullptr && e.runs > 0 && e.placement != OnsetPlacement::unplaced)
      o.range_overlaps = (*o.percentiles)[0] <= e.high && (*o.percentiles)[2] >= e.low;
  }
  if (std::isfinite(o.rule.estimate) && !o.rule.name.empty()) {
    // Found: the bracket (low, high] of the rate curve's grid, which straddles an end of the
    // DEM's interval when the curve cannot tell; not found: beyond the grid, a bound (above:
    // high = ∞; below: low = 0).
    o.by_rules = compare_with_dem(*o.dem, amplitudes, o.rule.low, o.rule.high);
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
      onsets.push_back(o);
    }
  }
  return onsets;
}

void count(const OnsetComparison& c, AgreementCount& n) {
  if (!c.compared()) return;
  ++n.compared;
  n.inside += c.outcome == OnsetAgreement::inside;
  n.within_bound += c.outcome == OnsetAgreement::within_bound;
  n.disagreeing += c.disagrees();
  n.undecided += c.outcome == OnsetAgreement::undecided;
}

/// Counts the onsets by outcome: by the verdict's comparison and by the model's own search.
void count_agreement(ReportData& d) {
  for (const OnsetView& o : d.onsets) {
    count(o.own, d.own_counts);
    count(d.verdict_by_rules ? o.by_rules : o.own, d.counts);
  }
  const AgreementCount& n = d.counts;
  d.agreement = n.compared == 0     ? ""
                : n.disagreeing > 0 ? "DO NOT AGREE"
                : n.undecided > 0   ? "UNDECIDED"
                                    : "AGREE";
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

/// "a", "a and b", "a, b and c".
std::string and_join(const std::vector<std::string>& names) {
  if (names.size() < 2) return names.empty() ? std::string() : names.front();
  return fmt::format("{} and {}", fmt::join(names.begin(), names.end() - 1, ", "), names.back());
}

/// The outcomes of `n` in words, those with none left out: "1 inside the DEM's 90 %
/// interval, 1 consistent with its bound, 1 outside".
std::string counts_text(const AgreementCount& n) {
  std::vector<std::string> parts;
  if (n.inside > 0) parts.push_back(fmt::format("{} inside the DEM's 90 % interval", n.inside));
  if (n.within_bound > 0)
    parts.push_back(fmt::format("{} consistent with its bound", n.within_bound));
  if (n.disagreeing > 0) parts.push_back(fmt::format("{} outside", n.disagreeing));
  if (n.undecided > 0) parts.push_back(fmt::format("{} not decided", n.undecided));
  return fmt::format("{}", fmt::join(parts, ", "));
}

/// The answer in one sentence: the headline (AGREE, DO NOT AGREE, UNDECIDED) with the onsets
/// of each outcome, and the model's own limit search beside it.
std::string verdict_text(const ReportInput& in, const ReportData& d) {
  if (d.counts.compared == 0 && d.own_counts.compared == 0)
    return in.dem_limits ? "The model's limits were not computed, so the two sides cannot be "
                           "compared."
                         : "No DEM sweep is given, so only the model's limits are shown.";
  std::vector<std::string> inside, bound, off, undecided;
  for (const OnsetView& o : d.onsets) {
    const OnsetComparison& c = d.verdict_by_rules ? o.by_rules : o.own;
    // "DISAGREES: below the bound" → "below the bound"
    const auto why = [&c] { return c.text.substr(c.text.find(": ") + 2); };
    if (c.outcome == OnsetAgreement::inside) inside.push_back(o.name);
    if (c.outcome == OnsetAgreement::within_bound) bound.push_back(o.name);
    if (c.disagrees())
      off.push_back(fmt::format("{} (model {}, {}: DEM {})", o.name, model_onset_text(c), why(),
                                onset_text(o.dem->estimate)));
    if (c.outcome == OnsetAgreement::undecided)
      undecided.push_back(fmt::format("{} ({})", o.name, why()));
  }
  // What the onsets that neither disagree nor are undecided say.
  std::vector<std::string> parts;
  if (!inside.empty())
    parts.push_back("lie inside the DEM's 90 % interval for " + and_join(inside));
  if (!bound.empty())
    parts.push_back(fmt::format("are consistent with the DEM's bound{} for {}",
                                bound.size() == 1 ? "" : "s", and_join(bound)));
  const std::string model = d.verdict_by_rules ? "the model's onsets judged by the DEM's rules"
                                               : "the model's own limits";
  const std::string agreeing =
      parts.empty() ? std::string() : fmt::format("{} {}", model, and_join(parts));
  const AgreementCount& n = d.counts;
  std::string verdict;
  if (n.compared == 0)
    verdict = "The model's onsets by the DEM's rules could not be compared.";
  else if (n.disagreeing > 0)
    verdict = fmt::format("DO NOT AGREE: {} of {} onsets {} outside the DEM's range: {}.{}{}",
                          n.disagreeing, n.compared, n.disagreeing == 1 ? "lies" : "lie",
                          fmt::join(off, "; "),
                          undecided.empty() ? "" : " Not decided: " + and_join(undecided) + ".",
                          agreeing.empty() ? "" : " For the others, " + agreeing + ".");
  else if (n.undecided > 0)
    verdict = fmt::format("UNDECIDED: {} of {} onsets not decided: {}.{} None lies outside.",
                          n.undecided, n.compared, and_join(undecided),
                          agreeing.empty() ? "" : " For the others, " + agreeing + ".");
  else
    verdict = fmt::format("AGREE on all {} onsets: {}.", n.compared, agreeing);
  if (d.verdict_by_rules && d.own_counts.compared > 0)
    verdict += fmt::format(
        " The model's own limit search (any ratchet, however small, is ratcheting): of {} "
        "onsets, {}.",
        d.own_counts.compared, counts_text(d.own_counts));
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
  const bool by_rules = verdict_by_rules && o.by_rules.compared();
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

std::string to_string(OnsetAgreement agreement) {
  switch (agreement) {
    case OnsetAgreement::not_compared:
      return "not compared";
    case OnsetAgreement::inside:
      return "inside";
    case OnsetAgreement::outside:
      return "outside";
    case OnsetAgreement::within_bound:
      return "within bound";
    case OnsetAgreement::beyond_bound:
      return "beyond bound";
    case OnsetAgreement::undecided:
      return "undecided";
  }
  return "not compared";
}

std::string model_onset_text(const OnsetComparison& c) {
  if (!c.compared()) return "—";
  if (c.low == c.high) return report_number(c.low);
  if (std::isinf(c.high)) return "> " + report_number(c.low);
  return c.low > 0.0 ? interval_text(c.low, c.high) : "< " + report_number(c.high);
}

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
                                   [](const OnsetView& o) { return o.by_rules.compared(); });
  count_agreement(d);
  d.parameters = parameter_views(in);
  d.question = question_text(in, d);
  d.verdict = verdict_text(in, d);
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
