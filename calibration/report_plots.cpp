#include "calibration/report_plots.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include "calibration/sweep_report_data.hpp"
#include "common/plot.hpp"

namespace shakedown::calibration {

namespace {

namespace fs = std::filesystem;

std::string num(double x, int digits = 4) {
  return report_number(x, digits);
}

struct Plotter {
  fs::path dir;
  ReportFiles* files;
  /// Renders; returns the figure if the SVG exists.
  std::optional<ReportFigure> draw(const plot::Figure& f, const std::string& name,
                                   std::string caption) {
    std::string why;
    const std::string path = (dir / name).string();
    if (!plot::render(f, path, &why)) {
      files->warnings.push_back(fmt::format("no plot {}: {}", name, why));
      return std::nullopt;
    }
    files->plots.push_back(path);
    return ReportFigure{name, std::move(caption)};
  }
};

std::vector<double> column_or_empty(const Table& t, const std::string& name) {
  return t.has_column(name) ? t.values(name) : std::vector<double>{};
}

/// Rows of cycle k (1-based) of a history with column t: t in [(k−1) T, k T].
void cycle_rows(const Table& history, double period, int k, std::vector<double>& x,
                std::vector<double>& y) {
  x.clear();
  y.clear();
  if (!history.has_column("t") || !history.has_column("q") || !history.has_column("gamma")) return;
  const auto& t = history.values("t");
  const auto& q = history.values("q");
  const auto& g = history.values("gamma");
  const double eps = 1e-9 * period;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] >= (k - 1) * period - eps && t[i] <= k * period + eps) {
      x.push_back(g[i]);
      y.push_back(q[i]);
    }
}

std::vector<int> loop_cycles(int cycles, int wanted) {
  std::set<int> chosen;
  for (int k = 1; k <= std::min(cycles, std::max(1, wanted - 1)); ++k) chosen.insert(k);
  if (cycles >= 1) chosen.insert(cycles);
  return {chosen.begin(), chosen.end()};
}

/// The DEM's onset estimates (Δσ₅₀ and its 90 % interval, or a bound) in lanes at the top of
/// the regime map, one per onset in severity order from the bottom, above the data: the y
/// range is widened so that the data [ymin, ymax] keep the lower three quarters of the plot.
/// The model's onset the verdict compares (`model`, by onset in severity order; NaN: none)
/// crosses its lane as a dashed line, so that whether it lies inside the DEM's interval or
/// bound shows where the two meet.
void add_onset_lanes(const DemLimits& limits, const std::array<double, 3>& model, double ymin,
                     double ymax, plot::Figure& f) {
  constexpr double kData = 0.74, kLane = 0.055, kGap = 0.015, kFirst = 0.78;
  const double decades = std::max(std::log10(ymax / ymin), 1.0);
  f.y_min = ymin / std::pow(10.0, 0.04 * decades);
  f.y_max = f.y_min * std::pow(10.0, 1.04 * decades / kData);
  // The x range is fixed from what the figure holds (and the bounds' ends), so that a bound's
  // arrow ends inside the frame.
  double amin = std::numeric_limits<double>::infinity(), amax = 0.0;
  const auto extend = [&](double x) {
    if (std::isfinite(x) && x > 0) amin = std::min(amin, x), amax = std::max(amax, x);
  };
  for (const plot::Series& s : f.series)
    for (double x : s.x) extend(x);
  for (const plot::ErrorBars& s : f.error_bars)
    for (double x : s.x) extend(x);
  for (const AmplitudeInterval& iv : limits.limits) {
    extend(iv.estimate.low);
    extend(iv.estimate.high);
  }
  for (double x : model) extend(x);
  if (!(amax > 0)) return;
  const double pad = std::max(std::pow(amax / amin, 0.06), 1.6);
  f.x_min = amin / pad;
  f.x_max = amax * pad;
  // An arrow a quarter of the axis long (in decades), inside the frame.
  const double reach = std::pow(f.x_max / f.x_min, 0.25);
  for (std::size_t k = 0; k < limits.limits.size() && k < 3; ++k) {
    const AmplitudeInterval& iv = limits.limits[k];
    const OnsetEstimate& e = iv.estimate;
    if (e.runs == 0) continue;
    const double bottom = kFirst + k * (kLane + kGap), top = bottom + kLane,
                 middle = bottom + kLane / 2;
    const std::string label = fmt::format("DEM Δσ₅₀ of {}: {}", iv.name, onset_text(e, 3));
    switch (e.placement) {
      case OnsetPlacement::estimated:
        f.bands.push_back({e.low, e.high, label + " (line: Δσ₅₀)", onset_band_color(kOnsets[k]),
                           bottom, top, 0.55});
        f.arrows.push_back(
            {e.median, e.median, bottom, top, onset_line_color(kOnsets[k]), false, 3.0});
        break;
      case OnsetPlacement::between:
        f.bands.push_back({e.low, e.high, label + " (no slope to fit)",
                           onset_band_color(kOnsets[k]), bottom, top, 0.3});
        break;
      case OnsetPlacement::above:
        f.bands.push_back({e.low, std::numeric_limits<double>::infinity(),
                           label + " (a lower bound)", onset_band_color(kOnsets[k]), bottom, top,
                           0.25});
        f.arrows.push_back({e.low, e.low, bottom, top, onset_line_color(kOnsets[k]), false, 2.5});
        f.arrows.push_back({e.low, std::min(e.low * reach, f.x_max), middle, middle,
                            onset_line_color(kOnsets[k]), true, 2.5});
        break;
      case OnsetPlacement::below:
        f.bands.push_back({0.0, e.high, label + " (an upper bound)", onset_band_color(kOnsets[k]),
                           bottom, top, 0.25});
        f.arrows.push_back({e.high, e.high, bottom, top, onset_line_color(kOnsets[k]), false, 2.5});
        f.arrows.push_back({e.high, std::max(e.high / reach, f.x_min), middle, middle,
                            onset_line_color(kOnsets[k]), true, 2.5});
        break;
      case OnsetPlacement::unplaced:
        break;
    }
    // Over the lane's edges a little, so that it shows on the DEM's Δσ₅₀ line too.
    if (std::isfinite(model[k]))
      f.arrows.push_back({model[k], model[k], bottom - 0.008, top + 0.008,
                          onset_line_color(kOnsets[k]), false, 2.0, true});
  }
}

constexpr const char* kLanesCaption =
    "In the lanes at the top, the DEM's onset estimates over every run: Δσ₅₀ a line in its 90 % "
    "interval (shaded), a bound a half-band with an arrow pointing away from it, \"between\" "
    "(the runs separate) a lighter band; the model's onset crosses its lane dashed, so it agrees "
    "where the dashed line falls inside the interval. Rates of 0 are not drawn on the log axis.";

std::optional<ReportFigure> regime_map(const ReportData& d, Plotter& plotter) {
  const ReportInput& in = *d.input;
  const std::size_t points =
      (in.dem_limits ? in.dem_limits->amplitudes.size() : 0) + in.model_rates.size();
  if (points < 2) return std::nullopt;  // a single point has no range to draw
  plot::Figure f;
  f.title = "Regime map: ratcheting rate against the load amplitude";
  f.x_label = "load amplitude Δσ [1]";
  f.y_label = "|dγ/dN| over the last third of the cycles [1 per cycle]";
  f.log_x = f.log_y = true;
  f.width = 860;
  f.height = 700;
  double ymin = std::numeric_limits<double>::infinity(), ymax = 0.0;
  auto extend = [&](double y) {
    if (std::isfinite(y) && y > 0) ymin = std::min(ymin, y), ymax = std::max(ymax, y);
  };
  if (in.dem_limits) {
    const DemLimits& l = *in.dem_limits;
    for (DemRegime regime : {DemRegime::viscous_shakedown, DemRegime::plastic_shakedown,
                             DemRegime::ratcheting, DemRegime::incremental_collapse}) {
      plot::ErrorBars s;
      s.label = (d.ensemble ? "DEM ensemble: " : "DEM: ") + to_string(regime);
      // A regime keeps its colour whichever others the map holds (the sweep report's too).
      s.color = regime_color(regime);
      for (const AmplitudeVerdict& v : l.amplitudes) {
        if (v.regime != regime) continue;
        // The bar spans the samples' |rate|; the point is the mean of |rate|.
        double lo = std::numeric_limits<double>::infinity(), hi = 0.0, sum = 0.0;
        int n = 0;
        for (const DemClassification& c : l.runs)
          if (c.amplitude == v.amplitude) {
            lo = std::min(lo, std::abs(c.rate));
            hi = std::max(hi, std::abs(c.rate));
            sum += std::abs(c.rate);
            ++n;
          }
        if (n == 0) continue;
        s.x.push_back(v.amplitude);
        s.y.push_back(sum / n);
        s.y_low.push_back(lo);
        s.y_high.push_back(hi);
        extend(lo);
        extend(hi);
      }
      if (!s.x.empty()) f.error_bars.push_back(s);
    }
    for (std::size_t k = 0; k < l.limits.size() && k < 3; ++k) {
      const AmplitudeInterval& iv = l.limits[k];
      if (!(iv.low > 0.0)) continue;  // an onset below the sweep has no finite interval
      f.bands.push_back({iv.low, iv.high,
                         fmt::format("DEM verdicts' bracket of {}: Δσ in {}", iv.name,
                                     interval_text(iv.low, iv.high)),
                         onset_band_color(kOnsets[k])});
    }
  }
  if (!in.model_rates.empty()) {
    plot::Series s;
    s.label = "model (fitted), same path";
    s.style = "lines";
    for (const RatePoint& p : in.model_rates) {
      s.x.push_back(p.amplitude);
      s.y.push_back(std::abs(p.rate));
      extend(std::abs(p.rate));
    }
    f.series.push_back(s);
  }
  // The onsets the verdict compares: by the DEM's rules (the rate curve's bracket, drawn at
  // its geometric middle), else the model's own search; a model's bound (beyond its range)
  // is not drawn.
  std::array<double, 3> model_onsets;
  model_onsets.fill(std::numeric_limits<double>::quiet_NaN());
  if (ymax > 0)
    for (const OnsetView& o : d.onsets) {
      const OnsetComparison& c = d.verdict_by_rules ? o.by_rules : o.own;
      const auto k = static_cast<std::size_t>(o.onset) - 1;  // its lane and colour
      if (!c.compared() || k >= 3) continue;
      const bool bracket = d.verdict_by_rules && o.rule.found;
      if (!bracket && c.low != c.high) continue;
      const double at = bracket ? o.rule.estimate : c.low;
      model_onsets[k] = at;
      plot::Series s;
      s.label = bracket ? fmt::format("model onset of {} (DEM's rules): Δσ in {}", o.name,
                                      interval_text(c.low, c.high))
                        : fmt::format("model onset of {}: Δσ = {}", o.name, num(c.low, 3));
      s.style = "lines";
      s.dashed = true;
      s.color = onset_line_color(kOnsets[k]);
      s.x = {at, at};
      s.y = {ymin, ymax};
      f.series.push_back(s);
    }
  if (ymax > 0 && in.dem_limits) add_onset_lanes(*in.dem_limits, model_onsets, ymin, ymax, f);
  return plotter.draw(
      f, "regime_map.svg",
      d.ensemble
          ? "The answer in one figure: the DEM ensemble's ratcheting rate per amplitude (point: "
            "mean over the samples, bar: smallest to largest sample; colour: the majority "
            "regime), the fitted model along the same path (line) with its onsets (dashed), and "
            "the brackets of the DEM's verdicts (shaded over the whole height). " +
                std::string(kLanesCaption)
          : "The answer in one figure: the DEM's ratcheting rate per amplitude (colour: regime), "
            "the fitted model along the same path (line) with its onsets (dashed), and the "
            "brackets of the DEM's verdicts (shaded over the whole height). " +
                std::string(kLanesCaption));
}

AmplitudeFigures amplitude_figures(const ReportData& d, double amplitude, Plotter& plotter) {
  const ReportInput& in = *d.input;
  std::vector<const RunView*> runs;
  for (const RunView& v : d.runs)
    if (v.run->amplitude == amplitude) runs.push_back(&v);
  const RunView& first = *runs.front();
  const RunComparison* c = nullptr;
  for (const RunView* v : runs)
    if (c == nullptr && v->comparison != nullptr) c = v->comparison;
  const std::string tag = fmt::format("amp_{:g}", amplitude);
  AmplitudeFigures out;
  out.amplitude = amplitude;
  std::string regime;
  if (in.dem_limits)
    for (const AmplitudeVerdict& v : in.dem_limits->amplitudes)
      if (v.amplitude == amplitude)
        regime = d.ensemble ? fmt::format(", DEM: {} ({} of {} samples)", to_string(v.regime),
                                          v.agreeing, v.samples)
                            : ", DEM: " + to_string(v.regime);
  out.heading = fmt::format("Δσ = {} ({}{})", num(amplitude), first.role, regime);
  {
    plot::Figure f;
    f.title = fmt::format("Stress-strain loops, {}", first.label);
    f.x_label = "shear strain γ [1]";
    f.y_label = fmt::format("deviatoric stress q [{}]", d.stress_unit);
    f.width = 640;
    f.height = 560;
    std::vector<double> x, y;
    const DemRun& run = *first.run;
    for (int k : loop_cycles(run.cycles, in.loop_cycles)) {
      cycle_rows(run.history, run.period, k, x, y);
      if (!x.empty()) f.series.push_back({fmt::format("DEM cycle {}", k), x, y, "lines", false});
      if (c) {
        cycle_rows(c->model.history, run.period, k, x, y);
        if (!x.empty()) f.series.push_back({fmt::format("model cycle {}", k), x, y, "lines", true});
      }
    }
    if (!f.series.empty())
      if (auto fig = plotter.draw(f, "loops_" + tag + ".svg",
                                  fmt::format("q against γ, {}: DEM (solid) and model (dashed) for "
                                              "the first and last cycles.",
                                              first.label)))
        out.figures.push_back(*fig);
  }
  for (const auto& [column, label, what] :
       {std::tuple<std::string, std::string, std::string>{"gamma", "permanent shear strain γ_N [1]",
                                                          "gamma_N"},
        {"Lambda", "Λ_N = loop dissipation / loading work [1]", "Lambda_N"}}) {
    const std::string symbol = what == "gamma_N" ? "γ_N" : "Λ_N";
    plot::Figure f;
    f.title = fmt::format("{} against N, Δσ = {}", symbol, num(amplitude));
    f.x_label = "cycle N [1]";
    f.y_label = label;
    f.width = 640;
    f.height = 560;
    for (const RunView* v : runs)
      if (v->run->cycle_table.has_column(column))
        f.series.push_back({runs.size() > 1 && v->run->sample_seed >= 0
                                ? fmt::format("DEM seed {}", v->run->sample_seed)
                                : std::string("DEM"),
                            column_or_empty(v->run->cycle_table, "cycle"),
                            v->run->cycle_table.values(column), "points pt 7 ps 0.6", false});
    if (c && c->model.cycles.has_column(column))
      f.series.push_back({"model", column_or_empty(c->model.cycles, "cycle"),
                          c->model.cycles.values(column), "lines", true});
    if (!f.series.empty())
      if (auto fig =
              plotter.draw(f, what + "_" + tag + ".svg",
                           fmt::format("{} against the cycle number: DEM (points{}), model (line).",
                                       symbol, runs.size() > 1 ? ", one colour per sample" : "")))
        out.figures.push_back(*fig);
  }
  return out;
}

}  // namespace

ReportFigures draw_report_figures(const ReportData& d, const fs::path& dir, ReportFiles& files) {
  const auto start = std::chrono::steady_clock::now();
  const ReportInput& in = *d.input;
  Plotter plotter{dir, &files};
  ReportFigures out;
  out.regime_map = regime_map(d, plotter);
  if (in.fit && in.fit->progress.size() >= 2) {  // one point has no range to draw
    plot::Figure f;
    f.title = "Fit progress";
    f.x_label = "wall time since the fit started [s]";
    f.y_label = "misfit [1]";
    f.log_y = true;
    plot::Series each, best;
    each.label = "each evaluation";
    each.style = "points pt 7 ps 0.4";
    best.label = "best so far";
    best.style = "lines";
    for (const ProgressPoint& p : in.fit->progress) {
      each.x.push_back(p.seconds);
      each.y.push_back(p.misfit);
      best.x.push_back(p.seconds);
      best.y.push_back(p.best);
    }
    f.series = {each, best};
    out.progress =
        plotter.draw(f, "misfit_vs_time.svg",
                     "Misfit on the fitting runs against run time (global stage, then local).");
  }
  if (!in.algorithms.empty()) {
    plot::Figure f;
    f.title = "Best misfit against run time, per algorithm";
    f.x_label = "wall time since the fit started [s]";
    f.y_label = "best misfit so far [1]";
    f.log_y = true;
    for (const AlgorithmComparison& a : in.algorithms) {
      plot::Series s;
      s.label = a.global_algorithm + " + " + a.local_algorithm;
      s.style = "lines";
      for (const ProgressPoint& p : a.progress) {
        s.x.push_back(p.seconds);
        s.y.push_back(p.best);
      }
      f.series.push_back(s);
    }
    out.algorithms =
        plotter.draw(f, "misfit_algorithms.svg", "The same fit with each optimiser pair.");
  }
  std::set<double> amplitudes;
  for (const RunView& v : d.runs) amplitudes.insert(v.run->amplitude);
  for (double a : amplitudes) out.amplitudes.push_back(amplitude_figures(d, a, plotter));
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace shakedown::calibration
