#pragma once
/// @file
/// `shakedown dem report SWEEP_DIR [-o REPORT_DIR]` and `dem sweep … --report`: the DEM
/// sweep's own report (pipeline/sweep_report.hpp), written into `<SWEEP_DIR>/report/` unless
/// told otherwise.

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace shakedown::cli {

/// Adds `report` to the `dem` subcommand.
void add_dem_report_command(CLI::App& dem);

/// `dem sweep … --report`: runs `sweep` (the sweep command), with the report of `folder`
/// (the sweep's -o) written into `<folder>/report/` after it when `report` is set. The report
/// folder is checked before the sweep starts (a name that holds something else fails in a
/// second, not after the runs). No report is written by a shard (`shard`: the sweep's
/// --shard; its --merge writes it), by an MPI rank but rank 0, or after an interrupt.
void sweep_with_report(bool report, const std::string& folder, bool shard,
                       const std::function<void()>& sweep);

}  // namespace shakedown::cli
