#include "pipeline/converge_job.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <fmt/printf.h>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "common/plot.hpp"
#include "dem/io/run_files.hpp"
#include "pipeline/dem_run_job.hpp"
#include "pipeline/option_values.hpp"

namespace shakedown::pipeline {

namespace {

namespace fs = std::filesystem;

std::string run_name(double period, double factor) {
  return fmt::format("run_t0_{:g}_f_{:g}.h5", period, factor);
}

/// The measures of a study against the period, each over its value at the longest period
/// run, so the three share one axis.
void plot_convergence(const dem::ConvergenceStudy& study, const dem::Scene& scene,
                      const std::string& path, const Console& console) {
  std::vector<const dem::ConvergenceRow*> periods;
  for (const auto& r : study.rows)
    if (r.time_step_factor == scene.integration.time_step_factor) periods.push_back(&r);
  if (periods.empty()) return;
  const dem::ConvergenceRow& ref = *periods.back();
  plot::Figure f;
  f.title = fmt::format("Δσ = {:g}: measures after {} cycles against the loading period",
                        scene.loading.amplitude, scene.loading.cycles);
  f.x_label = fmt::format("loading period t0 [{}]", scene.time_unit());
  f.y_label = "value / value at the longest period [1]";
  f.log_x = true;
  plot::Series g{"gamma_K", {}, {}}, l{"Lambda (median of the last third)", {}, {}},
      e{"resilient strain (median of the last third)", {}, {}};
  for (const auto* r : periods) {
    g.x.push_back(r->period);
    g.y.push_back(r->gamma / ref.gamma);
    l.x.push_back(r->period);
    l.y.push_back(r->lambda / ref.lambda);
    e.x.push_back(r->period);
    e.y.push_back(r->resilient / ref.resilient);
  }
  f.series = {g, l, e};
  std::string why;
  if (!plot::render(f, path, &why)) console.tell("warning: no plot (" + why + ")");
}

void print_table(const dem::ConvergenceStudy& study, const Console& console) {
  console.print(fmt::sprintf("%10s %8s %7s %12s %9s %11s %9s %9s %9s %5s %5s %9s %8s", "period",
                             "factor", "cycles", "gamma_K", "Lambda", "resilient", "d_gamma",
                             "d_Lambda", "d_resil", "conv", "q-s", "lag", "wall_s"));
  for (const auto& r : study.rows)
    console.print(
        fmt::sprintf("%10.6g %8.4g %7d %12.6g %9.4g %11.5g %9.3g %9.3g %9.3g %5s %5s %9.3g %8.1f",
                     r.period, r.time_step_factor, r.result.cycles_done, r.gamma, r.lambda,
                     r.resilient, r.change_gamma, r.change_lambda, r.change_resilient,
                     r.converged ? "yes" : "no", r.result.quasi_static.quasi_static ? "yes" : "no",
                     r.result.quasi_static.median_phase_lag, r.result.wall_seconds));
}

}  // namespace

ConvergeOutcome run_converge(const dem::Scene& scene, const ConvergeJob& job,
                             const Console& console) {
  require(std::isfinite(job.amplitude) && job.amplitude > 0.0 && job.amplitude <= 100.0,
          fmt::format("--amplitude {} is out of range: allowed > 0 … 100 (a zero load has no "
                      "loop to converge)",
                      job.amplitude));
  dem::ConvergenceOptions options;
  options.amplitude = job.amplitude;
  options.cycles = job.cycles;
  options.tolerance = job.tolerance;
  options.lambda_floor = job.lambda_floor;
  options.max_doublings = job.max_doublings;
  if (!job.time_step_factors.empty())
    options.time_step_factors =
        parse_numbers(job.time_step_factors, "--time-step-factors", 1e-6,
                      dem::stable_time_step_factor(scene.integration.integrator), "0.05,0.025");
  // The folder's parents are made only once every option is known to be good.
  const std::string folder = job.folder.empty() ? "converge" : job.folder;
  io::prepare_output_folder(folder);
  io::OutputPlan plan;
  plan.input(scene.source);
  plan.input(scene.preparation.from_file);
  plan.folder(folder);
  options.jobs =
      job.jobs > 0 ? job.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  options.interrupt = console.interrupt;
  const auto in_folder = [&](const std::string& name) {
    return (fs::path(folder) / name).string();
  };
  plan.file(in_folder("packing.h5"), false);
  std::vector<double> factors = options.time_step_factors;
  factors.push_back(scene.integration.time_step_factor);
  for (int k = 0; k <= job.max_doublings; ++k)
    for (double f : factors)
      plan.file(in_folder(run_name(std::ldexp(scene.loading.period, k), f)), false);
  for (const char* name : {"converge.csv", "converge.svg", "converge.svg.gp", "converge.svg.log"})
    plan.file(in_folder(name), false);
  plan.claim();
  const dem::Packing packing = prepare_sample(scene, console);
  fs::create_directories(folder);  // only once the input is known to be good
  if (packing.report.source == "prepared")
    dem::save_packing(in_folder("packing.h5"), packing, scene);
  console.tell(fmt::sprintf(
      "convergence at Δσ = %g over %d cycles, periods %g × 2^0…%d, tolerance %g, %d runs at a "
      "time",
      job.amplitude, job.cycles, scene.loading.period, job.max_doublings, job.tolerance,
      options.jobs));
  options.progress = [&](double period, const dem::CycleProgress& p) {
    console.update(fmt::format("period {:g}: {}", period, cycle_progress_line(p)));
  };
  options.on_run = [&](const dem::Scene& s, const dem::RunResult& r) {
    dem::write_run(in_folder(run_name(s.loading.period, s.integration.time_step_factor)), s, r);
  };
  ConvergeOutcome outcome;
  outcome.study = dem::run_convergence(scene, packing, options);
  console.done();
  const dem::ConvergenceStudy& study = outcome.study;
  outcome.table = in_folder("converge.csv");
  io::write_csv(outcome.table, study.table(scene.time_unit()));
  dem::Scene plotted = scene;
  plotted.loading.amplitude = job.amplitude;
  plotted.loading.cycles = job.cycles;
  plot_convergence(study, plotted, in_folder("converge.svg"), console);
  print_table(study, console);
  if (study.interrupted) {
    console.tell("the study was interrupted; wrote " + outcome.table);
    outcome.exit_status = console.interrupted() ? 130 : 1;
    return outcome;
  }
  const std::string unit = scene.time_unit();
  if (std::isnan(study.converged_period)) {
    console.tell(fmt::sprintf(
        "not converged up to period %g: raise --max-doublings or --tolerance; wrote %s",
        study.rows.back().period, outcome.table));
    outcome.exit_status = 1;
    return outcome;
  }
  console.print(fmt::sprintf(
      "smallest converged period: %g %s (measures within %g of those at twice the period)",
      study.converged_period, unit, job.tolerance));
  if (std::isnan(study.quasi_static_period))
    console.print(fmt::sprintf("no converged period up to %g %s passes the quasi-static criterion",
                               study.rows.back().period, unit));
  else
    console.print(
        fmt::sprintf("smallest quasi-static period: %g %s (converged and passing the criterion)",
                     study.quasi_static_period, unit));
  console.tell(
      fmt::format("wrote {}, {}/converge.svg and one run file per row", outcome.table, folder));
  return outcome;
}

}  // namespace shakedown::pipeline
