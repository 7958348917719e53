// The sweep report's figures (sweep_report.hpp lists them), drawn by gnuplot from the
// report's data walk.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "calibration/report_data.hpp"
#include "calibration/sweep_report_data.hpp"
#include "common/plot.hpp"

namespace shakedown::calibration {

namespace {

namespace fs = std::filesystem;

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string num(double x, int digits = 4) {
  return report_number(x, digits);
}

struct Plotter {
  fs::path dir;
  SweepReportFiles* files;
  std::optional<SweepFigure> draw(const plot::Figure& f, const std::string& what,
                                  std::string caption) {
    const std::string name = what + ".svg";
    std::string why;
    const std::string path = (dir / name).string();
    if (!plot::render(f, path, &why)) {
      files->warnings.push_back(fmt::format("no plot {}: {}", name, why));
      return std::nullopt;
    }
    files->plots.push_back(path);
    return SweepFigure{name, std::move(caption), what};
  }
};

const std::vector<double>& column(const DemRun& run, const char* name) {
  return run.cycle_table.values(name);
}

/// The key entry of run `v` in a figure with a line per run: one entry per amplitude (its
/// first run), "Δσ = 0.1" (with the samples in an ensemble).
std::string amplitude_key(const SweepReportData& d, const SweepRunView& v, std::vector<char>& seen,
                          bool samples_too = true) {
  if (seen[v.amplitude]) return {};
  seen[v.amplitude] = 1;
  if (!d.ensemble || !samples_too) return fmt::format("Δσ = {}", num(d.amplitudes[v.amplitude]));
  int samples = 0;
  for (const SweepRunView& w : d.runs) samples += w.amplitude == v.amplitude ? 1 : 0;
  return fmt::format("Δσ = {} ({} samples)", num(d.amplitudes[v.amplitude]), samples);
}

/// Whether gnuplot draws a point of `s` on the figure's axes (plot::render skips the others):
/// only such a series may carry its amplitude's key entry.
bool drawable(const plot::Series& s, const plot::Figure& f) {
  for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
    if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && (!f.log_x || s.x[i] > 0) &&
        (!f.log_y || s.y[i] > 0))
      return true;
  return false;
}

/// The sampled range of Δσ widened on a log axis so that bounds and bands at its ends show.
std::pair<double, double> amplitude_axis(const SweepReportData& d) {
  const double lo = d.amplitudes.front(), hi = d.amplitudes.back();
  const double pad = hi > lo ? std::pow(hi / lo, 0.08) : 2.0;
  return {lo / std::max(pad, 1.6), hi * std::max(pad, 1.6)};
}

std::optional<SweepFigure> onsets_figure(const SweepReportData& d, Plotter& plotter) {
  plot::Figure f;
  f.title = "Regime of every run against the load amplitude, with the onsets";
  f.x_label = "load amplitude Δσ [1]";
  f.y_label = "regime of the run (judged on its last third of cycles)";
  f.log_x = true;
  f.width = 900;
  f.height = 640;
  std::tie(f.x_min, f.x_max) = amplitude_axis(d);
  // Rows 0 … 3 for the regimes; each onset's lane lies between the two rows it separates.
  f.y_min = -0.7;
  f.y_max = 3.7;
  const auto graph_y = [&](double y) { return (y - f.y_min) / (f.y_max - f.y_min); };
  for (DemRegime r : {DemRegime::viscous_shakedown, DemRegime::plastic_shakedown,
                      DemRegime::ratcheting, DemRegime::incremental_collapse})
    f.y_tics.push_back({static_cast<double>(r), to_string(r)});
  // The samples stacked within a row, so that runs at one amplitude do not hide each other.
  const std::size_t samples = d.seeds.size();
  const auto offset = [&](std::size_t s) {
    return samples > 1 ? 0.3 * (static_cast<double>(s) / static_cast<double>(samples - 1) - 0.5)
                       : 0.0;
  };
  for (DemRegime r : {DemRegime::viscous_shakedown, DemRegime::plastic_shakedown,
                      DemRegime::ratcheting, DemRegime::incremental_collapse}) {
    plot::Series s;
    s.style = "points pt 7 ps 1.5";
    s.color = regime_color(r);
    for (const SweepRunView& v : d.runs)
      if (v.classification && v.classification->regime == r) {
        s.x.push_back(v.run->amplitude);
        s.y.push_back(static_cast<double>(r) + offset(v.sample));
      }
    if (s.x.empty()) continue;
    s.label = fmt::format("{} ({} run{})", to_string(r), s.x.size(), s.x.size() == 1 ? "" : "s");
    f.series.push_back(s);
  }
  // A bound's arrow: a quarter of the axis long (in decades), inside the frame.
  const double reach = std::pow(f.x_max / f.x_min, 0.25);
  std::vector<std::string> unplaced;
  for (const AmplitudeInterval& iv : d.limits.limits) {
    const OnsetEstimate& e = iv.estimate;
    const double row = static_cast<double>(first_regime(iv.onset));
    const double bottom = graph_y(row - 1.0 + 0.24), top = graph_y(row - 0.24),
                 middle = graph_y(row - 0.5);
    const std::string band = onset_band_color(iv.onset), line = onset_line_color(iv.onset);
    const std::string name = "onset of " + iv.name;
    switch (e.placement) {
      case OnsetPlacement::estimated:
        f.bands.push_back(
            {e.low, e.high, fmt::format("{}: {}", name, onset_phrase(e)), band, bottom, top, 0.45});
        f.arrows.push_back({e.median, e.median, bottom, top, line, false, 3.0});
        break;
      case OnsetPlacement::between:
        f.bands.push_back(
            {e.low, e.high,
             fmt::format("{}: {} (the runs separate: no interval)", name, onset_phrase(e)), band,
             bottom, top, 0.25});
        break;
      case OnsetPlacement::above:
        f.bands.push_back({e.low, kInf,
                           fmt::format("{}: {} (a lower bound)", name, onset_phrase(e)), band,
                           bottom, top, 0.18});
        f.arrows.push_back({e.low, e.low, bottom, top, line, false, 2.5});
        f.arrows.push_back(
            {e.low, std::min(e.low * reach, f.x_max), middle, middle, line, true, 2.5});
        break;
      case OnsetPlacement::below:
        f.bands.push_back({0.0, e.high,
                           fmt::format("{}: {} (an upper bound)", name, onset_phrase(e)), band,
                           bottom, top, 0.18});
        f.arrows.push_back({e.high, e.high, bottom, top, line, false, 2.5});
        f.arrows.push_back(
            {e.high, std::max(e.high / reach, f.x_min), middle, middle, line, true, 2.5});
        break;
      case OnsetPlacement::unplaced:
        unplaced.push_back(iv.name);
        break;
    }
  }
  std::string caption = fmt::format(
      "Each point is a run at its Δσ, in the row of its regime{}. Between two rows, the onset of "
      "the upper one: its 90 % interval shaded with Δσ₅₀ a vertical line; a bound is a "
      "half-band with an arrow pointing away from the bound; \"between\" (the runs separate, so "
      "there is no slope to fit) is a lighter band.",
      samples > 1 ? ", the samples stacked (seeds in ascending order from the bottom of the row)"
                  : "");
  if (!unplaced.empty())
    caption +=
        fmt::format(" Not placed by the runs (nothing drawn): {}.", fmt::join(unplaced, ", "));
  return plotter.draw(f, "onsets", caption);
}

/// A figure with a line per run of a /cycles column against the cycle number.
std::optional<SweepFigure> per_cycle_figure(const SweepReportData& d, Plotter& plotter,
                                            const char* name, const char* what, plot::Figure f,
                                            const std::string& caption) {
  std::vector<char> seen(d.amplitudes.size(), 0);
  for (const SweepRunView& v : d.runs) {
    const DemRun& r = *v.run;
    if (!r.cycle_table.has_column(name) || r.cycles == 0) continue;
    plot::Series s;
    s.x = column(r, "cycle");
    s.y = column(r, name);
    s.style = "lines";
    s.line_width = 1.5;
    s.color = d.colors[v.amplitude];
    if (drawable(s, f)) s.label = amplitude_key(d, v, seen);
    f.series.push_back(std::move(s));
  }
  return plotter.draw(f, what, caption);
}

std::optional<SweepFigure> gamma_figure(const SweepReportData& d, Plotter& plotter) {
  plot::Figure f;
  f.title = "Permanent shear strain γ_N against the cycle number";
  f.x_label = "cycle N [1]";
  f.y_label = "permanent shear strain γ_N [1]";
  f.log_y = true;
  f.width = 760;
  f.height = 600;
  int left_out = 0;
  for (const SweepRunView& v : d.runs)
    for (double y : column(*v.run, "gamma")) left_out += !(y > 0) ? 1 : 0;
  const std::string caption = fmt::format(
      "γ_N = ε_2 − ε_1 at the end of each cycle, a line per run{}, coloured by Δσ (dark: small, "
      "orange: large). Post-compaction shows as a rise that slows down, ratcheting as a steady "
      "rise, incremental collapse as one that does not slow.{}",
      d.ensemble ? " (every sample)" : "",
      left_out > 0 ? fmt::format(" {} cycle values with γ_N ≤ 0 (strain that wandered below the "
                                 "reference state, at small Δσ) cannot be drawn on the log axis.",
                                 left_out)
                   : "");
  return per_cycle_figure(d, plotter, "gamma", "gamma_N", f, caption);
}

std::optional<SweepFigure> rate_figure(const SweepReportData& d, Plotter& plotter) {
  plot::Figure f;
  f.title = "Ratcheting rate Δγ/ΔN against the permanent strain γ_N";
  f.x_label = "permanent shear strain γ_N [1]";
  f.y_label = "ratcheting rate Δγ/ΔN [1 per cycle]";
  f.log_x = f.log_y = true;
  f.width = 760;
  f.height = 600;
  std::vector<char> seen(d.amplitudes.size(), 0);
  int left_out = 0, total = 0;
  for (const SweepRunView& v : d.runs) {
    const DemRun& r = *v.run;
    if (r.cycles == 0) continue;
    plot::Series s;
    s.x = column(r, "gamma");
    s.y = column(r, "dgamma_dN");
    s.style = "linespoints pt 7 ps 0.35";
    s.line_width = 1.0;
    s.color = d.colors[v.amplitude];
    if (drawable(s, f)) s.label = amplitude_key(d, v, seen);
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      ++total;
      left_out += !(s.x[i] > 0 && s.y[i] > 0) ? 1 : 0;
    }
    f.series.push_back(std::move(s));
  }
  return plotter.draw(
      f, "rate_vs_gamma",
      fmt::format("The strain-rate view of incremental collapse: each run's Δγ/ΔN = γ_N − γ_(N−1) "
                  "against γ_N, coloured by Δσ. A run moves to the right as it strains; "
                  "post-compaction falls (a decaying rate, the arctan law's quadratic relation "
                  "of rate and strain), ratcheting runs flat, incremental collapse does not "
                  "fall.{}",
                  left_out > 0
                      ? fmt::format(" {} of {} cycles with γ_N ≤ 0 or Δγ/ΔN ≤ 0 (the strain "
                                    "receding or wandering) cannot be drawn on log axes.",
                                    left_out, total)
                      : ""));
}

std::optional<SweepFigure> lambda_figure(const SweepReportData& d, Plotter& plotter) {
  plot::Figure f;
  f.title = "Scaled dissipation Λ against the load amplitude";
  f.x_label = "load amplitude Δσ [1]";
  f.y_label = "Λ = loop dissipation / loading work [1]";
  f.log_x = f.log_y = true;
  f.width = 760;
  f.height = 640;
  std::tie(f.x_min, f.x_max) = amplitude_axis(d);
  plot::Series every;
  every.label = "Λ_N, every cycle of every run";
  every.style = "points pt 6 ps 0.45";
  every.line_width = 1.0;
  every.color = "#9e9e9e";
  for (const SweepRunView& v : d.runs)
    if (v.run->cycle_table.has_column("Lambda"))
      for (double y : column(*v.run, "Lambda")) {
        every.x.push_back(v.run->amplitude);
        every.y.push_back(y);
      }
  f.series.push_back(every);
  for (DemRegime r : {DemRegime::viscous_shakedown, DemRegime::plastic_shakedown,
                      DemRegime::ratcheting, DemRegime::incremental_collapse}) {
    plot::Series s;
    s.style = "points pt 7 ps 1.4";
    s.color = regime_color(r);
    for (const SweepRunView& v : d.runs)
      if (v.classification && v.classification->regime == r) {
        s.x.push_back(v.run->amplitude);
        s.y.push_back(v.classification->lambda);
      }
    if (s.x.empty()) continue;
    s.label = "Λ_F (mean over the tail), " + to_string(r);
    f.series.push_back(s);
  }
  const LambdaPowerLaw& l = d.lambda;
  if (l.fit.fitted) {
    plot::Series law;
    law.label =
        fmt::format("power law Λ_F = C Δσ^α: α = {}{}, C = {} (Δσ {} … {})", num(l.fit.exponent, 3),
                    std::isfinite(l.fit.std_error) ? " ± " + num(l.fit.std_error, 2) : "",
                    num(l.fit.prefactor, 3), num(l.fit.x_min, 3), num(l.fit.x_max, 3));
    law.style = "lines";
    law.color = "black";
    const int n = 24;
    for (int i = 0; i <= n; ++i) {
      const double x = l.fit.x_min * std::pow(l.fit.x_max / l.fit.x_min, double(i) / n);
      law.x.push_back(x);
      law.y.push_back(l.fit.prefactor * std::pow(x, l.fit.exponent));
    }
    f.series.push_back(law);
  }
  if (l.viscous_runs > 0) {
    plot::Series plateau;
    plateau.label =
        fmt::format("viscous plateau Λ_F = {} (mean of {} run{})", num(l.viscous_lambda, 3),
                    l.viscous_runs, l.viscous_runs == 1 ? "" : "s");
    plateau.style = "lines";
    plateau.dashed = true;
    plateau.color = regime_color(DemRegime::viscous_shakedown);
    plateau.x = {f.x_min, std::isfinite(l.limit) ? l.limit : d.amplitudes.back()};
    plateau.y = {l.viscous_lambda, l.viscous_lambda};
    f.series.push_back(plateau);
  }
  return plotter.draw(
      f, "Lambda",
      fmt::format("Λ_N of every cycle (grey rings) and each run's Λ_F, its mean over the last "
                  "third of the cycles (filled, coloured by regime). Where nothing slides the "
                  "dissipation is viscous and Λ does not depend on Δσ; once contacts slide it "
                  "is frictional and grows with Δσ. {}",
                  l.fit.fitted
                      ? fmt::format("The line is the power law fitted to Λ_F of the {} sliding, "
                                    "uncollapsed runs at Δσ ≥ {} (the onset of plastic "
                                    "shakedown's bracket): exponent {}{}.",
                                    l.fit.points, num(l.limit), num(l.fit.exponent, 3),
                                    std::isfinite(l.fit.std_error)
                                        ? " ± " + num(l.fit.std_error, 2) + " (standard error)"
                                        : "")
                      : "No power law: " + l.fit.note + "."));
}

std::optional<SweepFigure> sliding_figure(const SweepReportData& d, Plotter& plotter) {
  plot::Figure f;
  f.title = "Sliding contacts: n_s against the cycle number";
  f.x_label = "cycle N [1]";
  f.y_label = "n_s = largest fraction of sliding contacts in the cycle [1]";
  f.log_y = true;
  f.width = 760;
  f.height = 600;
  int zeros = 0;
  double smallest = kInf;
  for (const SweepRunView& v : d.runs)
    for (double y : column(*v.run, "sliding_fraction_max")) {
      zeros += !(y > 0) ? 1 : 0;
      if (y > 0) smallest = std::min(smallest, y);
    }
  const double threshold = DemClassifyOptions{}.sliding_threshold;
  // The threshold inside the frame, not on its edge, wherever the data lie.
  f.y_min = std::min(threshold, smallest) / 2.0;
  plot::Series line;
  line.label = fmt::format("viscous-shakedown threshold {}", num(threshold));
  line.style = "lines";
  line.dashed = true;
  line.color = "black";
  line.x = {1.0, static_cast<double>(std::max(d.cycles_max, 2))};
  line.y = {threshold, threshold};
  f.series.push_back(line);
  return per_cycle_figure(
      d, plotter, "sliding_fraction_max", "sliding_fraction", f,
      fmt::format("The largest fraction of contacts sliding at any time in the cycle, a line per "
                  "run coloured by Δσ. A run whose tail mean stays below the threshold is viscous "
                  "shakedown.{}",
                  zeros > 0 ? fmt::format(" {} cycles in which no contact slid (n_s = 0) cannot be "
                                          "drawn on the log axis: a line that stops there has "
                                          "nothing sliding.",
                                          zeros)
                            : ""));
}

std::optional<SweepFigure> arctan_figure(const SweepReportData& d, Plotter& plotter) {
  plot::Figure f;
  f.title = "Post-compaction: γ_N over each arctan window, scaled by its fit";
  f.x_label = "cycle N [1]";
  f.y_label = "(γ_N − γ_fit(N_first)) / (γ_fit(N_last) − γ_fit(N_first)) [1]";
  f.width = 760;
  f.height = 600;
  // Each run on the scale of its own fit, so that runs strained by 1e-6 and by 1e-2 share one
  // axis: the fitted law runs from 0 at the window's first cycle to 1 at its last, whatever
  // part of the arctan (its steep middle or its approach to the plateau) the window holds.
  std::vector<char> seen(d.amplitudes.size(), 0);
  int drawn = 0, poor = 0;
  for (const SweepRunView& v : d.runs) {
    if (v.classification == nullptr || !v.classification->arctan.fitted) continue;
    const ArctanFit& a = v.classification->arctan;
    if (!(a.rms_relative <= kArctanShownRms)) {
      ++poor;
      continue;
    }
    const auto law = [&](double n) { return a.a * std::atan(a.b * n + a.c) + a.d; };
    const double g0 = law(a.first), span = law(a.last) - g0;
    if (!(std::abs(span) > 0)) continue;
    const auto& cycle = column(*v.run, "cycle");
    const auto& gamma = column(*v.run, "gamma");
    plot::Series points, line;
    points.style = "points pt 7 ps 0.8";
    points.color = line.color = d.colors[v.amplitude];
    line.style = "lines";
    line.line_width = 1.5;
    for (std::size_t i = 0; i < cycle.size() && i < gamma.size(); ++i)
      if (cycle[i] >= a.first && cycle[i] <= a.last) {
        points.x.push_back(cycle[i]);
        points.y.push_back((gamma[i] - g0) / span);
      }
    const int n = 60;
    for (int i = 0; i <= n; ++i) {
      const double c = a.first + (a.last - a.first) * static_cast<double>(i) / n;
      line.x.push_back(c);
      line.y.push_back((law(c) - g0) / span);
    }
    line.label = amplitude_key(d, v, seen, /*samples_too=*/false);
    f.series.push_back(std::move(line));
    f.series.push_back(std::move(points));
    ++drawn;
  }
  if (drawn == 0) return std::nullopt;
  return plotter.draw(
      f, "arctan",
      fmt::format("The post-compaction law γ_N = a arctan(b N + c) + d fitted to each run (line) "
                  "and the run's γ_N (points), over the fit's window, both scaled so that the "
                  "law goes from 0 to 1 across the window ({} run{}, coloured by Δσ). The window "
                  "ends where the rate has fallen to a few times the steady one; the table below "
                  "gives each fit and why a run has none.{}",
                  drawn, drawn == 1 ? "" : "s",
                  poor > 0 ? fmt::format(" {} fit{} with an RMS residual above {} of the strain "
                                         "the window covers {} not drawn.",
                                         poor, poor == 1 ? "" : "s", num(kArctanShownRms),
                                         poor == 1 ? "is" : "are")
                           : ""));
}

}  // namespace

SweepFigures draw_sweep_figures(const SweepReportData& d, const fs::path& dir,
                                SweepReportFiles& files) {
  Plotter plotter{dir, &files};
  SweepFigures out;
  out.onsets = onsets_figure(d, plotter);
  out.gamma = gamma_figure(d, plotter);
  out.rate = rate_figure(d, plotter);
  out.lambda = lambda_figure(d, plotter);
  out.sliding = sliding_figure(d, plotter);
  out.arctan = arctan_figure(d, plotter);
  return out;
}

}  // namespace shakedown::calibration
