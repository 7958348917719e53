#include "calibration/report.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <climits>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "calibration/detail/report_json.hpp"
#include "calibration/report_data.hpp"
#include "calibration/report_document.hpp"
#include "calibration/report_plots.hpp"
#include "calibration/report_sections.hpp"
#include "common/error.hpp"

namespace shakedown::calibration {

namespace fs = std::filesystem;

std::string report_json(const ReportInput& in) {
  return render_report_json(report_data(in), nullptr);
}

std::string terminal_summary(const ReportInput& in) {
  const ReportData d = report_data(in);
  const auto num = [](double x, int digits = 4) { return report_number(x, digits); };
  std::string s;
  if (in.interrupted) s += "INTERRUPTED: best result so far\n";
  // The answer first, as in the report.
  const auto judged = [](int offset, bool agrees, const std::string& text) {
    return offset == INT_MAX ? std::string()
                             : (agrees ? "agrees" : "DISAGREES") + std::string(" (") + text + ")";
  };
  for (const OnsetView& o : d.onsets)
    s += fmt::format(
        "  onset of {:<21} DEM {:<16} Δσ₅₀ {:<30} model by the DEM's rules {:<18} {:<26} "
        "model's own limit {} {}\n",
        o.name, o.dem ? interval_text(o.dem->low, o.dem->high) : "—",
        o.dem && o.dem->estimate.runs > 0 ? onset_text(o.dem->estimate) : "—",
        o.rule_offset == INT_MAX ? "—" : interval_text(o.rule.low, o.rule.high),
        judged(o.rule_offset, o.rule_agrees, o.rule_agreement),
        o.model ? (o.model->found() ? num(o.model->estimate) : to_string(o.model->location)) : "—",
        judged(o.offset, o.agrees, o.agreement));
  s += d.verdict + "\n";
  if (!d.validation.empty()) s += d.validation + "\n";
  if (in.model_limits) {
    const plasticity::ShakedownLimits& best = in.model_limits->best;
    s += fmt::format("  Melan: elastic shakedown guaranteed up to {}, failure surface from {}",
                     num(best.melan_shakedown.estimate), num(best.melan_failure.estimate));
    if (best.melan_ratcheting.found())
      s += fmt::format(", loops close in the long run up to {}",
                       num(best.melan_ratcheting.estimate));
    s += "\n";
  }
  for (const std::string& c : d.caveats) s += "  " + c + "\n";
  if (in.fit) {
    const FitResult& f = *in.fit;
    s += fmt::format("fit: {}, misfit {} (fitting), {} (validation), {} evaluations in {:.3g} s\n",
                     to_string(f.status), num(f.misfit), num(f.validation_misfit), f.evaluations,
                     f.seconds);
    for (const ParameterView& p : d.parameters)
      s += fmt::format("  {:<23} {:>12}{}{}{}\n", p.name, num(p.value, 6),
                       p.fitted ? " ± " + num(p.std_error, 2) : "  (fixed)",
                       p.undetermined ? "  undetermined" : "",
                       p.at_bound.empty() ? "" : "  on the " + p.at_bound + " bound");
  }
  for (const RunView& v : d.runs)
    s += fmt::format(
        "  {:<22} {:<10} misfit {:<10} DEM: {}\n", v.label, v.role,
        v.comparison ? (v.comparison->feasible ? num(v.comparison->misfit) : "infeasible") : "—",
        v.classification ? to_string(v.classification->regime) : "—");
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
  const ReportData data = report_data(in);
  const ReportFigures figures = draw_report_figures(data, dir, files);
  const Document doc = report_document(data, figures);
  const auto write = [&](const std::string& name, const std::string& text) {
    return write_report_file(dir, name, text);
  };
  files.markdown = write("report.md", to_markdown(doc));
  files.html = write("report.html", to_html(doc, in.title, dir));
  files.json = write("report.json", render_report_json(data, &figures));
  files.model = write("model.toml", plasticity::to_toml(in.model));
  return files;
}

}  // namespace shakedown::calibration
