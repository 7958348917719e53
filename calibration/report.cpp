#include "calibration/report.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "common/error.hpp"
#include "common/plot.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/path.hpp"

namespace shakedown::calibration {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

// ---------------------------------------------------------------------------------------
// A small document model, rendered both as Markdown and as HTML, so the two files always
// say the same thing.
// ---------------------------------------------------------------------------------------

struct Block {
  enum class Kind { heading, paragraph, table, figure, code } kind = Kind::paragraph;
  int level = 2;
  std::string text;  // heading / paragraph / code / figure caption
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string image;  // figure: file name inside the report folder
};

struct Document {
  std::vector<Block> blocks;
  void heading(int level, std::string text) {
    blocks.push_back({Block::Kind::heading, level, std::move(text), {}, {}, {}});
  }
  void paragraph(std::string text) {
    blocks.push_back({Block::Kind::paragraph, 0, std::move(text), {}, {}, {}});
  }
  void table(std::vector<std::string> header, std::vector<std::vector<std::string>> rows) {
    blocks.push_back({Block::Kind::table, 0, {}, std::move(header), std::move(rows), {}});
  }
  void figure(std::string image, std::string caption) {
    blocks.push_back({Block::Kind::figure, 0, std::move(caption), {}, {}, std::move(image)});
  }
  void code(std::string text) {
    blocks.push_back({Block::Kind::code, 0, std::move(text), {}, {}, {}});
  }
};

std::string markdown_cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|')
      out += "\\|";
    else if (c == '\n')
      out += ' ';
    else
      out += c;
  }
  return out;
}

std::string to_markdown(const Document& doc) {
  std::string md;
  for (const Block& b : doc.blocks) {
    switch (b.kind) {
      case Block::Kind::heading:
        md += std::string(b.level, '#') + " " + b.text + "\n\n";
        break;
      case Block::Kind::paragraph:
        md += b.text + "\n\n";
        break;
      case Block::Kind::code:
        // Appended piecewise: "literal" + std::string trips a false -Wrestrict in g++ 12.
        md += "```\n";
        md += b.text;
        md += b.text.ends_with('\n') ? "```\n\n" : "\n```\n\n";
        break;
      case Block::Kind::figure:
        md += "![" + b.text + "](" + b.image + ")\n\n*" + b.text + "*\n\n";
        break;
      case Block::Kind::table: {
        md += "|";
        for (const auto& h : b.header) md += fmt::format(" {} |", markdown_cell(h));
        md += "\n|";
        for (std::size_t i = 0; i < b.header.size(); ++i) md += "---|";
        md += "\n";
        for (const auto& row : b.rows) {
          md += "|";
          for (const auto& c : row) md += fmt::format(" {} |", markdown_cell(c));
          md += "\n";
        }
        md += "\n";
        break;
      }
    }
  }
  return md;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

/// The SVG element of a gnuplot SVG file, without the XML prolog and DOCTYPE (which are not
/// allowed inside HTML); empty if the file is missing.
std::string inline_svg(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return {};
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const std::size_t start = text.find("<svg");
  return start == std::string::npos ? std::string() : text.substr(start);
}

std::string to_html(const Document& doc, const std::string& title, const fs::path& dir) {
  std::string h =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
      html_escape(title) +
      "</title>\n<style>\n"
      "body{font-family:Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
      "color:#222}\n"
      "table{border-collapse:collapse;margin:0.5em 0 1.5em}\n"
      "th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:right;font-size:0.9em}\n"
      "th{background:#eee}\ntd:first-child,th:first-child{text-align:left}\n"
      "pre{background:#f6f6f6;padding:0.8em;overflow-x:auto}\n"
      "figure{display:inline-block;margin:0.5em;vertical-align:top}\n"
      "figure svg{max-width:100%;height:auto}\nfigcaption{font-size:0.85em;max-width:640px}\n"
      "</style>\n</head>\n<body>\n";
  for (const Block& b : doc.blocks) {
    switch (b.kind) {
      case Block::Kind::heading:
        h += fmt::format("<h{0}>{1}</h{0}>\n", b.level, html_escape(b.text));
        break;
      case Block::Kind::paragraph:
        h += "<p>" + html_escape(b.text) + "</p>\n";
        break;
      case Block::Kind::code:
        h += "<pre>" + html_escape(b.text) + "</pre>\n";
        break;
      case Block::Kind::figure: {
        const std::string svg = inline_svg(dir / b.image);
        h += "<figure>\n" +
             (svg.empty() ? "<p>(plot " + html_escape(b.image) + " missing)</p>" : svg) +
             "\n<figcaption>" + html_escape(b.text) + "</figcaption>\n</figure>\n";
        break;
      }
      case Block::Kind::table: {
        h += "<table>\n<tr>";
        for (const auto& c : b.header) h += "<th>" + html_escape(c) + "</th>";
        h += "</tr>\n";
        for (const auto& row : b.rows) {
          h += "<tr>";
          for (const auto& c : row) h += "<td>" + html_escape(c) + "</td>";
          h += "</tr>\n";
        }
        h += "</table>\n";
        break;
      }
    }
  }
  return h + "</body>\n</html>\n";
}

// ---------------------------------------------------------------------------------------
// Numbers
// ---------------------------------------------------------------------------------------

std::string num(double x, int digits = 4) {
  if (std::isnan(x)) return "—";
  if (std::isinf(x)) return x > 0 ? "∞" : "−∞";
  return fmt::format("{:.{}g}", x, digits);
}

json jnum(double x) {
  return std::isfinite(x) ? json(x) : json(nullptr);
}

std::string base_name(const std::string& file) {
  return fs::path(file).filename().string();
}

std::string amp_tag(double amplitude) {
  return fmt::format("{:g}", amplitude);
}

/// Fitting comparisons first, then validation: the input's own, or the fit's.
std::vector<RunComparison> comparisons_of(const ReportInput& in) {
  if (!in.comparisons.empty() || !in.fit) return in.comparisons;
  std::vector<RunComparison> all = in.fit->fitting;
  all.insert(all.end(), in.fit->validation.begin(), in.fit->validation.end());
  return all;
}

const RunComparison* comparison_for(const std::vector<RunComparison>& all, const DemRun& run) {
  for (const RunComparison& c : all)
    if (c.file == run.file) return &c;
  for (const RunComparison& c : all)  // a comparison built without the file name
    if (c.file.empty() && c.amplitude == run.amplitude) return &c;
  return nullptr;
}

std::string role_of(const ReportInput& in, const RunComparison* c) {
  if (c == nullptr) return "—";
  return c->fitted ? "fitting" : (in.fit ? "validation" : "compared");
}

const DemClassification* classification_for(const ReportInput& in, const DemRun& run) {
  if (!in.dem_limits) return nullptr;
  for (const DemClassification& c : in.dem_limits->runs)
    if (c.file == run.file || (c.file.empty() && c.amplitude == run.amplitude)) return &c;
  return nullptr;
}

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

/// The model-side bracket matching a DEM onset name.
const plasticity::LimitBracket* model_bracket(const plasticity::ShakedownLimits& l,
                                              const std::string& dem_onset) {
  if (dem_onset == "plastic shakedown") return &l.shakedown;
  if (dem_onset == "ratcheting") return &l.ratcheting;
  if (dem_onset == "incremental collapse") return &l.collapse;
  return nullptr;
}

std::vector<const plasticity::LimitBracket*> brackets(const plasticity::ShakedownLimits& l) {
  return {&l.elastic,  &l.shakedown,       &l.ratcheting,
          &l.collapse, &l.melan_shakedown, &l.melan_failure};
}
const char* const kBracketKeys[] = {"elastic",  "shakedown",       "ratcheting",
                                    "collapse", "melan_shakedown", "melan_failure"};

/// 16/50/84th percentiles of a model limit by its key (nullptr if not sampled).
const std::array<double, 3>* percentiles_of(const ModelLimits& m, const std::string& key) {
  for (std::size_t i = 0; i < m.names.size() && i < m.percentiles.size(); ++i)
    if (m.names[i] == key) return &m.percentiles[i];
  return nullptr;
}

std::string interval_text(double low, double high) {
  return fmt::format("({}, {}]", num(low), num(high));
}

std::string stress_unit_of(const ReportInput& in) {
  if (!in.runs.empty() && !in.runs.front().stress_unit.empty()) return in.runs.front().stress_unit;
  return in.model.stress_unit;
}

double tail_mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t first = v.size() - std::max<std::size_t>(1, v.size() / 3);
  double s = 0.0;
  for (std::size_t i = first; i < v.size(); ++i) s += v[i];
  return s / static_cast<double>(v.size() - first);
}

// ---------------------------------------------------------------------------------------
// Plots
// ---------------------------------------------------------------------------------------

struct Plotter {
  fs::path dir;
  ReportFiles* files;
  /// Renders and returns true if the SVG exists.
  bool draw(const plot::Figure& f, const std::string& name) {
    std::string why;
    const std::string path = (dir / name).string();
    if (!plot::render(f, path, &why)) {
      files->warnings.push_back(fmt::format("no plot {}: {}", name, why));
      return false;
    }
    files->plots.push_back(path);
    return true;
  }
};

// ---------------------------------------------------------------------------------------
// The document
// ---------------------------------------------------------------------------------------

void parameters_section(const ReportInput& in, Document& doc) {
  const FitResult& fit = *in.fit;
  doc.heading(2, "Fit");
  doc.paragraph(fmt::format(
      "Status: {}{}. Misfit {} on the fitting runs, {} on the validation runs (1 means off by "
      "the typical size of the data). {} model evaluations ({} infeasible) in {}; algorithms: "
      "global {}, local {}.",
      to_string(fit.status), fit.message.empty() ? "" : " (" + fit.message + ")", num(fit.misfit),
      num(fit.validation_misfit), fit.evaluations, fit.infeasible,
      fmt::format("{:.3g} s", fit.seconds),
      fit.global_algorithm.empty() ? "—" : fit.global_algorithm,
      fit.local_algorithm.empty() ? "—" : fit.local_algorithm));
  doc.heading(3, "Parameters");
  const Identifiability& id = fit.identifiability;
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < kParameterNames.size() && i < fit.parameters.size(); ++i) {
    const std::string& name = kParameterNames[i];
    const ParameterSpec* ps = nullptr;
    if (in.spec)
      for (const ParameterSpec& p : in.spec->parameters)
        if (p.name == name) ps = &p;
    double se = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t j = 0; j < id.names.size() && j < id.std_error.size(); ++j)
      if (id.names[j] == name) se = id.std_error[j];
    const bool fitted = ps ? ps->fitted : !std::isnan(se);
    const bool undetermined =
        std::find(id.undetermined.begin(), id.undetermined.end(), name) != id.undetermined.end();
    rows.push_back(
        {name, num(fit.parameters[i], 6), fitted ? num(se, 3) : "",
         fitted && fit.parameters[i] != 0.0 ? num(se / std::abs(fit.parameters[i]), 3) : "",
         fitted ? (undetermined ? "fitted, undetermined" : "fitted") : "fixed",
         ps && ps->fitted ? fmt::format("[{}, {}] {}", num(ps->lower), num(ps->upper),
                                        ps->log_scale ? "log" : "linear")
                          : ""});
  }
  doc.table({"parameter", "value", "std error", "relative", "status", "bounds"}, rows);
  doc.paragraph(
      id.undetermined.empty()
          ? "Every fitted parameter is determined by the data (relative standard error "
            "below 1, no near-singular direction)."
          : "Not determined by the data: " + fmt::format("{}", fmt::join(id.undetermined, ", ")) +
                " (a near-singular direction of the residual Jacobian loads on them, "
                "or their relative standard error exceeds 1).");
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

void misfit_section(const ReportInput& in, const std::vector<RunComparison>& all, Document& doc) {
  if (all.empty()) return;
  doc.heading(2, "Misfit per run and measure");
  doc.paragraph(
      "Mean squared scaled residual (model − DEM) / RMS of the DEM measure, per run and per "
      "measure; a measure with weight 0 shows —.");
  std::vector<std::string> header = {"run", "Δσ", "role", "cycles", "misfit"};
  for (const auto& m : measure_names()) header.push_back(m);
  std::vector<std::vector<std::string>> rows;
  for (const DemRun& run : in.runs) {
    const RunComparison* c = comparison_for(all, run);
    std::vector<std::string> r = {base_name(run.file), num(run.amplitude), role_of(in, c),
                                  std::to_string(run.cycles)};
    if (c == nullptr) {
      r.push_back("—");
    } else {
      r.push_back(c->feasible ? num(c->misfit) : "infeasible");
      for (std::size_t m = 0; m < measure_names().size(); ++m)
        r.push_back(m < c->misfit_by_measure.size() ? num(c->misfit_by_measure[m]) : "—");
    }
    r.resize(header.size(), "—");
    rows.push_back(r);
  }
  doc.table(header, rows);
}

void limits_section(const ReportInput& in, Document& doc) {
  if (!in.dem_limits && !in.model_limits) return;
  doc.heading(2, "Shakedown limits");
  if (in.dem_limits) {
    doc.heading(3, "DEM regimes");
    std::vector<std::vector<std::string>> rows;
    for (const DemClassification& c : in.dem_limits->runs)
      rows.push_back({num(c.amplitude), to_string(c.regime), num(c.sliding_fraction, 3),
                      num(c.lambda, 3), num(c.rate, 3), num(c.rate_ratio, 3), num(c.decay, 3),
                      c.arctan.fitted
                          ? fmt::format("a = {}, b = {}", num(c.arctan.a, 3), num(c.arctan.b, 3))
                          : "—",
                      std::to_string(c.cycles), c.reason});
    doc.table({"Δσ", "regime", "sliding n_s", "Λ", "dγ/dN", "rate / resilient", "decay",
               "arctan fit", "cycles", "why"},
              rows);
    if (!in.dem_limits->monotone)
      doc.paragraph(
          "Warning: the DEM regimes do not increase monotonically with Δσ, so the "
          "intervals below are only indicative.");
  }
  doc.heading(3, "Limits from both sides");
  doc.paragraph(
      "DEM: the onset lies between the largest amplitude below it and the smallest at or above "
      "it. Model: bisection of the fitted model's regimes in Δσ at the best fit; the 16–84 % "
      "range is over parameter samples drawn from the fit's covariance. Melan: the static "
      "limits of the model.");
  std::vector<std::vector<std::string>> rows;
  std::set<std::string> shown;
  auto model_cells = [&](const std::string& key,
                         const plasticity::LimitBracket* b) -> std::vector<std::string> {
    if (!in.model_limits || b == nullptr) return {"—", "—", "—"};
    const auto* p = percentiles_of(*in.model_limits, key);
    return {b->found() ? num(b->estimate) : to_string(b->location), interval_text(b->low, b->high),
            p ? fmt::format("{} … {} (median {})", num((*p)[0]), num((*p)[2]), num((*p)[1])) : "—"};
  };
  if (in.dem_limits)
    for (const AmplitudeInterval& iv : in.dem_limits->limits) {
      const plasticity::LimitBracket* b =
          in.model_limits ? model_bracket(in.model_limits->best, iv.name) : nullptr;
      const std::string key = b == nullptr                     ? ""
                              : iv.name == "plastic shakedown" ? "shakedown"
                              : iv.name == "ratcheting"        ? "ratcheting"
                                                               : "collapse";
      std::vector<std::string> r = {"onset of " + iv.name,
                                    interval_text(iv.low, iv.high) + (iv.found ? "" : " (open)")};
      const auto m = model_cells(key, b);
      r.insert(r.end(), m.begin(), m.end());
      rows.push_back(r);
      shown.insert(key);
    }
  if (in.model_limits) {
    const auto bs = brackets(in.model_limits->best);
    for (std::size_t i = 0; i < bs.size(); ++i) {
      if (shown.count(kBracketKeys[i])) continue;
      std::vector<std::string> r = {"model: " + bs[i]->name, "—"};
      const auto m = model_cells(kBracketKeys[i], bs[i]);
      r.insert(r.end(), m.begin(), m.end());
      rows.push_back(r);
    }
  }
  doc.table(
      {"transition", "DEM interval of Δσ", "model estimate", "model bracket", "model 16–84 %"},
      rows);
  if (in.model_limits)
    doc.paragraph(fmt::format(
        "Model limits: {} amplitudes classified at the best fit ({} runs, {} unclear, regimes {} "
        "with Δσ); {} parameter samples; {:.3g} s.",
        in.model_limits->best.evaluations, in.model_limits->best.runs,
        in.model_limits->best.unclear, in.model_limits->best.monotone ? "monotone" : "NOT monotone",
        in.model_limits->samples, in.model_limits->seconds));
}

void plots_section(const ReportInput& in, const std::vector<RunComparison>& all, Plotter& plotter,
                   Document& doc) {
  const std::string su = stress_unit_of(in);
  doc.heading(2, "Plots");
  // Ratcheting rate against Δσ.
  const std::size_t rate_points =
      (in.dem_limits ? in.dem_limits->runs.size() : 0) + in.model_rates.size();
  if (rate_points >= 2) {  // a single point has no range to draw
    plot::Figure f;
    f.title = "Mean ratcheting rate over the last third of the cycles";
    f.x_label = "load amplitude Δσ [1]";
    f.y_label = "|dγ/dN| [1 per cycle]";
    f.log_x = f.log_y = true;
    double ymin = std::numeric_limits<double>::infinity(), ymax = 0.0;
    auto extend = [&](double y) {
      if (std::isfinite(y) && y > 0) ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    };
    if (in.dem_limits)
      for (DemRegime regime : {DemRegime::viscous_shakedown, DemRegime::plastic_shakedown,
                               DemRegime::ratcheting, DemRegime::incremental_collapse}) {
        plot::Series s;
        s.label = "DEM: " + to_string(regime);
        s.style = "points pt 7 ps 1.5";
        for (const DemClassification& c : in.dem_limits->runs)
          if (c.regime == regime) {
            s.x.push_back(c.amplitude);
            s.y.push_back(std::abs(c.rate));
            extend(std::abs(c.rate));
          }
        if (!s.x.empty()) f.series.push_back(s);
      }
    if (!in.model_rates.empty()) {
      plot::Series s;
      s.label = "model (fitted)";
      s.style = "lines";
      for (const RatePoint& p : in.model_rates) {
        s.x.push_back(p.amplitude);
        s.y.push_back(std::abs(p.rate));
        extend(std::abs(p.rate));
      }
      f.series.push_back(s);
    }
    if (in.model_limits && ymax > 0) {
      for (const auto* b : {&in.model_limits->best.shakedown, &in.model_limits->best.ratcheting,
                            &in.model_limits->best.collapse}) {
        if (!b->found()) continue;
        plot::Series s;
        s.label = fmt::format("model limit: {} (Δσ = {})", b->name, num(b->estimate, 3));
        s.style = "lines";
        s.dashed = true;
        s.x = {b->estimate, b->estimate};
        s.y = {ymin, ymax};
        f.series.push_back(s);
      }
    }
    if (plotter.draw(f, "ratcheting_rate.svg"))
      doc.figure("ratcheting_rate.svg",
                 "Ratcheting rate against the load amplitude: DEM runs by regime (points), the "
                 "model along the same path (line), the model's limits (dashed). Absolute values; "
                 "runs whose rate is 0 are not drawn on the log axis.");
  }
  // Fit progress.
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
    if (plotter.draw(f, "misfit_vs_time.svg"))
      doc.figure("misfit_vs_time.svg",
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
    if (plotter.draw(f, "misfit_algorithms.svg"))
      doc.figure("misfit_algorithms.svg", "The same fit with each optimiser pair.");
  }
  // Per run.
  for (const DemRun& run : in.runs) {
    const RunComparison* c = comparison_for(all, run);
    const std::string tag = amp_tag(run.amplitude);
    const DemClassification* cls = classification_for(in, run);
    doc.heading(3, fmt::format("Δσ = {} ({}{}{})", num(run.amplitude), base_name(run.file),
                               c ? ", " + role_of(in, c) : "",
                               cls ? ", DEM: " + to_string(cls->regime) : ""));
    {
      plot::Figure f;
      f.title = fmt::format("Stress-strain loops, Δσ = {}", num(run.amplitude));
      f.x_label = "shear strain γ [1]";
      f.y_label = fmt::format("deviatoric stress q [{}]", su);
      f.width = 640;
      f.height = 520;
      std::vector<double> x, y;
      for (int k : loop_cycles(run.cycles, in.loop_cycles)) {
        cycle_rows(run.history, run.period, k, x, y);
        if (!x.empty()) f.series.push_back({fmt::format("DEM cycle {}", k), x, y, "lines", false});
        if (c) {
          cycle_rows(c->model.history, run.period, k, x, y);
          if (!x.empty())
            f.series.push_back({fmt::format("model cycle {}", k), x, y, "lines", true});
        }
      }
      const std::string name = "loops_amp_" + tag + ".svg";
      if (!f.series.empty() && plotter.draw(f, name))
        doc.figure(name,
                   "q against γ: DEM (solid) and model (dashed) for the first and last "
                   "cycles.");
    }
    for (const auto& [column, label, what] :
         {std::tuple<std::string, std::string, std::string>{
              "gamma", "permanent shear strain γ_N [1]", "gamma_N"},
          {"Lambda", "Λ_N = loop dissipation / loading work [1]", "Lambda_N"}}) {
      plot::Figure f;
      f.title = fmt::format("{} against N, Δσ = {}", what == "gamma_N" ? "γ_N" : "Λ_N",
                            num(run.amplitude));
      f.x_label = "cycle N [1]";
      f.y_label = label;
      f.width = 640;
      f.height = 520;
      if (run.cycle_table.has_column(column))
        f.series.push_back({"DEM", column_or_empty(run.cycle_table, "cycle"),
                            run.cycle_table.values(column), "points pt 7 ps 0.6", false});
      if (c && c->model.cycles.has_column(column))
        f.series.push_back({"model", column_or_empty(c->model.cycles, "cycle"),
                            c->model.cycles.values(column), "lines", true});
      const std::string name = what + "_amp_" + tag + ".svg";
      if (!f.series.empty() && plotter.draw(f, name))
        doc.figure(name, fmt::format("{} against the cycle number: DEM (points), model (line).",
                                     what == "gamma_N" ? "γ_N" : "Λ_N"));
    }
  }
}

Document build_document(const ReportInput& in, Plotter& plotter) {
  Document doc;
  const auto all = comparisons_of(in);
  doc.heading(1, in.title);
  const bool failed = in.fit && in.fit->status == FitStatus::failed;
  doc.paragraph(in.interrupted
                    ? "INTERRUPTED: the results below are the best found before the run was "
                      "stopped (Ctrl-C); steps after the interruption were skipped."
                    : (failed ? "Status: FAILED: the fit failed (" + in.fit->message +
                                    "); the numbers below are from its best point."
                              : std::string("Status: complete.")));
  if (!in.command.empty()) doc.code(in.command);
  for (const std::string& n : in.notes) doc.paragraph(n);
  {
    std::vector<std::vector<std::string>> rows;
    for (const DemRun& run : in.runs)
      rows.push_back({base_name(run.file), num(run.amplitude),
                      role_of(in, comparison_for(all, run)), std::to_string(run.cycles),
                      run.complete ? "yes" : "no", run.collapsed ? "yes" : "no", run.status});
    doc.heading(2, "DEM runs");
    if (!in.runs.empty())
      doc.paragraph(fmt::format("P0 = {} {}, period {} {}; strains compression positive.",
                                num(in.runs.front().p0), stress_unit_of(in),
                                num(in.runs.front().period), in.runs.front().time_unit));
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
        collapsed > 0
            ? fmt::format(" {} collapsed run(s) end in flow and are not judged.", collapsed)
            : std::string();
    if (unjudged > 0) flow += fmt::format(" {} run(s) had no cycle to judge.", unjudged);
    doc.paragraph(
        dynamic.empty()
            ? "Quasi-static: every DEM run that did not collapse passes the quasi-static "
              "criterion (median phase lag and inertial number below their limits)." +
                  flow
            : fmt::format("Rate-dependent DEM loops: {} of {} runs fail the quasi-static "
                          "criterion, so a rate-independent model cannot follow them: {}.{}",
                          dynamic.size(), in.runs.size(), fmt::join(dynamic, "; "), flow));
  }
  if (in.fit) parameters_section(in, doc);
  misfit_section(in, all, doc);
  limits_section(in, doc);
  if (!in.algorithms.empty()) {
    doc.heading(2, "Algorithms");
    std::vector<std::vector<std::string>> rows;
    for (const AlgorithmComparison& a : in.algorithms)
      rows.push_back({a.global_algorithm, a.local_algorithm, num(a.misfit),
                      std::to_string(a.evaluations), fmt::format("{:.3g}", a.seconds),
                      to_string(a.status)});
    doc.table({"global", "local", "misfit", "evaluations", "seconds", "status"}, rows);
  }
  plots_section(in, all, plotter, doc);
  if (!in.timings.empty()) {
    doc.heading(2, "Time spent");
    std::vector<std::vector<std::string>> rows;
    double total = 0.0;
    for (const auto& [phase, seconds] : in.timings) {
      rows.push_back({phase, fmt::format("{:.3g}", seconds)});
      total += seconds;
    }
    rows.push_back({"total", fmt::format("{:.3g}", total)});
    doc.table({"phase", "wall time [s]"}, rows);
  }
  doc.heading(2, in.fit ? "The fitted model" : "The model");
  doc.paragraph("Also written as model.toml beside this report (shakedown model run model.toml).");
  doc.code(plasticity::to_toml(in.model));
  return doc;
}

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

}  // namespace

std::vector<RatePoint> model_ratcheting_rates(const plasticity::ModelParameters& model, double p0,
                                              double period, int cycles,
                                              const std::vector<double>& amplitudes,
                                              const plasticity::IntegrationOptions& integration) {
  std::vector<RatePoint> out;
  for (double a : amplitudes) {
    RatePoint p;
    p.amplitude = a;
    p.rate = std::numeric_limits<double>::quiet_NaN();
    try {
      const plasticity::LoadPath path =
          plasticity::cyclic_biaxial_path(p0, a, period, std::max(cycles, 3));
      plasticity::IntegrationOptions io = integration;
      io.samples_per_cycle = 0;
      if (plasticity::exact_supports(model, path, nullptr))
        io.integrator = plasticity::Integrator::exact;
      const plasticity::Response r = plasticity::simulate(model, path, io);
      p.collapsed = r.status == plasticity::RunStatus::collapse;
      if (r.cycles.rows() > 0) p.rate = tail_mean(r.cycles.values("dgamma_dN"));
    } catch (const Error&) {
      // A failing model run leaves a gap in the curve; the report is not the place to stop.
    }
    out.push_back(p);
  }
  return out;
}

std::string report_json(const ReportInput& in) {
  const auto all = comparisons_of(in);
  json j;
  j["title"] = in.title;
  j["status"] = in.interrupted
                    ? "interrupted"
                    : (in.fit && in.fit->status == FitStatus::failed ? "failed" : "complete");
  j["interrupted"] = in.interrupted;
  j["command"] = in.command;
  j["notes"] = in.notes;
  j["units"] = {{"stress", stress_unit_of(in)},
                {"time", in.runs.empty() ? in.model.time_unit : in.runs.front().time_unit},
                {"strain", "1, compression positive"}};
  j["measures"] = measure_names();
  json runs = json::array();
  for (const DemRun& run : in.runs) {
    const RunComparison* c = comparison_for(all, run);
    json r{{"file", run.file},
           {"amplitude", jnum(run.amplitude)},
           {"p0", jnum(run.p0)},
           {"period", jnum(run.period)},
           {"cycles", run.cycles},
           {"complete", run.complete},
           {"collapsed", run.collapsed},
           {"status", run.status},
           {"quasi_static", run.quasi_static},
           {"quasi_static_summary", run.quasi_static_summary},
           {"role", role_of(in, c)}};
    if (c) {
      json by = json::object();
      for (std::size_t m = 0; m < measure_names().size() && m < c->misfit_by_measure.size(); ++m)
        by[measure_names()[m]] = jnum(c->misfit_by_measure[m]);
      r["misfit"] = jnum(c->misfit);
      r["feasible"] = c->feasible;
      r["misfit_by_measure"] = by;
      r["model_status"] = c->model.message;
      r["model_cycles"] = c->model.cycles_done;
    }
    runs.push_back(r);
  }
  j["runs"] = runs;
  if (in.fit) {
    const FitResult& f = *in.fit;
    json params = json::array();
    for (std::size_t i = 0; i < kParameterNames.size() && i < f.parameters.size(); ++i) {
      json p{{"name", kParameterNames[i]}, {"value", jnum(f.parameters[i])}};
      if (in.spec)
        for (const ParameterSpec& ps : in.spec->parameters)
          if (ps.name == kParameterNames[i]) {
            p["fitted"] = ps.fitted;
            if (ps.fitted) {
              p["lower"] = jnum(ps.lower);
              p["upper"] = jnum(ps.upper);
              p["scale"] = ps.log_scale ? "log" : "linear";
            }
          }
      const Identifiability& id = f.identifiability;
      for (std::size_t k = 0; k < id.names.size() && k < id.std_error.size(); ++k)
        if (id.names[k] == kParameterNames[i]) {
          p["fitted"] = true;
          p["std_error"] = jnum(id.std_error[k]);
        }
      params.push_back(p);
    }
    const Identifiability& id = f.identifiability;
    json corr = json::array();
    for (Eigen::Index r = 0; r < id.correlation.rows(); ++r) {
      json row = json::array();
      for (Eigen::Index c = 0; c < id.correlation.cols(); ++c)
        row.push_back(jnum(id.correlation(r, c)));
      corr.push_back(row);
    }
    json sv = json::array();
    for (double s : id.singular_values) sv.push_back(jnum(s));
    j["fit"] = {{"status", to_string(f.status)},
                {"message", f.message},
                {"misfit", jnum(f.misfit)},
                {"validation_misfit", jnum(f.validation_misfit)},
                {"evaluations", f.evaluations},
                {"infeasible", f.infeasible},
                {"seconds", jnum(f.seconds)},
                {"global_algorithm", f.global_algorithm},
                {"local_algorithm", f.local_algorithm},
                {"parameters", params},
                {"fitted_parameters", id.names},
                {"correlation", corr},
                {"singular_values", sv},
                {"undetermined", id.undetermined},
                {"residuals", id.residuals},
                {"progress", progress_json(f.progress)}};
  }
  j["model_toml"] = plasticity::to_toml(in.model);
  if (in.dem_limits) {
    json cls = json::array();
    for (const DemClassification& c : in.dem_limits->runs)
      cls.push_back({{"file", c.file},
                     {"amplitude", jnum(c.amplitude)},
                     {"regime", to_string(c.regime)},
                     {"reason", c.reason},
                     {"sliding_fraction", jnum(c.sliding_fraction)},
                     {"lambda", jnum(c.lambda)},
                     {"rate", jnum(c.rate)},
                     {"rate_ratio", jnum(c.rate_ratio)},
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
                       {"last", c.arctan.last}}}});
    json lim = json::array();
    for (const AmplitudeInterval& iv : in.dem_limits->limits)
      lim.push_back(
          {{"name", iv.name}, {"low", jnum(iv.low)}, {"high", jnum(iv.high)}, {"found", iv.found}});
    j["dem_limits"] = {
        {"classifications", cls}, {"limits", lim}, {"monotone", in.dem_limits->monotone}};
  }
  if (in.model_limits) {
    const ModelLimits& m = *in.model_limits;
    json best = json::object();
    const auto bs = brackets(m.best);
    for (std::size_t i = 0; i < bs.size(); ++i) best[kBracketKeys[i]] = bracket_json(*bs[i]);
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
    j["model_limits"] = {{"best", best},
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
  if (!in.model_rates.empty()) {
    json rates = json::array();
    for (const RatePoint& p : in.model_rates)
      rates.push_back(
          {{"amplitude", jnum(p.amplitude)}, {"rate", jnum(p.rate)}, {"collapsed", p.collapsed}});
    j["model_ratcheting_rates"] = rates;
  }
  if (!in.algorithms.empty()) {
    json a = json::array();
    for (const AlgorithmComparison& c : in.algorithms)
      a.push_back({{"global_algorithm", c.global_algorithm},
                   {"local_algorithm", c.local_algorithm},
                   {"misfit", jnum(c.misfit)},
                   {"seconds", jnum(c.seconds)},
                   {"evaluations", c.evaluations},
                   {"status", to_string(c.status)},
                   {"progress", progress_json(c.progress)}});
    j["algorithms"] = a;
  }
  json t = json::object();
  for (const auto& [phase, seconds] : in.timings) t[phase] = jnum(seconds);
  j["timings"] = t;
  return j.dump(2) + "\n";
}

std::string terminal_summary(const ReportInput& in) {
  std::string s;
  if (in.interrupted) s += "INTERRUPTED: best result so far\n";
  if (in.fit) {
    const FitResult& f = *in.fit;
    s += fmt::format("fit: {}, misfit {} (fitting), {} (validation), {} evaluations in {:.3g} s\n",
                     to_string(f.status), num(f.misfit), num(f.validation_misfit), f.evaluations,
                     f.seconds);
    const Identifiability& id = f.identifiability;
    for (std::size_t i = 0; i < kParameterNames.size() && i < f.parameters.size(); ++i) {
      double se = std::numeric_limits<double>::quiet_NaN();
      bool fitted = false;
      for (std::size_t k = 0; k < id.names.size() && k < id.std_error.size(); ++k)
        if (id.names[k] == kParameterNames[i]) se = id.std_error[k], fitted = true;
      if (in.spec)
        for (const ParameterSpec& ps : in.spec->parameters)
          if (ps.name == kParameterNames[i]) fitted = ps.fitted;
      const bool undetermined = std::find(id.undetermined.begin(), id.undetermined.end(),
                                          kParameterNames[i]) != id.undetermined.end();
      s += fmt::format("  {:<23} {:>12}{}{}\n", kParameterNames[i], num(f.parameters[i], 6),
                       fitted ? " ± " + num(se, 2) : "  (fixed)",
                       undetermined ? "  undetermined" : "");
    }
  }
  const auto all = comparisons_of(in);
  for (const DemRun& run : in.runs) {
    const RunComparison* c = comparison_for(all, run);
    const DemClassification* cls = classification_for(in, run);
    s += fmt::format("  Δσ = {:<8} {:<10} misfit {:<10} DEM: {}\n", num(run.amplitude),
                     role_of(in, c), c ? (c->feasible ? num(c->misfit) : "infeasible") : "—",
                     cls ? to_string(cls->regime) : "—");
  }
  if (in.dem_limits)
    for (const AmplitudeInterval& iv : in.dem_limits->limits) {
      const plasticity::LimitBracket* b =
          in.model_limits ? model_bracket(in.model_limits->best, iv.name) : nullptr;
      s += fmt::format("  onset of {:<21} DEM {:<20} model {}\n", iv.name,
                       interval_text(iv.low, iv.high),
                       b ? (b->found() ? num(b->estimate) : to_string(b->location)) : "—");
    }
  if (in.model_limits)
    s += fmt::format("  Melan: elastic shakedown guaranteed up to {}, failure surface from {}\n",
                     num(in.model_limits->best.melan_shakedown.estimate),
                     num(in.model_limits->best.melan_failure.estimate));
  if (!in.timings.empty()) {
    double total = 0.0;
    std::string parts;
    for (const auto& [phase, seconds] : in.timings) {
      total += seconds;
      parts += fmt::format("{}{} {:.3g} s", parts.empty() ? "" : ", ", phase, seconds);
    }
    s += fmt::format("time: {:.3g} s ({})\n", total, parts);
  }
  return s;
}

ReportFiles write_report(const std::string& directory, const ReportInput& in) {
  const fs::path dir(directory);
  std::error_code ec;
  fs::create_directories(dir, ec);
  require(!ec && fs::is_directory(dir),
          fmt::format("cannot create the report folder {}: {}", directory, ec.message()));
  ReportFiles files;
  Plotter plotter{dir, &files};
  const Document doc = build_document(in, plotter);
  auto write = [&](const std::string& name, const std::string& text) {
    const fs::path path = dir / name;
    std::ofstream out(path);
    out << text;
    out.close();
    require(static_cast<bool>(out), fmt::format("cannot write {}: {}", path.string(),
                                                errno != 0 ? std::strerror(errno) : "write error"));
    return path.string();
  };
  files.markdown = write("report.md", to_markdown(doc));
  files.html = write("report.html", to_html(doc, in.title, dir));
  files.json = write("report.json", report_json(in));
  files.model = write("model.toml", plasticity::to_toml(in.model));
  return files;
}

}  // namespace shakedown::calibration
