#include "calibration/sweep_report.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "calibration/report_data.hpp"
#include "calibration/report_document.hpp"
#include "calibration/sweep_report_data.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"

namespace shakedown::calibration {

namespace fs = std::filesystem;

namespace {

std::string num(double x, int digits = 4) {
  return report_number(x, digits);
}

/// The run's file as the sweep folder names it: the sample's folder tells ensemble runs
/// apart.
std::string run_name(const std::string& file) {
  const fs::path p(file);
  const std::string parent = p.parent_path().filename().string();
  return parent.starts_with("seed_") ? parent + "/" + p.filename().string() : p.filename().string();
}

/// Colour `i` of `n` from a sequential palette (the dark part of matplotlib's "plasma"):
/// low amplitudes dark blue-violet, high ones orange, every step readable on white.
std::string sequential_color(std::size_t i, std::size_t n) {
  static constexpr int kStops[][3] = {{13, 8, 135},   {92, 1, 166},   {156, 23, 158},
                                      {204, 71, 120}, {237, 121, 83}, {248, 149, 64}};
  constexpr std::size_t kLast = std::size(kStops) - 1;
  const double t = n > 1 ? static_cast<double>(i) / static_cast<double>(n - 1) : 0.5;
  const double at = t * kLast;
  const std::size_t k = std::min(kLast - 1, static_cast<std::size_t>(at));
  const double f = at - static_cast<double>(k);
  int rgb[3];
  for (int c = 0; c < 3; ++c)
    rgb[c] = static_cast<int>(std::lround(kStops[k][c] + f * (kStops[k + 1][c] - kStops[k][c])));
  return fmt::format("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2]);
}

/// Sentences run together: "a; b; c".
std::string joined(const std::vector<std::string>& items) {
  return fmt::format("{}", fmt::join(items, "; "));
}

}  // namespace

std::vector<const SweepFigure*> SweepFigures::all() const {
  std::vector<const SweepFigure*> out;
  for (const auto* f : {&onsets, &gamma, &rate, &lambda, &sliding, &arctan})
    if (*f) out.push_back(&**f);
  return out;
}

std::string onset_phrase(const OnsetEstimate& e) {
  switch (e.placement) {
    case OnsetPlacement::estimated:
      return "Δσ₅₀ = " + onset_text(e);
    case OnsetPlacement::above:
    case OnsetPlacement::below:
    case OnsetPlacement::between:
      return "Δσ₅₀ " + onset_text(e);
    case OnsetPlacement::unplaced:
      break;
  }
  return "not placed by the runs";
}

std::string regime_color(DemRegime regime) {
  switch (regime) {
    case DemRegime::viscous_shakedown:
      return "#3f6fb5";
    case DemRegime::plastic_shakedown:
      return "#2e8b3e";
    case DemRegime::ratcheting:
      return "#d08a00";
    case DemRegime::incremental_collapse:
      break;
  }
  return "#c62828";
}

std::string onset_band_color(Onset onset) {
  // The fit report's regime map shades its intervals in these too (report_plots.cpp).
  switch (onset) {
    case Onset::plastic_shakedown:
      return "#66bb66";
    case Onset::ratcheting:
      return "#ddaa33";
    case Onset::incremental_collapse:
      break;
  }
  return "#dd5555";
}

std::string onset_line_color(Onset onset) {
  return regime_color(first_regime(onset));
}

SweepReportData sweep_report_data(const SweepReportInput& in) {
  require(!in.runs.empty(), fmt::format("{}: no finished DEM run to report on",
                                        in.folder.empty() ? "sweep" : in.folder));
  SweepReportData d;
  d.input = &in;
  d.limits = dem_limits(in.runs);
  d.lambda = lambda_power_law(d.limits);
  d.ensemble = d.limits.samples_max > 1;
  const DemRun& first = in.runs.front();
  d.stress_unit = first.stress_unit;
  d.time_unit = first.time_unit;
  d.p0 = first.p0;
  d.period = first.period;

  for (const AmplitudeVerdict& v : d.limits.amplitudes) d.amplitudes.push_back(v.amplitude);
  // Runs left out of the limits (stopped early) have amplitudes of their own.
  for (const DemRun& r : in.runs)
    if (std::none_of(d.amplitudes.begin(), d.amplitudes.end(),
                     [&](double a) { return run_file::same_loading_value(a, r.amplitude); }))
      d.amplitudes.push_back(r.amplitude);
  std::sort(d.amplitudes.begin(), d.amplitudes.end());
  for (std::size_t i = 0; i < d.amplitudes.size(); ++i)
    d.colors.push_back(sequential_color(i, d.amplitudes.size()));
  std::set<std::int64_t> seeds;
  for (const DemRun& r : in.runs) seeds.insert(r.sample_seed);
  d.seeds.assign(seeds.begin(), seeds.end());

  std::map<std::string, const DemClassification*> by_file;
  for (const DemClassification& c : d.limits.runs) by_file[c.file] = &c;
  d.cycles_min = first.cycles;
  for (const DemRun& r : in.runs) {
    SweepRunView v;
    v.run = &r;
    const auto c = by_file.find(r.file);
    v.classification = c == by_file.end() ? nullptr : c->second;
    v.amplitude = static_cast<std::size_t>(
        std::find_if(d.amplitudes.begin(), d.amplitudes.end(),
                     [&](double a) { return run_file::same_loading_value(a, r.amplitude); }) -
        d.amplitudes.begin());
    v.sample = static_cast<std::size_t>(std::find(d.seeds.begin(), d.seeds.end(), r.sample_seed) -
                                        d.seeds.begin());
    v.name = run_name(r.file);
    d.cycles_min = std::min(d.cycles_min, r.cycles);
    d.cycles_max = std::max(d.cycles_max, r.cycles);
    d.runs.push_back(v);
  }
  std::stable_sort(d.runs.begin(), d.runs.end(), [](const SweepRunView& a, const SweepRunView& b) {
    return a.amplitude != b.amplitude ? a.amplitude < b.amplitude : a.sample < b.sample;
  });
  for (const DemRun& r : in.runs)
    if (r.quasi_static_judged && !r.quasi_static && !r.collapsed)
      d.rate_dependent.push_back(run_name(r.file));

  const std::size_t samples = d.seeds.size();
  const std::string cycles = d.cycles_min == d.cycles_max
                                 ? fmt::format("{} cycles each", d.cycles_max)
                                 : fmt::format("{} to {} cycles", d.cycles_min, d.cycles_max);
  // Runs that do not name their sample (files written before /meta sample_seed) are told
  // apart only by count.
  const bool named = std::none_of(d.seeds.begin(), d.seeds.end(), [](auto s) { return s < 0; });
  const std::string sample_text =
      !d.ensemble ? fmt::format("one sample at {} amplitudes", d.amplitudes.size())
      : named     ? fmt::format("{} samples (seeds {}) × {} amplitudes", samples,
                                fmt::join(d.seeds, ", "), d.amplitudes.size())
                  : fmt::format("up to {} samples × {} amplitudes", d.limits.samples_max,
                                d.amplitudes.size());
  d.question = fmt::format(
      "Under repeated loading — σ_1 = P0 = {} {} held, σ_2 = P0 [1 + Δσ (1 − cos 2πt/t0)/2] with "
      "period t0 = {} {} — at which load amplitude Δσ does the sample stop shaking down? "
      "Answered from the {} finished runs in {}: {} (Δσ = {} … {}), {}.",
      num(d.p0), d.stress_unit, num(d.period), d.time_unit, in.runs.size(),
      in.folder.empty() ? std::string("the sweep") : in.folder, sample_text,
      num(d.amplitudes.front()), num(d.amplitudes.back()), cycles);
  const auto estimate_of = [&](Onset onset) -> const OnsetEstimate& {
    for (const AmplitudeInterval& iv : d.limits.limits)
      if (iv.onset == onset) return iv.estimate;
    throw Error("sweep report: dem_limits gave no onset of " + to_string(onset));
  };
  d.answer = fmt::format(
      "Shakedown limit (the onset of ratcheting): {}. Contacts slide (the onset of plastic "
      "shakedown): {}. Incremental collapse: {}.",
      onset_phrase(estimate_of(Onset::ratcheting)),
      onset_phrase(estimate_of(Onset::plastic_shakedown)),
      onset_phrase(estimate_of(Onset::incremental_collapse)));

  d.notes = in.notes;
  for (const std::string& e : d.limits.excluded) d.notes.push_back(e + ".");
  if (!d.limits.monotone)
    d.notes.push_back(fmt::format(
        "The verdicts do not rise with Δσ: {}. The brackets are the first crossings; the "
        "estimates read each sample at its own first crossing.",
        joined(d.limits.inversions)));
  return d;
}

namespace {

/// The samples at an end of a bracket that lie on its side of the onset, "2/3".
std::string agreeing_text(double confidence, int samples) {
  if (samples <= 0 || std::isnan(confidence)) return "—";
  return fmt::format("{}/{}", std::lround(confidence * samples), samples);
}

void answer_section(const SweepReportData& d, const SweepFigures& figures, Document& doc) {
  doc.heading(2, "The answer");
  doc.paragraph(d.question);
  doc.paragraph(d.answer, /*emphasis=*/true);
  std::vector<std::vector<std::string>> rows;
  for (const AmplitudeInterval& iv : d.limits.limits) {
    const OnsetEstimate& e = iv.estimate;
    rows.push_back({iv.name, e.runs > 0 ? onset_text(e) : "—", to_string(e.placement),
                    interval_text(iv.low, iv.high),
                    fmt::format("{} / {}", agreeing_text(iv.confidence_low, iv.samples_low),
                                agreeing_text(iv.confidence_high, iv.samples_high)),
                    fmt::format("{}/{}", e.beyond, e.runs), std::to_string(e.samples),
                    num(e.spread, 3)});
  }
  doc.table({"onset of", "Δσ₅₀ (90 % interval) or bound", "placed", "bracket between verdicts",
             "samples agreeing (low / high end)", "runs beyond", "samples", "spread of ln onset"},
            rows);
  if (figures.onsets) doc.figure(figures.onsets->image, figures.onsets->caption);
  std::vector<std::vector<std::string>> said;
  for (const AmplitudeInterval& iv : d.limits.limits)
    if (!iv.estimate.note.empty()) said.push_back({iv.name, iv.estimate.note});
  if (!said.empty()) doc.text_table({"onset of", "what the runs say"}, said);
  const OnsetEstimate& any = d.limits.limits.front().estimate;
  doc.paragraph(fmt::format(
      "How the onsets are read: each sample's runs, in ascending Δσ, bracket its own onset (the "
      "smallest Δσ at which its regime reaches the onset's, and the largest below it); ln(onset) "
      "is fitted as a normal over the samples to these intervals by maximum likelihood, so Δσ₅₀ "
      "is the median onset and the spread of ln onset its standard deviation between samples "
      "(1/β). The {:g} % interval is by profile likelihood (the χ²₁ quantile {:.4f} calibrated "
      "to the number of samples), within the sampled range; an onset the runs cannot place is "
      "a bound (docs/calibration.md §5). The bracket is between the majority verdicts of "
      "neighbouring amplitudes, with how many samples at each end lie on its side.",
      100.0 * any.level, any.chi2_quantile));
  for (const std::string& n : d.notes) doc.paragraph(n);
  if (!d.rate_dependent.empty())
    doc.paragraph(fmt::format(
        "Rate-dependent loops: {} of {} runs fail the quasi-static criterion (docs/dem.md "
        "\"Quasi-static loops\"; the figures are in report.json), so their regimes may change "
        "with a longer loading period: {}.",
        d.rate_dependent.size(), d.input->runs.size(), fmt::join(d.rate_dependent, ", ")));
}

void conventions_section(const SweepReportData& d, Document& doc) {
  doc.heading(2, "Units and signs");
  doc.paragraph(fmt::format(
      "Compression positive. Strains from the wall lengths at the prepared state under P0 "
      "(L_x0, L_y0): ε_1 = (L_x0 − L_x)/L_x0, ε_2 = (L_y0 − L_y)/L_y0, the shear strain γ = ε_2 − "
      "ε_1 and q = (σ_2 − σ_1)/2; γ_N is the permanent γ at the end of cycle N (σ_2 back at P0) "
      "and Δγ/ΔN = γ_N − γ_(N−1). Δσ is relative to P0, so σ_2 cycles between P0 and P0 (1 + "
      "Δσ). Λ_N is cycle N's dissipation ∮ q dγ over its loading work (q dγ on the rising half), "
      "Λ_F its mean over the run's tail (the last third of the cycles); n_s is the largest "
      "fraction of sliding contacts within a cycle. Strains, Δσ, Λ and n_s are dimensionless "
      "[1]; stresses in {}, times in {}.",
      d.stress_unit, d.time_unit));
}

void amplitude_section(const SweepReportData& d, Document& doc) {
  doc.heading(2, "Verdict per amplitude");
  std::vector<std::vector<std::string>> rows;
  for (const AmplitudeVerdict& v : d.limits.amplitudes) {
    double lambda_sum = 0.0;
    int lambda_n = 0;
    for (const DemClassification& c : d.limits.runs)
      if (run_file::same_loading_value(c.amplitude, v.amplitude) && std::isfinite(c.lambda))
        lambda_sum += c.lambda, ++lambda_n;
    rows.push_back({num(v.amplitude), std::to_string(v.samples), to_string(v.regime),
                    fmt::format("{}/{}", v.agreeing, v.samples),
                    fmt::format("{}/{}/{}/{}", v.counts[0], v.counts[1], v.counts[2], v.counts[3]),
                    v.samples > 1 ? fmt::format("{} ± {}", num(v.rate_mean, 3), num(v.rate_std, 2))
                                  : num(v.rate_mean, 3),
                    lambda_n > 0 ? num(lambda_sum / lambda_n, 3) : "—"});
  }
  doc.table({"Δσ", "samples", "verdict (majority)", "agreeing",
             "viscous/plastic/ratcheting/collapse", "tail dγ/dN [1 per cycle]", "mean Λ_F"},
            rows);
  // Each sample's own onsets: how far apart the samples are, before any fit.
  std::map<std::int64_t, std::vector<std::string>> per_seed;
  bool any = false;
  for (const AmplitudeInterval& iv : d.limits.limits)
    for (const SampleInterval& s : iv.per_sample) {
      auto& row = per_seed[s.seed];
      row.resize(d.limits.limits.size(), "—");
      row[static_cast<std::size_t>(&iv - d.limits.limits.data())] = interval_text(s.low, s.high);
      any = true;
    }
  if (!any) return;
  doc.heading(3, "Each sample's own onsets");
  std::vector<std::vector<std::string>> sample_rows;
  for (const auto& [seed, cells] : per_seed) {
    std::vector<std::string> row = {std::to_string(seed)};
    row.insert(row.end(), cells.begin(), cells.end());
    sample_rows.push_back(row);
  }
  std::vector<std::string> header = {"seed"};
  for (const AmplitudeInterval& iv : d.limits.limits) header.push_back("onset of " + iv.name);
  doc.table(header, sample_rows);
}

void figure_section(const std::optional<SweepFigure>& figure, const std::string& heading,
                    const std::string& missing, Document& doc) {
  doc.heading(2, heading);
  if (figure)
    doc.figure(figure->image, figure->caption);
  else
    doc.paragraph(missing);
}

void lambda_paragraph(const SweepReportData& d, Document& doc) {
  const LambdaPowerLaw& l = d.lambda;
  std::string text;
  if (l.fit.fitted)
    text = fmt::format(
        "Above the onset of plastic shakedown (Δσ ≥ {}: contacts slide, the dissipation is "
        "frictional) Λ_F = C Δσ^α with α = {}{} and C = {}, fitted by least squares in log–log "
        "over Δσ = {} … {} ({} runs; RMS residual of ln Λ_F {}).",
        num(l.limit), num(l.fit.exponent, 3),
        std::isfinite(l.fit.std_error) ? " ± " + num(l.fit.std_error, 2) + " (standard error)"
                                       : std::string(" (two points: no standard error)"),
        num(l.fit.prefactor, 3), num(l.fit.x_min), num(l.fit.x_max), l.fit.points,
        num(l.fit.rms_ln, 2));
  else
    text = "No power law of Λ_F: " + l.fit.note + ".";
  if (l.viscous_runs > 0)
    text += fmt::format(
        " Below it, where nothing slides and the dissipation is viscous, Λ_F does not depend "
        "on Δσ: {} on average over {} viscous-shakedown run(s).",
        num(l.viscous_lambda, 3), l.viscous_runs);
  doc.paragraph(text);
}

void arctan_section(const SweepReportData& d, const SweepFigures& figures, Document& doc) {
  figure_section(figures.arctan, "Post-compaction: the arctan law",
                 "No run has an arctan fit to draw (the reasons are in the table).", doc);
  doc.paragraph(
      "During post-compaction the permanent strain follows γ_N = a arctan(b N + c) + d "
      "(calibration/arctan_law.hpp), fitted to plastic-shakedown and ratcheting runs over the "
      "cycles before the steady rate takes over (docs/calibration.md §5); rms/range is the RMS "
      "residual over the strain the window covers. The figure shows the fits with rms/range at "
      "most " +
      num(kArctanShownRms) + ": a larger residual is not the law.");
  std::vector<std::vector<std::string>> rows;
  for (const SweepRunView& v : d.runs) {
    if (v.classification == nullptr) continue;
    const ArctanFit& a = v.classification->arctan;
    if (a.fitted)
      rows.push_back(
          {v.name, num(v.run->amplitude), fmt::format("{} … {}", a.first, a.last), num(a.a, 4),
           num(a.b, 4), num(a.c, 4), num(a.d, 4), num(a.rms_relative, 2),
           a.rms_relative <= kArctanShownRms ? "" : "fitted, but not the law: not drawn"});
    else
      rows.push_back(
          {v.name, num(v.run->amplitude), "—", "", "", "", "", "",
           a.note.empty() ? to_string(v.classification->regime) + ": not fitted" : a.note});
  }
  doc.text_table({"run", "Δσ", "cycles", "a", "b", "c", "d", "rms/range", "why no fit"}, rows);
}

void runs_section(const SweepReportData& d, Document& doc) {
  doc.heading(2, "Every run");
  std::vector<std::vector<std::string>> rows, reasons;
  for (const SweepRunView& v : d.runs) {
    const DemRun& r = *v.run;
    const DemClassification* c = v.classification;
    const std::string seed = r.sample_seed >= 0 ? std::to_string(r.sample_seed) : "—";
    if (c == nullptr) {
      rows.push_back({v.name, seed, num(r.amplitude), std::to_string(r.cycles), "left out", "", "",
                      "", "", "", ""});
      reasons.push_back({v.name, r.status});
      continue;
    }
    rows.push_back(
        {v.name, seed, num(r.amplitude), std::to_string(r.cycles), to_string(c->regime),
         num(c->steady_rate, 3), num(c->rate_ratio, 3),
         c->burst_cycles > 0 ? fmt::format("{} ({})", c->burst_cycles, num(c->burst_strain, 2))
                             : "0",
         num(c->sliding_fraction, 3), num(c->lambda, 3),
         r.collapsed ? "flow" : (!r.quasi_static_judged ? "—" : (r.quasi_static ? "yes" : "no"))});
    reasons.push_back({v.name, c->reason});
  }
  doc.table({"run", "seed", "Δσ", "cycles", "regime", "steady dγ/dN [1 per cycle]", "|rate| / ε_r",
             "burst cycles (strain)", "tail n_s", "Λ_F", "quasi-static"},
            rows);
  doc.paragraph(
      "The regime of a run is judged on its tail, the last third of its cycles "
      "(docs/calibration.md §5): n_s and Λ_F are tail means, the steady rate is the "
      "least-squares slope of γ_N with settled bursts taken out, ε_r the tail's mean resilient "
      "strain; a collapsed run ends in flow and is not judged quasi-static.");
  doc.heading(3, "Why each run is in its regime");
  doc.text_table({"run", "the classification's evidence"}, reasons);
}

void files_section(const SweepReportData& d, Document& doc) {
  doc.heading(2, "Files");
  const SweepReportInput& in = *d.input;
  std::string text = fmt::format("{} run files read from {}", in.runs.size(),
                                 in.folder.empty() ? std::string("the sweep") : in.folder);
  if (!in.command.empty()) text += fmt::format("; the report was made by: {}", in.command);
  doc.paragraph(text + ".");
  std::vector<std::vector<std::string>> rows;
  for (const SweepRunView& v : d.runs)
    rows.push_back({v.name, std::to_string(v.run->cycles), v.run->status});
  doc.text_table({"file", "cycles", "status"}, rows);
}

Document sweep_document(const SweepReportData& d, const SweepFigures& figures) {
  Document doc;
  doc.heading(1, d.input->title);
  answer_section(d, figures, doc);
  conventions_section(d, doc);
  amplitude_section(d, doc);
  figure_section(figures.gamma, "Permanent strain", "No γ_N to draw.", doc);
  figure_section(figures.rate, "Strain rate against strain",
                 "No cycle with a positive strain and rate to draw on log axes.", doc);
  figure_section(figures.lambda, "Dissipation: Λ against Δσ", "No finite Λ_N to draw.", doc);
  lambda_paragraph(d, doc);
  figure_section(figures.sliding, "Sliding contacts", "No run has a sliding contact to draw.", doc);
  arctan_section(d, figures, doc);
  runs_section(d, doc);
  files_section(d, doc);
  return doc;
}

}  // namespace

std::string sweep_report_json(const SweepReportInput& input) {
  return render_sweep_json(sweep_report_data(input), nullptr);
}

SweepReportFiles write_sweep_report(const std::string& directory, const SweepReportInput& in) {
  const SweepReportData data = sweep_report_data(in);  // bad input fails before any file
  const fs::path dir(directory);
  std::error_code ec;
  fs::create_directories(dir, ec);
  require(!ec && fs::is_directory(dir),
          fmt::format("cannot create the report folder {}: {}", directory, ec.message()));
  SweepReportFiles files;
  files.answer = data.answer;
  const SweepFigures figures = draw_sweep_figures(data, dir, files);
  const Document doc = sweep_document(data, figures);
  const auto write = [&](const std::string& name, const std::string& text) {
    return write_report_file(dir, name, text);
  };
  files.markdown = write("report.md", to_markdown(doc));
  files.html = write("report.html", to_html(doc, in.title, dir));
  files.json = write("report.json", render_sweep_json(data, &figures));
  return files;
}

}  // namespace shakedown::calibration
