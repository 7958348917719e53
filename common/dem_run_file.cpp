#include "common/dem_run_file.hpp"

#include <fmt/format.h>

#include <cmath>
#include <initializer_list>
#include <string_view>
#include <utility>
#include <vector>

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

namespace {

enum class Bound { finite, positive, non_negative, fraction, nan_or_finite };

const char* bound_text(Bound b) {
  switch (b) {
    case Bound::positive:
      return "a finite number > 0";
    case Bound::non_negative:
      return "a finite number ≥ 0";
    case Bound::fraction:
      return "a fraction in [0, 1]";
    case Bound::nan_or_finite:
      return "a finite number or NaN (undefined)";
    default:
      return "a finite number";
  }
}

bool within(Bound b, double v) {
  switch (b) {
    case Bound::positive:
      return std::isfinite(v) && v > 0.0;
    case Bound::non_negative:
      return std::isfinite(v) && v >= 0.0;
    case Bound::fraction:
      return v >= 0.0 && v <= 1.0;
    case Bound::nan_or_finite:
      return !std::isinf(v);
    default:
      return std::isfinite(v);
  }
}

void check_columns(const Table& table, const char* group,
                   std::initializer_list<std::pair<const char*, Bound>> columns,
                   const std::string& file) {
  for (const auto& [name, bound] : columns) {
    if (!table.has_column(name)) continue;
    const std::vector<double>& values = table.values(name);
    for (std::size_t i = 0; i < values.size(); ++i)
      if (!within(bound, values[i]))
        throw Error(fmt::format(
            "{}: {}/{} row {} {} (wanted {}): the file is damaged", file, group, name, i,
            std::isfinite(values[i]) ? fmt::format("= {}", values[i])
                                     : fmt::format("is not finite ({})", values[i]),
            bound_text(bound)));
  }
}

void check_increasing(const Table& table, const char* group, const char* name,
                      const std::string& file) {
  if (!table.has_column(name)) return;
  const std::vector<double>& values = table.values(name);
  for (std::size_t i = 1; i < values.size(); ++i)
    if (!(values[i] > values[i - 1]))
      throw Error(
          fmt::format("{}: {}/{} row {} = {} does not increase (row {} = {}): the file is "
                      "damaged",
                      file, group, name, i, values[i], i - 1, values[i - 1]));
}

}  // namespace

void check_run_tables(const Table& cycles, const Table& history, const std::string& file) {
  check_columns(cycles, kCycles,
                {{"t_end", Bound::positive},
                 {"gamma", Bound::finite},
                 {"dgamma_dN", Bound::finite},
                 {"eps_v", Bound::finite},
                 {"deps_v_dN", Bound::finite},
                 {"resilient_strain", Bound::non_negative},
                 {"resilient_modulus", Bound::nan_or_finite},
                 {"loop_dissipation", Bound::finite},
                 {"loop_dissipation_total", Bound::finite},
                 {"loading_work", Bound::finite},
                 {"Lambda", Bound::nan_or_finite},
                 {"sliding_fraction_max", Bound::fraction}},
                file);
  check_increasing(cycles, kCycles, "t_end", file);
  if (cycles.has_column("cycle")) {
    const std::vector<double>& n = cycles.values("cycle");
    for (std::size_t i = 0; i < n.size(); ++i)
      if (n[i] != static_cast<double>(i + 1))
        throw Error(fmt::format("{}: {}/cycle row {} = {}, wanted {}: the file is damaged", file,
                                kCycles, i, n[i], i + 1));
  }
  if (cycles.has_column("resilient_modulus") && cycles.has_column("resilient_strain")) {
    const std::vector<double>& modulus = cycles.values("resilient_modulus");
    const std::vector<double>& strain = cycles.values("resilient_strain");
    for (std::size_t i = 0; i < modulus.size(); ++i)
      if (std::isnan(modulus[i]) ? strain[i] != 0.0 : modulus[i] < 0.0)
        throw Error(
            fmt::format("{}: {}/resilient_modulus row {} = {} with resilient_strain {}: "
                        "wanted ≥ 0, NaN only where the resilient strain is 0: the file "
                        "is damaged",
                        file, kCycles, i, modulus[i], strain[i]));
  }
  check_columns(history, kHistory,
                {{"t", Bound::non_negative},
                 {"sigma1", Bound::positive},
                 {"sigma2", Bound::positive},
                 {"q", Bound::finite},
                 {"gamma", Bound::finite},
                 {"eps_v", Bound::finite}},
                file);
  check_increasing(history, kHistory, "t", file);
}

}  // namespace shakedown::run_file
