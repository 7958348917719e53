#include "pipeline/sweep_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string_view>
#include <system_error>

#include "calibration/dem_run.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "pipeline/report_folder.hpp"

namespace shakedown::pipeline {

namespace fs = std::filesystem;

namespace {

/// A run file's name: dem::sweep_run_path's "dem_amp_<Δσ>.h5".
constexpr std::string_view kPrefix = "dem_amp_", kSuffix = ".h5";

/// The amplitude part of a run file's name ("dem_amp_0.1.h5" → "0.1"), or "" when the name
/// is not one (a checkpoint, an .incomplete result, another file).
std::string amplitude_part(const std::string& name) {
  if (!name.starts_with(kPrefix) || !name.ends_with(kSuffix) ||
      name.size() <= kPrefix.size() + kSuffix.size())
    return {};
  const std::string middle =
      name.substr(kPrefix.size(), name.size() - kPrefix.size() - kSuffix.size());
  char* end = nullptr;
  const double value = std::strtod(middle.c_str(), &end);
  return !middle.empty() && end != nullptr && *end == '\0' && value >= 0.0 ? middle : std::string();
}

/// The folder's name as written ("sweep/" → "sweep"), relative parts kept.
std::string shown(const std::string& folder) {
  return io::without_trailing_slash(folder);
}

/// Whether `inner` is `outer` or lies inside it, by their absolute, normalised paths (for
/// folders that need not exist yet).
bool is_within(const std::string& inner, const std::string& outer) {
  std::error_code ec;
  const fs::path a = fs::weakly_canonical(fs::absolute(inner, ec), ec);
  const fs::path b = fs::weakly_canonical(fs::absolute(outer, ec), ec);
  auto i = a.begin();
  for (auto j = b.begin(); j != b.end(); ++j, ++i) {
    if (j->empty()) continue;  // a trailing separator
    if (i == a.end() || *i != *j) return false;
  }
  return true;
}

void refuse_report_over_sweep(const std::string& sweep_folder, const std::string& report_folder) {
  if (is_within(sweep_folder, report_folder))
    throw Error(fmt::format(
        "-o {}: the report folder would hold the sweep folder {} (a report replaces its folder "
        "as a whole); give a folder of its own, e.g. {}",
        shown(report_folder), shown(sweep_folder), default_sweep_report_folder(sweep_folder)));
}

}  // namespace

std::string default_sweep_report_folder(const std::string& folder) {
  return (fs::path(shown(folder)) / "report").string();
}

SweepFolderRuns find_sweep_runs(const std::string& folder) {
  std::error_code ec;
  if (!fs::exists(folder, ec))
    throw Error(fmt::format("{} is not a sweep folder: it does not exist", shown(folder)));
  if (!fs::is_directory(folder, ec))
    throw Error(
        fmt::format("{} is not a sweep folder but a file (give the folder `dem sweep -o` wrote)",
                    shown(folder)));
  // The sample folders of an ensemble, then the folder itself (one sample).
  std::vector<fs::path> places = {fs::path(folder)};
  for (const fs::directory_entry& e : fs::directory_iterator(folder, ec))
    if (e.is_directory(ec) && e.path().filename().string().starts_with("seed_"))
      places.push_back(e.path());
  if (ec) throw Error(fmt::format("{}: cannot list the folder: {}", shown(folder), ec.message()));
  std::vector<fs::path> runs, checkpoints, kept;
  for (const fs::path& place : places)
    for (const fs::directory_entry& e : fs::directory_iterator(place, ec)) {
      if (!e.is_regular_file(ec)) continue;
      const std::string name = e.path().filename().string();
      if (!name.starts_with(kPrefix)) continue;
      if (!amplitude_part(name).empty())
        runs.push_back(e.path());
      else if (name.ends_with(".checkpoint.h5"))
        checkpoints.push_back(e.path());
      else if (name.ends_with(".incomplete.h5"))
        kept.push_back(e.path());
    }
  std::sort(runs.begin(), runs.end());
  std::sort(checkpoints.begin(), checkpoints.end());
  std::sort(kept.begin(), kept.end());
  const auto relative = [&](const fs::path& p) {
    return fs::path(p).lexically_relative(fs::path(folder)).string();
  };
  if (runs.empty())
    throw Error(fmt::format(
        "{} is not a sweep folder: it holds no run file dem_amp_<Δσ>.h5, nor does any seed_<s>/ "
        "in it (`shakedown dem sweep SCENE --amplitudes … -o {}` writes them){}",
        shown(folder), shown(folder),
        checkpoints.empty()
            ? std::string()
            : fmt::format("; it has {} checkpoint(s) of runs not finished: `dem sweep … --resume` "
                          "finishes them",
                          checkpoints.size())));
  SweepFolderRuns out;
  for (const fs::path& run : runs) {
    const io::H5Reader in(run.string());
    const run_file::DemRunMeta meta = run_file::read_dem_run_meta(in);
    if (meta.complete || meta.collapsed)
      out.finished.push_back(run.string());
    else
      out.notes.push_back(fmt::format(
          "{} stopped after {} of {} cycles without collapsing ({}): left out of the report.",
          relative(run), meta.cycles_done, meta.cycles_requested, meta.status));
  }
  for (const fs::path& checkpoint : checkpoints) {
    // dem_amp_0.1.checkpoint.h5 belongs to dem_amp_0.1.h5.
    std::string name = checkpoint.filename().string();
    name = name.substr(0, name.size() - std::string(".checkpoint.h5").size()) + ".h5";
    const fs::path run = checkpoint.parent_path() / name;
    if (std::find(out.finished.begin(), out.finished.end(), run.string()) == out.finished.end())
      out.notes.push_back(fmt::format(
          "{} has a checkpoint but no finished run (a sweep still running, or interrupted: "
          "`dem sweep … --resume` finishes it): not in the report.",
          relative(run)));
  }
  for (const fs::path& k : kept)
    out.notes.push_back(fmt::format(
        "{} is a stopped run kept beside the finished one of its name; the finished one is "
        "reported.",
        relative(k)));
  if (out.finished.empty())
    throw Error(fmt::format(
        "{}: none of its {} run file(s) is finished (complete, or ended by incremental collapse): "
        "nothing to report; `dem sweep … --resume` finishes them",
        shown(folder), runs.size()));
  return out;
}

void check_sweep_report_folder(const std::string& sweep_folder, const std::string& report_folder) {
  refuse_report_over_sweep(sweep_folder, report_folder);
  io::OutputPlan plan;
  plan.report_folder(report_folder, kSweepReport);
  plan.claim("-o");
}

calibration::SweepReportFiles write_sweep_report_folder(const std::string& sweep_folder,
                                                        const std::string& report_folder,
                                                        const std::string& command) {
  refuse_report_over_sweep(sweep_folder, report_folder);
  const SweepFolderRuns found = find_sweep_runs(sweep_folder);
  calibration::SweepReportInput input;
  input.runs = calibration::load_dem_runs(found.finished);
  input.notes = found.notes;
  input.folder = shown(sweep_folder);
  input.command = command;
  std::error_code ec;
  std::string name = fs::path(input.folder).filename().string();
  if (name.empty() || name == "." || name == "..")
    name = fs::weakly_canonical(fs::absolute(input.folder, ec), ec).filename().string();
  input.title = "DEM sweep report: " + name;
  io::OutputPlan plan;
  for (const std::string& f : found.finished) plan.input(f);
  plan.report_folder(report_folder, kSweepReport);
  plan.claim("-o");
  const auto out = stage_report_folder(report_folder, kSweepReport);
  calibration::SweepReportFiles files = calibration::write_sweep_report(out->staging(), input);
  const std::string folder = out->commit(/*complete=*/true);
  const auto final_name = [&](std::string& path) {
    if (!path.empty()) path = (fs::path(folder) / fs::path(path).filename()).string();
  };
  final_name(files.markdown);
  final_name(files.html);
  final_name(files.json);
  for (std::string& p : files.plots) final_name(p);
  return files;
}

}  // namespace shakedown::pipeline
