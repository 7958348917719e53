#include "calibration/report.hpp"

#include <fmt/format.h>

#include <cerrno>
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
  const auto judged = [](const OnsetComparison& c) {
    return c.compared() ? c.text : std::string();
  };
  for (const OnsetView& o : d.onsets)
    s += fmt::format(
        "  onset of {:<21} DEM Δσ₅₀ {:<30} model by the DEM's rules {:<10} {:<40} "
        "model's own limit {:<10} {}\n",
        o.name, o.dem && o.dem->estimate.runs > 0 ? onset_text(o.dem->estimate) : "—",
        model_onset_text(o.by_rules), judged(o.by_rules), model_onset_text(o.own), judged(o.own));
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
    s += fmt::format("fit: {}, {} {} (fitting), {} (validation), {} evaluations in {:.3g} s\n",
                     to_string(f.status), d.ensemble ? "χ²" : "misfit", num(f.misfit),
                     num(f.validation_misfit), f.evaluations, f.seconds);
    for (const ParameterView& p : d.parameters)
      s += fmt::format("  {:<23} {:>12}{}{}{}\n", p.name, num(p.value, 6),
                       p.fitted ? " ± " + num(p.std_error, 2) : "  (fixed)",
                       p.undetermined ? "  undetermined" : "",
                       p.at_bound.empty() ? "" : "  on the " + p.at_bound + " bound");
  }
  // An ensemble's misfit is its noise-scaled χ² (reduced: 1 = off by the noise); a run that
  // closes no cycle to compare has none.
  for (const RunView& v : d.runs) {
    const RunComparison* c = v.comparison;
    const std::string misfit = c == nullptr              ? "misfit —"
                               : !c->feasible            ? "misfit infeasible"
                               : c->compared_cycles == 0 ? "misfit — (no cycle compared)"
                               : c->ensemble_size > 1    ? "χ² " + num(c->misfit)
                                                         : "misfit " + num(c->misfit);
    s += fmt::format("  {:<22} {:<10} {:<29} DEM: {}\n", v.label, v.role, misfit,
                     v.classification ? to_string(v.classification->regime) : "—");
  }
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
