#include "calibration/dem_run.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"

namespace shakedown::calibration {

namespace fs = std::filesystem;

namespace {

bool same(double a, double b) {
  return std::abs(a - b) <= 1e-12 * std::max(std::abs(a), std::abs(b));
}

}  // namespace

DemRun first_cycles(const DemRun& run, int cycles) {
  require(cycles >= 1, fmt::format("first_cycles: {} cycles asked for, at least 1", cycles));
  if (run.cycles <= cycles) return run;
  DemRun out = run;
  const auto keep = [](Table& t, std::size_t rows) {
    for (auto& c : t.columns()) c.values.resize(std::min(rows, c.values.size()));
  };
  keep(out.cycle_table, static_cast<std::size_t>(cycles));
  if (out.history.rows() > 0) {
    // History rows up to the end of the last cycle kept (t = cycles × t0).
    const std::vector<double>& t = out.history.values("t");
    const double end = cycles * run.period * (1.0 + 1e-12);
    keep(out.history,
         static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), end) - t.begin()));
  }
  out.cycles = cycles;
  out.path.cycles = cycles;
  out.complete = true;
  out.collapsed = false;
  out.status = fmt::format("complete (the first {} of its {} cycles)", cycles, run.cycles);
  return out;
}

DemRun load_dem_run(const std::string& file) {
  DemRun run;
  run.file = file;
  io::H5Reader in(file);
  const run_file::DemRunMeta meta = run_file::read_dem_run_meta(in);
  for (const char* object : {run_file::kCycles, run_file::kHistory})
    if (!in.has(object))
      throw Error(
          fmt::format("{}: {} is missing: not a shakedown DEM run file (written by "
                      "`shakedown dem run` or `dem sweep`)",
                      file, object));
  run.stress_unit = meta.stress_unit;
  run.time_unit = meta.time_unit;
  run.complete = meta.complete;
  run.collapsed = meta.collapsed;
  run.status = meta.status;
  run.wall_seconds = meta.wall_seconds;
  run.quasi_static_judged = meta.quasi_static_judged;
  run.quasi_static = meta.quasi_static;
  run.quasi_static_summary = meta.quasi_static_summary;
  // The applied path, rebuilt from /meta and checked against the history.
  run.path = plasticity::path_from_dem_file(file, /*require_cycles=*/false);
  run.p0 = meta.p0;
  run.amplitude = meta.amplitude;
  run.period = meta.period;
  run.sample_seed = meta.sample_seed;
  run.cycles = static_cast<int>(meta.cycles_done);

  run.cycle_table = in.read_table(run_file::kCycles);
  for (const char* column : run_file::kCycleColumns)
    if (!run.cycle_table.has_column(column))
      throw Error(
          fmt::format("{}: /cycles/{} is missing (not written by this version of dem/: "
                      "re-run the DEM)",
                      file, column));
  if (static_cast<int>(run.cycle_table.rows()) != run.cycles)
    throw Error(fmt::format("{}: /cycles has {} rows but /meta cycles_done = {}", file,
                            run.cycle_table.rows(), run.cycles));
  for (const char* column : {"gamma", "eps_v", "loop_dissipation", "resilient_strain"})
    for (std::size_t i = 0; i < run.cycle_table.rows(); ++i)
      if (!std::isfinite(run.cycle_table.values(column)[i]))
        throw Error(
            fmt::format("{}: /cycles/{} row {} (cycle {}) is not finite", file, column, i, i + 1));
  run.history = in.read_table(run_file::kHistory);
  for (const char* column : run_file::kHistoryColumns) {
    if (!run.history.has_column(column))
      throw Error(fmt::format("{}: /history/{} is missing", file, column));
    const auto& values = run.history.values(column);
    for (std::size_t i = 0; i < values.size(); ++i)
      if (!std::isfinite(values[i]))
        throw Error(fmt::format("{}: /history/{} row {} is not finite: the file is damaged", file,
                                column, i));
  }
  run_file::check_run_tables(run.cycle_table, run.history, file);
  int per_cycle = 0;
  for (double t : run.history.values("t"))
    if (t > 0.0 && t <= run.period * (1.0 + 1e-12)) ++per_cycle;
  run.samples_per_cycle = per_cycle;
  return run;
}

std::vector<DemRun> load_dem_runs(const std::vector<std::string>& files) {
  require(!files.empty(), "no DEM run files given");
  std::vector<DemRun> runs;
  for (const std::string& f : files) runs.push_back(load_dem_run(f));
  const DemRun& a = runs.front();
  for (std::size_t i = 1; i < runs.size(); ++i) {
    const DemRun& b = runs[i];
    if (a.stress_unit != b.stress_unit || a.time_unit != b.time_unit)
      throw Error(
          fmt::format("{} is in {} / {}, {} in {} / {}: runs to compare need the same "
                      "units",
                      a.file, a.stress_unit, a.time_unit, b.file, b.stress_unit, b.time_unit));
    if (!same(a.p0, b.p0) || !same(a.period, b.period))
      throw Error(
          fmt::format("{} has P0 = {}, period {}; {} has P0 = {}, period {}: the "
                      "calibration compares runs of one loading shape",
                      a.file, a.p0, a.period, b.file, b.p0, b.period));
    for (std::size_t j = 0; j < i; ++j) {
      if (fs::path(runs[j].file).lexically_normal() == fs::path(b.file).lexically_normal())
        throw Error(fmt::format("{} is given twice", b.file));
      if (same(runs[j].amplitude, b.amplitude) && runs[j].sample_seed >= 0 &&
          runs[j].sample_seed == b.sample_seed)
        throw Error(fmt::format(
            "{} and {} have the same amplitude {} on the same sample (seed {}): give one of "
            "them, or runs of other samples (dem sweep --seeds) to form an ensemble",
            runs[j].file, b.file, b.amplitude, b.sample_seed));
    }
  }
  return runs;
}

}  // namespace shakedown::calibration
