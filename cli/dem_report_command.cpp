// `shakedown dem report`: the report of a finished DEM sweep folder, and its form after a
// sweep (`dem sweep --report`).
#include "cli/dem_report_command.hpp"

#include <cstdio>
#include <cstdlib>
#include <memory>

#include <fmt/format.h>

#include "cli/commands.hpp"
#include "common/error.hpp"
#include "pipeline/sweep_job.hpp"
#include "pipeline/sweep_report.hpp"

namespace shakedown::cli {

namespace {

/// This process's rank as the MPI launcher gives it (Open MPI's mpirun, PMI launchers); 0
/// without one.
int launcher_rank() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMI_RANK"})
    if (const char* value = std::getenv(name)) return std::atoi(value);
  return 0;
}

void print_files(const calibration::SweepReportFiles& files) {
  // What went to stdout before (a sweep's onsets) comes before these lines in a shared log.
  std::fflush(stdout);
  for (const std::string& w : files.warnings)
    std::fprintf(stderr, "shakedown dem: warning: %s\n", w.c_str());
  std::fprintf(stderr,
               "shakedown dem: wrote the sweep report %s (and report.md, report.json, %zu plots)\n",
               files.html.c_str(), files.plots.size());
}

void report_command(const std::string& sweep_folder, const std::string& output) {
  const std::string out =
      output.empty() ? pipeline::default_sweep_report_folder(sweep_folder) : output;
  const calibration::SweepReportFiles files =
      pipeline::write_sweep_report_folder(sweep_folder, out, command_line());
  std::printf("%s\n", files.answer.c_str());
  print_files(files);
}

}  // namespace

void add_dem_report_command(CLI::App& dem) {
  struct Options {
    std::string sweep_folder, output;
  };
  auto options = std::make_shared<Options>();
  auto* report = dem.add_subcommand(
      "report", "write the report of a finished sweep folder (onsets, γ_N, rates, Λ, n_s, arctan)");
  report->add_option("sweep", options->sweep_folder, "the folder `dem sweep -o` wrote")->required();
  report->add_option("-o,--output", options->output,
                     "report folder (default: <sweep>/report; replaces only an earlier sweep "
                     "report or an empty folder)");
  report->callback([options] { report_command(options->sweep_folder, options->output); });
}

void sweep_with_report(bool report, const std::string& folder, bool shard,
                       const std::function<void()>& sweep) {
  const std::string out = pipeline::default_sweep_report_folder(folder);
  // Every rank checks (a read-only check), so that all of them refuse a bad name alike.
  if (report && !shard) pipeline::check_sweep_report_folder(folder, out);
  sweep();
  if (!report) return;
  if (shard) {
    std::fprintf(stderr,
                 "shakedown dem: --report: a shard writes no summary; the --merge of the shards "
                 "(with --report) writes the report\n");
    return;
  }
  if (pipeline::started_by_mpi_launcher() && launcher_rank() != 0) return;
  if (g_interrupted) {
    std::fprintf(stderr,
                 "shakedown dem: interrupted: no report; `shakedown dem report %s` writes it once "
                 "the sweep is finished\n",
                 folder.c_str());
    return;
  }
  try {
    print_files(pipeline::write_sweep_report_folder(folder, out, command_line()));
  } catch (const Error& e) {
    throw Error(fmt::format(
        "the sweep's runs and tables are written, but its report could not be: {} (`shakedown "
        "dem report {}` tries again)",
        e.what(), folder));
  }
}

}  // namespace shakedown::cli
