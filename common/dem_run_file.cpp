#include "common/dem_run_file.hpp"

#include <fmt/format.h>

#include <cmath>
#include <string_view>

#include "common/error.hpp"

namespace shakedown::run_file {

void write_dem_run_meta(io::H5Writer& out, const DemRunMeta& m) {
  using I = std::int64_t;
  out.write_attributes(
      kMeta, {{"program", m.program},
              {"kind", std::string(kDemKind)},
              {"units", m.units},
              {"units_description", m.units_description},
              {"stress_unit", m.stress_unit},
              {"length_unit", m.length_unit},
              {"time_unit", m.time_unit},
              {"energy_unit", m.energy_unit},
              {"sign_convention", m.sign_convention},
              {"p0", m.p0},
              {"amplitude", m.amplitude},
              {"period", m.period},
              {"cycles_requested", m.cycles_requested},
              {"samples_per_cycle", m.samples_per_cycle},
              {"complete", static_cast<I>(m.complete)},
              {"collapsed", static_cast<I>(m.collapsed)},
              {"status", m.status},
              {"cycles_done", m.cycles_done},
              {"time_step", m.time_step},
              {"time_step_factor", m.time_step_factor},
              {"shortest_contact_period", m.shortest_contact_period},
              {"steps_per_cycle", m.steps_per_cycle},
              {"wall_seconds", m.wall_seconds},
              {"preparation_source", m.preparation_source},
              {"sample_seed", m.sample_seed},
              {"initial_packing_fraction", m.initial_packing_fraction},
              {"initial_coordination_number", m.initial_coordination_number},
              {"preparation_drift_per_period", m.preparation_drift_per_period},
              {"quasi_static_judged", static_cast<I>(m.quasi_static_judged)},
              {"quasi_static", static_cast<I>(m.quasi_static)},
              {"quasi_static_summary", m.quasi_static_summary},
              {"quasi_static_median_phase_lag", m.quasi_static_median_phase_lag},
              {"quasi_static_median_inertial_number", m.quasi_static_median_inertial_number},
              {"quasi_static_median_kinetic_ratio", m.quasi_static_median_kinetic_ratio},
              {"quasi_static_max_phase_lag", m.quasi_static_max_phase_lag},
              {"quasi_static_max_inertial_number", m.quasi_static_max_inertial_number}});
}

DemRunMeta read_dem_run_meta(const io::H5Reader& in) {
  const std::string& file = in.path();
  if (!in.has(kMeta))
    throw Error(
        fmt::format("{}: {} is missing: not a shakedown DEM run file (written by "
                    "`shakedown dem run` or `dem sweep`)",
                    file, kMeta));
  auto text = [&](const char* name) { return in.read_string_attribute(kMeta, name); };
  auto number = [&](const char* name) { return in.read_double_attribute(kMeta, name); };
  auto count = [&](const char* name) { return in.read_int_attribute(kMeta, name); };
  DemRunMeta m;
  if (in.has_attribute(kMeta, "kind") && text("kind") != kDemKind)
    throw Error(fmt::format("{}: /meta kind = \"{}\": not a DEM run file (wanted \"{}\")", file,
                            text("kind"), kDemKind));
  m.sign_convention = text("sign_convention");
  if (m.sign_convention.find("compression positive") == std::string::npos)
    throw Error(
        fmt::format("{}: /meta sign_convention = \"{}\": the DEM run files of this "
                    "project are compression positive",
                    file, m.sign_convention));
  if (!in.has_attribute(kMeta, "p0"))
    throw Error(
        fmt::format("{}: /meta has no attribute p0: the file was written by a "
                    "shakedown before 0.2, which kept the loading only in /meta/scene; "
                    "re-run the DEM with this version",
                    file));
  m.program = text("program");
  m.units = text("units");
  m.units_description = text("units_description");
  m.stress_unit = text("stress_unit");
  m.length_unit = text("length_unit");
  m.time_unit = text("time_unit");
  m.energy_unit = text("energy_unit");
  m.p0 = number("p0");
  m.amplitude = number("amplitude");
  m.period = number("period");
  m.cycles_requested = count("cycles_requested");
  m.samples_per_cycle = count("samples_per_cycle");
  if (!(std::isfinite(m.p0) && m.p0 > 0.0) || !(std::isfinite(m.amplitude) && m.amplitude >= 0.0) ||
      !(std::isfinite(m.period) && m.period > 0.0))
    throw Error(
        fmt::format("{}: /meta loading p0 = {}, amplitude = {}, period = {}: wanted P0 > "
                    "0, amplitude ≥ 0 and period > 0 (finite)",
                    file, m.p0, m.amplitude, m.period));
  m.complete = count("complete") != 0;
  m.collapsed = count("collapsed") != 0;
  m.status = text("status");
  m.cycles_done = count("cycles_done");
  m.wall_seconds = number("wall_seconds");
  m.time_step = number("time_step");
  m.time_step_factor = number("time_step_factor");
  m.shortest_contact_period = number("shortest_contact_period");
  m.steps_per_cycle = count("steps_per_cycle");
  m.preparation_source = text("preparation_source");
  m.sample_seed = in.has_attribute(kMeta, "sample_seed") ? count("sample_seed") : -1;
  m.initial_packing_fraction = number("initial_packing_fraction");
  m.initial_coordination_number = number("initial_coordination_number");
  m.preparation_drift_per_period = number("preparation_drift_per_period");
  m.quasi_static_judged = count("quasi_static_judged") != 0;
  m.quasi_static = count("quasi_static") != 0;
  m.quasi_static_summary = text("quasi_static_summary");
  m.quasi_static_median_phase_lag = number("quasi_static_median_phase_lag");
  m.quasi_static_median_inertial_number = number("quasi_static_median_inertial_number");
  m.quasi_static_median_kinetic_ratio = number("quasi_static_median_kinetic_ratio");
  m.quasi_static_max_phase_lag = number("quasi_static_max_phase_lag");
  m.quasi_static_max_inertial_number = number("quasi_static_max_inertial_number");
  return m;
}

}  // namespace shakedown::run_file
