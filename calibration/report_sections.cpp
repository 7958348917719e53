#include "calibration/report_sections.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace shakedown::calibration {

namespace {

namespace fs = std::filesystem;

std::string num(double x, int digits = 4) {
  return report_number(x, digits);
}

std::string base_name(const std::string& file) {
  const fs::path p(file);
  // In an ensemble the sample's folder tells the runs apart: seed_2/dem_amp_0.1.h5.
  const std::string parent = p.parent_path().filename().string();
  return parent.starts_with("seed_") ? parent + "/" + p.filename().string() : p.filename().string();
}

std::string confidence_text(double confidence, int samples) {
  if (samples <= 0 || std::isnan(confidence)) return "—";
  return fmt::format("{}/{}", static_cast<int>(std::lround(confidence * samples)), samples);
}

/// "×1.42", or "—" for a bound or an unplaced onset.
std::string width_text(double width) {
  return std::isfinite(width) ? fmt::format("×{:.3g}", width) : std::string("—");
}

/// The DEM's onsets here against a larger sweep's (ReportInput::reference).
void reference_table(const DemLimits& limits, const ReferenceLimits& reference, Document& doc) {
  const std::vector<ReferenceComparison> rows = compare_with_reference(limits, reference);
  if (rows.empty()) return;
  const std::string name = fs::path(reference.file).filename().string();
  doc.paragraph(fmt::format(
      "Against a larger sweep ({}: {} runs of {} samples): where its onsets lie, and how much "
      "wider this sweep's intervals are (width: high / low of the interval).",
      name, reference.runs, reference.samples));
  std::vector<std::vector<std::string>> table;
  for (const ReferenceComparison& c : rows) {
    const auto text = [](const OnsetEstimate& e) {
      return e.runs > 0 ? onset_text(e) : std::string("—");
    };
    table.push_back({to_string(c.onset), text(c.here), width_text(c.width_here), text(c.reference),
                     width_text(c.width_reference), to_string(c.relation)});
  }
  doc.table({"onset", "DEM here: Δσ₅₀ (90 %)", "width", name, "width", "here against it"}, table);
}

void answer_section(const ReportData& d, const ReportFigures& figures, Document& doc) {
  const ReportInput& in = *d.input;
  doc.heading(2, "The answer");
  doc.paragraph(d.question);
  doc.paragraph(d.verdict, /*emphasis=*/true);
  if (!d.validation.empty()) doc.paragraph(d.validation);
  if (!d.onsets.empty()) doc.table(answer_header(), answer_rows(d));
  if (figures.regime_map) doc.figure(figures.regime_map->image, figures.regime_map->caption);
  if (in.dem_limits) {
    const OnsetEstimate* any = nullptr;
    std::vector<std::string> bounds;
    for (const AmplitudeInterval& iv : in.dem_limits->limits) {
      if (iv.estimate.runs == 0) continue;
      any = &iv.estimate;
      if (iv.estimate.placement != OnsetPlacement::estimated)
        bounds.push_back(
            fmt::format("{}: {} ({})", iv.name, onset_text(iv.estimate), iv.estimate.note));
    }
    if (any)
      doc.paragraph(fmt::format(
          "DEM Δσ₅₀: the median over samples of the amplitude at which a sample's runs reach "
          "the onset. Each sample's runs bracket its own onset, and ln(onset) is fitted as a "
          "normal to these intervals by maximum likelihood (a run without a seed is a sample "
          "of its own); the {:g} % interval by profile likelihood (the χ²₁ quantile {:.4f} "
          "calibrated to the number of samples), within the sampled range. Where the runs "
          "cannot place an onset it is a bound (docs/calibration.md §5){}{}",
          100.0 * any->level, any->chi2_quantile, bounds.empty() ? "." : ": ",
          bounds.empty() ? std::string() : fmt::format("{}.", fmt::join(bounds, "; "))));
  }
  if (in.dem_limits && in.reference) reference_table(*in.dem_limits, *in.reference, doc);
  doc.paragraph(
      std::string(d.ensemble ? "Samples agreeing: of the samples run at each end of the DEM's "
                               "interval, how many are on that side of the onset (below it at "
                               "the lower end, at or above it at the upper end). "
                             : "") +
      "The model's onsets are given twice: its rate curve along the DEM path classified by the "
      "DEM's rules (the same thresholds on the same measures: the like-for-like comparison the "
      "verdict uses), and its own limit search, which calls any ratchet, however small, "
      "ratcheting. Agreement: the model's onset agrees inside the DEM's 90 % interval and "
      "disagrees outside it; against a bound or \"between\" it can only be consistent with it "
      "(or outside it); where the DEM's runs do not place the onset it is not decided. After "
      "each, in brackets, where the model's onset falls on the sweep's grid from the bracket "
      "of the DEM's verdicts (the majority regime per amplitude).");
  for (const std::string& c : d.caveats) doc.paragraph(c);
  if (in.model_limits) {
    const plasticity::ShakedownLimits& best = in.model_limits->best;
    std::string text = fmt::format(
        "Melan (the fitted model's static bounds): elastic shakedown is guaranteed up to "
        "Δσ = {}; the failure surface is reached from Δσ = {}.",
        num(best.melan_shakedown.estimate), num(best.melan_failure.estimate));
    if (best.melan_ratcheting.found()) {
      text += fmt::format(
          " With its threshold on the recall the settled loops close (no ratchet in the long "
          "run) up to Δσ = {}.",
          num(best.melan_ratcheting.estimate));
      // Below that limit a threshold with memory still grows by its share of each excursion
      // beyond it, and a small excursion far from the centre takes very many cycles to be
      // covered: the cycles the limit search runs end while the ratchet is still dying out.
      if (in.model.recall_threshold.has_memory() && best.ratcheting.found() &&
          best.ratcheting.estimate < best.melan_ratcheting.estimate)
        text += fmt::format(
            " Below it the threshold's memory makes the ratchet die out only as the threshold "
            "grows, which for small excursions takes more cycles than the limit search runs: "
            "that is why its own limit of ratcheting, Δσ = {}, lies lower.",
            num(best.ratcheting.estimate));
    }
    doc.paragraph(text);
  }
}

void dem_runs_section(const ReportData& d, Document& doc) {
  const ReportInput& in = *d.input;
  doc.heading(2, "DEM runs");
  if (!in.runs.empty())
    doc.paragraph(fmt::format("P0 = {} {}, period {} {}; strains compression positive.",
                              num(in.runs.front().p0), d.stress_unit, num(in.runs.front().period),
                              d.time_unit));
  if (in.dem_limits && d.ensemble) {
    doc.heading(3, "Per amplitude, over the samples");
    std::vector<std::vector<std::string>> rows;
    for (const AmplitudeVerdict& v : in.dem_limits->amplitudes)
      rows.push_back(
          {num(v.amplitude), std::to_string(v.samples), to_string(v.regime),
           fmt::format("{}/{}", v.agreeing, v.samples),
           fmt::format("{} ± {}", num(v.rate_mean, 3), num(v.rate_std, 2)),
           fmt::format("{} … {}", num(v.rate_min, 3), num(v.rate_max, 3)),
           fmt::format("{}/{}/{}/{}", v.counts[0], v.counts[1], v.counts[2], v.counts[3])});
    doc.table({"Δσ", "samples", "verdict", "agreeing", "dγ/dN mean ± std", "dγ/dN range",
               "viscous/plastic/ratcheting/collapse"},
              rows);
  }
  std::vector<std::vector<std::string>> rows;
  for (const RunView& v : d.runs)
    rows.push_back({base_name(v.run->file), num(v.run->amplitude), v.role,
                    std::to_string(v.run->cycles), v.run->complete ? "yes" : "no",
                    v.run->collapsed ? "yes" : "no", v.run->status});
  if (d.ensemble) doc.heading(3, "Every run");
  doc.table({"file", "Δσ", "role", "cycles", "complete", "collapsed", "status"}, rows);
  // Collapsed runs end in flow, which is dynamic by nature: they are named apart.
  std::vector<std::string> dynamic;
  int collapsed = 0, unjudged = 0;
  for (const DemRun& run : in.runs) {
    if (run.collapsed)
      ++collapsed;
    else if (!run.quasi_static_judged)
      ++unjudged;
    else if (!run.quasi_static)
      dynamic.push_back(fmt::format("{} ({})", base_name(run.file), run.quasi_static_summary));
  }
  std::string flow =
      collapsed > 0 ? fmt::format(" {} collapsed run(s) end in flow and are not judged.", collapsed)
                    : std::string();
  if (unjudged > 0) flow += fmt::format(" {} run(s) had no cycle to judge.", unjudged);
  doc.paragraph(dynamic.empty()
                    ? "Quasi-static: every DEM run that did not collapse passes the quasi-static "
                      "criterion (median phase lag and inertial number below their limits)." +
                          flow
                    : fmt::format("Rate-dependent DEM loops: {} of {} runs fail the quasi-static "
                                  "criterion, so a rate-independent model cannot follow them: "
                                  "{}.{}",
                                  dynamic.size(), in.runs.size(), fmt::join(dynamic, "; "), flow));
}

void fit_section(const ReportData& d, Document& doc) {
  const FitResult& fit = *d.input->fit;
  doc.heading(2, "Fit");
  doc.paragraph(fmt::format(
      "Status: {}{}. Misfit {} on the fitting runs, {} on the validation runs; relative "
      "(scale-free: residuals over the RMS of the data, 1 = off by the typical size of the data) "
      "{} and {}. {} model evaluations ({} infeasible) in {}; algorithms: global {}, local {}.",
      to_string(fit.status), fit.message.empty() ? "" : " (" + fit.message + ")", num(fit.misfit),
      num(fit.validation_misfit), num(fit.relative_misfit), num(fit.validation_relative_misfit),
      fit.evaluations, fit.infeasible, fmt::format("{:.3g} s", fit.seconds),
      fit.global_algorithm.empty() ? "—" : fit.global_algorithm,
      fit.local_algorithm.empty() ? "—" : fit.local_algorithm));
  doc.heading(3, "Parameters");
  std::vector<std::vector<std::string>> rows;
  for (const ParameterView& p : d.parameters) {
    std::string status = p.fitted ? (p.undetermined ? "fitted, undetermined" : "fitted") : "fixed";
    if (!p.at_bound.empty()) status += ", on the " + p.at_bound + " bound";
    const std::optional<Parameter> id = find_parameter(p.name);
    rows.push_back({p.name, id ? descriptor(*id).unit : "", num(p.value, 6),
                    p.fitted ? num(p.std_error, 3) : "",
                    p.fitted && p.value != 0.0 ? num(p.relative, 3) : "", status,
                    p.spec && p.spec->fitted
                        ? fmt::format("[{}, {}] {}", num(p.spec->lower), num(p.spec->upper),
                                      p.spec->log_scale ? "log" : "linear")
                        : ""});
  }
  doc.table({"parameter", "unit", "value", "std error", "relative", "status", "bounds"}, rows);
  const Identifiability& id = fit.identifiability;
  doc.paragraph(
      id.undetermined.empty()
          ? "No near-singular direction: every fitted parameter is constrained by the data."
          : "Not determined by the data: " + fmt::format("{}", fmt::join(id.undetermined, ", ")) +
                " (a near-singular direction of the residual Jacobian loads on them, "
                "or their relative standard error exceeds 1).");
  if (!id.confounded.empty()) {
    std::vector<std::string> pairs;
    for (const auto& [a, b] : id.confounded) pairs.push_back(a + " and " + b);
    doc.paragraph(fmt::format(
        "Not told apart by the data: {} (their estimates are correlated by {} or more: the data "
        "fix a combination of them, not each; add amplitudes where they act differently, or "
        "fix one).",
        fmt::join(pairs, "; "), kConfoundedCorrelation));
  }
  if (id.correlation.rows() > 1 &&
      id.correlation.rows() == static_cast<Eigen::Index>(id.names.size())) {
    doc.heading(3, "Correlations of the fitted parameters");
    std::vector<std::string> header = {""};
    header.insert(header.end(), id.names.begin(), id.names.end());
    std::vector<std::vector<std::string>> crow;
    for (Eigen::Index i = 0; i < id.correlation.rows(); ++i) {
      std::vector<std::string> r = {id.names[i]};
      for (Eigen::Index j = 0; j < id.correlation.cols(); ++j)
        r.push_back(fmt::format("{:.2f}", id.correlation(i, j)));
      crow.push_back(r);
    }
    doc.table(header, crow);
  }
}

/// The runs of the misfit table's rows: an ensemble's samples (one comparison group) share
/// one row, in the order of its first sample; every other run has its own.
std::vector<std::vector<const RunView*>> misfit_rows(const ReportData& d) {
  std::vector<std::vector<const RunView*>> rows;
  for (const RunView& v : d.runs) {
    const RunComparison* c = v.comparison;
    auto same = rows.end();
    if (c != nullptr && c->ensemble_size > 1)
      same = std::find_if(rows.begin(), rows.end(), [&](const auto& row) {
        const RunComparison* first = row.front()->comparison;
        return first != nullptr && first->ensemble_size > 1 && first->fitted == c->fitted &&
               first->ensemble == c->ensemble;
      });
    if (same == rows.end())
      rows.push_back({&v});
    else
      same->push_back(&v);
  }
  return rows;
}

/// The runs of one row: the file, or an ensemble's file and seeds ("dem_amp_0.1.h5, seeds 1,
/// 2, 3") when its samples' files differ only in their seed's folder, else every file.
std::string runs_text(const std::vector<const RunView*>& runs) {
  if (runs.size() == 1) return base_name(runs.front()->run->file);
  const std::string file = fs::path(runs.front()->run->file).filename().string();
  std::vector<std::string> seeds, files;
  for (const RunView* v : runs) {
    files.push_back(base_name(v->run->file));
    if (v->run->sample_seed >= 0 && fs::path(v->run->file).filename().string() == file)
      seeds.push_back(std::to_string(v->run->sample_seed));
  }
  return seeds.size() == runs.size() ? fmt::format("{}, seeds {}", file, fmt::join(seeds, ", "))
                                     : fmt::format("{}", fmt::join(files, ", "));
}

void misfit_section(const ReportData& d, Document& doc) {
  if (d.comparisons.empty()) return;
  doc.heading(2, "Misfit per run and measure");
  const bool median = d.input->spec && d.input->spec->centre == EnsembleCentre::median;
  doc.paragraph(
      d.ensemble
          ? fmt::format(
                "Mean squared scaled residual per run and measure. Runs of one amplitude are an "
                "ensemble: the model is compared with the samples' {}, each residual scaled by "
                "the ensemble's noise (the standard error of the {}), so the misfit is a reduced "
                "χ² (1: off by the noise), one per ensemble: its row lists its samples. "
                "\"relative\" scales by the RMS of the data instead (1: off by the typical size "
                "of the data). A measure with weight 0 shows —, and so does a run that closes "
                "no cycle to compare (it collapsed first).",
                median ? "median cycle by cycle (the middle sample, which follows the majority "
                         "when the samples split into regimes)"
                       : "mean",
                to_string(median ? EnsembleCentre::median : EnsembleCentre::mean))
          : std::string("Mean squared scaled residual (model − DEM) / RMS of the DEM measure, per "
                        "run and per measure; a measure with weight 0 shows —, and so does a "
                        "run that closes no cycle to compare (it collapsed first)."));
  std::vector<std::string> header = {"run",      "Δσ",     "role",    "cycles",
                                     "compared", "misfit", "relative"};
  for (const auto& m : measure_names()) header.push_back(m);
  std::vector<std::vector<std::string>> rows;
  for (const std::vector<const RunView*>& runs : misfit_rows(d)) {
    const RunView& v = *runs.front();
    const RunComparison* c = v.comparison;
    std::vector<std::string> r = {runs_text(runs), num(v.run->amplitude), v.role,
                                  std::to_string(v.run->cycles)};
    if (c == nullptr) {
      r.push_back("—");
    } else {
      r.push_back(std::to_string(c->compared_cycles));
      const bool none = c->compared_cycles == 0;
      r.push_back(!c->feasible ? "infeasible" : none ? "—" : num(c->misfit));
      r.push_back(c->feasible && !none ? num(c->relative_misfit) : "—");
      for (std::size_t m = 0; m < measure_names().size(); ++m)
        r.push_back(m < c->misfit_by_measure.size() && !none ? num(c->misfit_by_measure[m]) : "—");
    }
    r.resize(header.size(), "—");
    rows.push_back(r);
  }
  doc.table(header, rows);
}

void regimes_section(const ReportData& d, Document& doc) {
  const ReportInput& in = *d.input;
  if (!in.dem_limits) return;
  doc.heading(2, "DEM regimes per run");
  doc.paragraph(
      "The evidence of each run's regime over the tail of its cycles (the rules are in "
      "docs/calibration.md §5): dγ/dN is the least-squares rate, bursts included; the steady "
      "rate, on which the regime is judged, leaves out the bursts (cycles of fast strain that "
      "settle again; their count and added strain in resilient strains). Under each run, why "
      "it got its regime, with the figures, and the post-compaction arctan law where one was "
      "fitted.");
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> reasons;
  for (const DemClassification& c : in.dem_limits->runs) {
    reasons.push_back(c.reason);
    rows.push_back(
        {base_name(c.file), num(c.amplitude), to_string(c.regime), num(c.sliding_fraction, 3),
         num(c.lambda, 3), num(c.rate, 3), num(c.steady_rate, 3), num(c.rate_ratio, 3),
         c.burst_cycles == 0
             ? std::string("0")
             : fmt::format(
                   "{} ({} ε_r)", c.burst_cycles,
                   num(c.resilient_strain > 0 ? c.burst_strain / c.resilient_strain : NAN, 2)),
         num(c.decay, 3), std::to_string(c.cycles)});
  }
  doc.table({"run", "Δσ", "regime", "sliding n_s", "Λ", "dγ/dN", "steady dγ/dN",
             "steady / resilient", "bursts", "decay", "cycles"},
            rows, reasons);
  if (!in.dem_limits->monotone)
    doc.paragraph(fmt::format(
        "Warning: the DEM verdicts do not increase monotonically with Δσ ({}), so the onset "
        "intervals are the first crossings and only indicative.",
        fmt::join(in.dem_limits->inversions, "; ")));
}

void model_limits_section(const ReportData& d, Document& doc) {
  const ReportInput& in = *d.input;
  if (!in.model_limits) return;
  const ModelLimits& m = *in.model_limits;
  doc.heading(2, "The model's limits");
  std::vector<std::vector<std::string>> rows;
  const plasticity::LimitBracket* all[] = {&m.best.elastic,         &m.best.shakedown,
                                           &m.best.ratcheting,      &m.best.collapse,
                                           &m.best.melan_shakedown, &m.best.melan_failure};
  const char* keys[] = {"elastic",  "shakedown",       "ratcheting",
                        "collapse", "melan_shakedown", "melan_failure"};
  for (std::size_t i = 0; i < 6; ++i) {
    const std::array<double, 3>* p = nullptr;
    for (std::size_t k = 0; k < m.names.size() && k < m.percentiles.size(); ++k)
      if (m.names[k] == keys[i]) p = &m.percentiles[k];
    rows.push_back(
        {all[i]->name, all[i]->found() ? num(all[i]->estimate) : to_string(all[i]->location),
         interval_text(all[i]->low, all[i]->high),
         p ? fmt::format("{} … {} (median {})", num((*p)[0]), num((*p)[2]), num((*p)[1])) : "—"});
  }
  doc.table({"transition", "estimate", "bracket", "16–84 %"}, rows);
  doc.paragraph(fmt::format(
      "Bisection of the fitted model's regimes in Δσ along the DEM path: {} amplitudes "
      "classified at the best fit ({} runs, {} unclear, regimes {} with Δσ); the 16–84 % range "
      "is over {} parameter samples drawn from the fit's covariance ({} failed); {:.3g} s.",
      m.best.evaluations, m.best.runs, m.best.unclear,
      m.best.monotone ? "monotone" : "NOT monotone", m.samples, m.failed, m.seconds));
}

}  // namespace

std::vector<std::string> answer_header() {
  return {"onset",
          "DEM: Δσ₅₀, 90 % interval (runs beyond)",
          "model, DEM's rules: Δσ",
          "agreement",
          "model's own limit (16–84 %)",
          "agreement",
          "DEM: verdicts' bracket",
          "samples agreeing (low/high end)"};
}

std::vector<std::vector<std::string>> answer_rows(const ReportData& d) {
  // The verdict's outcome, then where the model's onset falls on the sweep's grid.
  const auto agreement = [](const OnsetComparison& c) {
    if (!c.compared()) return std::string("—");
    return c.grid_text == "—" ? c.text : fmt::format("{} (bracket: {})", c.text, c.grid_text);
  };
  std::vector<std::vector<std::string>> rows;
  for (const OnsetView& o : d.onsets) {
    std::vector<std::string> r = {o.name};
    r.push_back(!o.dem || o.dem->estimate.runs == 0
                    ? "—"
                    : fmt::format("{} ({}/{})", onset_text(o.dem->estimate), o.dem->estimate.beyond,
                                  o.dem->estimate.runs));
    r.push_back(
        std::isnan(o.rule.estimate) || o.rule.name.empty() ? "—"
        : o.rule.found
            ? fmt::format("{}, in {}", num(o.rule.estimate), interval_text(o.rule.low, o.rule.high))
            : interval_text(o.rule.low, o.rule.high) + " (beyond the curve's range)");
    r.push_back(agreement(o.by_rules));
    if (o.model) {
      std::string m = o.model->found() ? num(o.model->estimate)
                                       : fmt::format("{} ({})", to_string(o.model->location),
                                                     num(o.model->estimate));
      if (o.percentiles)
        m += fmt::format(" ({} … {})", num((*o.percentiles)[0]), num((*o.percentiles)[2]));
      r.push_back(m);
    } else {
      r.push_back("—");
    }
    r.push_back(agreement(o.own) +
                (o.percentiles && o.range_overlaps ? "; 16–84 % range overlaps" : ""));
    if (o.dem) {
      r.push_back(interval_text(o.dem->low, o.dem->high) +
                  (o.dem->found ? "" : " (open: the sweep does not bracket it)") +
                  (o.dem->monotone ? "" : " (non-monotone)"));
      r.push_back(confidence_text(o.dem->confidence_low, o.dem->samples_low) + " / " +
                  confidence_text(o.dem->confidence_high, o.dem->samples_high));
    } else {
      r.insert(r.end(), {"—", "—"});
    }
    rows.push_back(r);
  }
  return rows;
}

Document report_document(const ReportData& d, const ReportFigures& figures) {
  const ReportInput& in = *d.input;
  Document doc;
  doc.heading(1, in.title);
  doc.paragraph(d.status == "interrupted"
                    ? "INTERRUPTED: the results below are the best found before the run was "
                      "stopped (Ctrl-C); steps after the interruption were skipped."
                    : (d.status == "failed" ? "Status: FAILED: the fit failed (" + in.fit->message +
                                                  "); the numbers below are from its best point."
                                            : std::string("Status: complete.")));
  answer_section(d, figures, doc);
  if (!in.command.empty()) doc.code(in.command);
  for (const std::string& n : in.notes) doc.paragraph(n);
  dem_runs_section(d, doc);
  if (in.fit) fit_section(d, doc);
  misfit_section(d, doc);
  regimes_section(d, doc);
  model_limits_section(d, doc);
  if (!in.algorithms.empty()) {
    doc.heading(2, "Algorithms");
    std::vector<std::vector<std::string>> rows;
    for (const AlgorithmComparison& a : in.algorithms)
      rows.push_back({a.global_algorithm, a.local_algorithm, num(a.misfit),
                      std::to_string(a.evaluations), fmt::format("{:.3g}", a.seconds),
                      to_string(a.status)});
    doc.table({"global", "local", "misfit", "evaluations", "seconds", "status"}, rows);
  }
  doc.heading(2, "Plots");
  if (figures.progress) doc.figure(figures.progress->image, figures.progress->caption);
  if (figures.algorithms) doc.figure(figures.algorithms->image, figures.algorithms->caption);
  for (const AmplitudeFigures& a : figures.amplitudes) {
    doc.heading(3, a.heading);
    for (const ReportFigure& f : a.figures) doc.figure(f.image, f.caption);
  }
  if (!in.timings.empty()) {
    doc.heading(2, "Time spent");
    std::vector<std::vector<std::string>> rows;
    double total = 0.0;
    for (const auto& [phase, seconds] : in.timings) {
      rows.push_back({phase, fmt::format("{:.3g}", seconds)});
      total += seconds;
    }
    rows.push_back({"report plots", fmt::format("{:.3g}", figures.seconds)});
    total += figures.seconds;
    rows.push_back({"total", fmt::format("{:.3g}", total)});
    doc.table({"phase", "wall time [s]"}, rows);
  }
  doc.heading(2, in.fit ? "The fitted model" : "The model");
  doc.paragraph("Also written as model.toml beside this report (shakedown model run model.toml).");
  doc.code(plasticity::to_toml(in.model));
  return doc;
}

}  // namespace shakedown::calibration
