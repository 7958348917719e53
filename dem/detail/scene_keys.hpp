#pragma once
/// @file
/// The key table of a scene file: one list of keys (table, name, meaning, allowed range,
/// dimension) that the reader (dem/scene/scene_read.cpp), the validator
/// (dem/scene/scene_validate.cpp), the TOML writer (dem/scene/scene_toml.cpp) and the key reference
/// (dem/scene/scene_reference.cpp) all visit, so that each key is declared once. Internal to dem/:
/// the public surface is dem/scene/scene.hpp.

#include <fmt/format.h>

#include <array>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>

#include "common/number_format.hpp"
#include "common/toml_input.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem::detail {

/// How a key's reduced-unit default becomes its default in SI (units = "SI"): multiplied by
/// the named combination of the scales λ, ρ, k_n. The three `*_scale` keys are the scales.
enum class Dim {
  none,
  length_scale,
  density_scale,
  stress_scale,
  stress,  // k_n
  time,    // t_s = λ √(ρ/k_n)
  rate,    // 1/t_s
  rate2,   // 1/t_s²
  mass,    // ρ λ² (2D: per unit thickness)
};

/// Whether `dim` marks one of the three scales λ, ρ, k_n (fixed at 1 in reduced units).
inline bool is_scale(Dim dim) {
  return dim == Dim::length_scale || dim == Dim::density_scale || dim == Dim::stress_scale;
}

/// A key of the scene: its table ("" for the top level), its name in that table and what it
/// sets (for the key reference, scene_keys()).
struct Key {
  std::string_view table;
  std::string_view name;
  std::string_view meaning;
};

/// "table.name", or "name" for a top-level key: how messages and overrides name a key.
inline std::string full_name(Key key) {
  return key.table.empty() ? std::string(key.name) : fmt::format("{}.{}", key.table, key.name);
}

/// Allowed interval of a numeric key (common/toml_input.hpp) and its dimension.
struct Bounds : input::Bounds {
  Dim dim = Dim::none;
};

/// The interval constructors of common/toml_input.hpp, with the key's dimension.
inline Bounds with_dim(input::Bounds range, Dim dim) {
  Bounds b;
  static_cast<input::Bounds&>(b) = std::move(range);
  b.dim = dim;
  return b;
}
inline Bounds closed(double lo, double hi, Dim dim = Dim::none) {
  return with_dim(input::closed(lo, hi), dim);
}
inline Bounds at_least(double lo, Dim dim = Dim::none) {
  return with_dim(input::at_least(lo), dim);
}
inline Bounds above(double lo, Dim dim = Dim::none) {
  return with_dim(input::above(lo), dim);
}
inline Bounds above_up_to(double lo, double hi, Dim dim = Dim::none) {
  return with_dim(input::above_up_to(lo, hi), dim);
}

/// Throws the input layer's out-of-range Error for `key` ("source: key = value is out of
/// range: allowed …").
[[noreturn]] inline void throw_out_of_range(std::string_view source, Key key,
                                            std::string_view value, const Bounds& b) {
  input::throw_out_of_range(source, full_name(key), value, b);
}

// ---- enumerations ---------------------------------------------------------------------------

/// An enumerator and its name in a scene file.
template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

inline constexpr std::array<EnumName<UnitSystem>, 2> kUnitNames{
    {{UnitSystem::reduced, "reduced"}, {UnitSystem::si, "SI"}}};
inline constexpr std::array<EnumName<NormalLaw>, 2> kNormalLawNames{
    {{NormalLaw::overlap_area, "overlap_area"}, {NormalLaw::linear, "linear"}}};
inline constexpr std::array<EnumName<IntegratorKind>, 2> kIntegratorNames{
    {{IntegratorKind::gear5, "gear5"}, {IntegratorKind::velocity_verlet, "velocity_verlet"}}};

/// The names of every enumerator of a scene's enumeration (overloads picked by a dummy value).
inline std::span<const EnumName<UnitSystem>> enum_names(UnitSystem) {
  return kUnitNames;
}
inline std::span<const EnumName<NormalLaw>> enum_names(NormalLaw) {
  return kNormalLawNames;
}
inline std::span<const EnumName<IntegratorKind>> enum_names(IntegratorKind) {
  return kIntegratorNames;
}

/// The file name of `value`, nullopt for a value that is no enumerator (a scene built in code).
template <class E>
std::optional<std::string_view> name_of(E value) {
  for (const auto& entry : enum_names(E{}))
    if (entry.value == value) return entry.name;
  return std::nullopt;
}

/// The names of an enumeration, quoted and comma-separated, for messages.
template <class E>
std::string allowed_names(E) {
  std::string text;
  for (const auto& entry : enum_names(E{}))
    text += fmt::format("{}\"{}\"", text.empty() ? "" : ", ", entry.name);
  return text;
}

/// stable_time_step_factor(), NaN for an invalid integrator (validate() then names the key).
inline double stable_factor_or_nan(IntegratorKind integrator) {
  if (!name_of(integrator)) return std::numeric_limits<double>::quiet_NaN();
  return stable_time_step_factor(integrator);
}

// ---- the list of keys: one place for reading, scaling, validating and writing ---------------

/// The keys of [grains], for for_each_key.
template <class Spec, class Visitor>
void for_each_grains_key(Spec& g, Visitor& visit) {
  visit(Key{"grains", "count", "number of disks"}, g.count, closed(2, 10'000'000));
  visit(Key{"grains", "mean_radius", "mean disk radius λ (a scale: 1 in reduced units)"},
        g.mean_radius, above(0, Dim::length_scale));
  visit(Key{"grains", "radius_std_fraction",
            "standard deviation of the Gaussian radii, as a fraction of λ"},
        g.radius_std_fraction, closed(0, 0.5));
  visit(Key{"grains", "truncation_sigmas",
            "radii drawn outside mean ± this many standard deviations are drawn again; "
            "radius_std_fraction × truncation_sigmas < 0.95"},
        g.truncation_sigmas, closed(0.5, 5));
  visit(Key{"grains", "density",
            "grain density ρ (a scale: 1 in reduced units; 2D mass per unit thickness ρ π r²)"},
        g.density, above(0, Dim::density_scale));
  visit(Key{"grains", "seed", "random seed of the radii and the placement"}, g.seed, Bounds{});
}

/// The keys of [contact] (k_n before k_t, whose bound it sets), for for_each_key.
template <class Spec, class Visitor>
void for_each_contact_key(Spec& c, Visitor& visit) {
  visit(Key{"contact", "normal_law",
            "\"overlap_area\": f_n = k_n A/(d_i + d_j), A the lens area; \"linear\": f_n = k_n δ"},
        c.normal_law, Bounds{});
  visit(Key{"contact", "k_n", "normal stiffness (a scale: 1 in reduced units)"}, c.k_n,
        above(0, Dim::stress_scale));
  Bounds k_t = closed(0, 10 * c.k_n, Dim::stress);
  k_t.note = fmt::format("upper bound k_n·10 with k_n = {}", number_text(c.k_n));
  visit(Key{"contact", "k_t", "tangential spring stiffness (0: no friction)"}, c.k_t, k_t);
  visit(Key{"contact", "friction", "Coulomb coefficient μ: |f_t| ≤ μ f_n with the elastic f_n"},
        c.friction, closed(0, 10));
  visit(Key{"contact", "damping_rate",
            "ν = 1/t_r: viscous force −ν m_ij v_c on the relative contact velocity; ν dt ≤ 0.1 is "
            "also required"},
        c.damping_rate, at_least(0, Dim::rate));
  visit(Key{"contact", "allow_attraction",
            "false: the total normal force (elastic + viscous) is clipped at 0, so an opening "
            "contact never pulls"},
        c.allow_attraction, Bounds{});
}

/// The keys of [walls], for for_each_key.
template <class Spec, class Visitor>
void for_each_walls_key(Spec& w, Visitor& visit) {
  visit(Key{"walls", "mass", "mass of each moving wall; 0: √N × the mean disk mass"}, w.mass,
        at_least(0, Dim::mass));
  visit(Key{"walls", "damping_rate", "extra viscous damping of the wall velocity"}, w.damping_rate,
        at_least(0, Dim::rate));
}

/// The keys of [preparation], for for_each_key.
template <class Spec, class Visitor>
void for_each_preparation_key(Spec& p, Visitor& visit) {
  visit(Key{"preparation", "from_file",
            "start from a packing saved by `dem prepare` (HDF5); \"\": prepare one"},
        p.from_file, Bounds{});
  visit(Key{"preparation", "initial_packing_fraction",
            "packing fraction of the random placement box"},
        p.initial_packing_fraction, closed(0.05, 0.6));
  visit(Key{"preparation", "g0", "strength g0 of the central field g (x_cm − x_i)"}, p.g0,
        at_least(0, Dim::rate2));
  visit(Key{"preparation", "gf_over_g0",
            "peak of the field's modulation between t0 and 2 t0, g_f / g0"},
        p.gf_over_g0, at_least(1));
  visit(Key{"preparation", "field_period", "t0 of the field's modulation"}, p.field_period,
        above(0, Dim::time));
  visit(Key{"preparation", "rest_kinetic_energy",
            "\"at rest\": kinetic energy per disk / (P0 λ²) below this"},
        p.rest_kinetic_energy, above(0));
  visit(Key{"preparation", "stress_tolerance",
            "equilibrium: the internal (Love–Weber) stress within this fraction of P0"},
        p.stress_tolerance, above_up_to(0, 1));
  visit(Key{"preparation", "max_time", "give up the preparation after this time"}, p.max_time,
        above(0, Dim::time));
  visit(Key{"preparation", "max_drift",
            "settle until the strain drifts by less than this per loading period (docs/dem.md "
            "\"Settling\"); 0: no settling"},
        p.max_drift, closed(0, 1));
  visit(Key{"preparation", "settle_damping_rate",
            "background damping ν_s while settling (never in a run)"},
        p.settle_damping_rate, above(0, Dim::rate));
}

/// The keys of [loading], for for_each_key.
template <class Spec, class Visitor>
void for_each_loading_key(Spec& l, Visitor& visit) {
  visit(Key{"loading", "p0", "confining pressure P0"}, l.p0, above(0, Dim::stress));
  visit(Key{"loading", "amplitude", "Δσ: σ_1 = P0, σ_2 = P0 [1 + (Δσ/2)(1 − cos 2πt/t0)]"},
        l.amplitude, closed(0, 100));
  visit(Key{"loading", "period", "load period t0"}, l.period, above(0, Dim::time));
  visit(Key{"loading", "cycles", "number of load cycles"}, l.cycles, closed(0, 10'000'000));
  visit(Key{"loading", "collapse_strain",
            "a run stops as incremental collapse when |γ| or |ε_v| exceeds this"},
        l.collapse_strain, above_up_to(0, 1));
}

/// The keys of [integration] (the integrator before time_step_factor, whose bound it sets), for
/// for_each_key.
template <class Spec, class Visitor>
void for_each_integration_key(Spec& i, Visitor& visit) {
  visit(
      Key{"integration", "integrator",
          "\"velocity_verlet\", or \"gear5\" (Gear's 5th-order predictor–corrector, the paper's)"},
      i.integrator, Bounds{});
  Bounds dt = above_up_to(0, stable_factor_or_nan(i.integrator));
  dt.note = fmt::format("upper bound: stability limit of integrator {}",
                        name_of(i.integrator).value_or("?"));
  visit(Key{"integration", "time_step_factor",
            "dt / the shortest contact period (docs/dem.md \"The time step\")"},
        i.time_step_factor, dt);
  visit(Key{"integration", "skin", "Verlet-list skin / λ"}, i.skin, closed(0.01, 2));
  visit(Key{"integration", "threads",
            "OpenMP threads of one run (results are bit-identical for any count)"},
        i.threads, closed(1, 256));
}

/// The keys of [output], for for_each_key.
template <class Spec, class Visitor>
void for_each_output_key(Spec& o, Visitor& visit) {
  visit(Key{"output", "samples_per_cycle", "/history rows per load cycle"}, o.samples_per_cycle,
        closed(4, 100'000));
  visit(Key{"output", "snapshot_every_cycles", "write /snapshots every that many cycles; 0: none"},
        o.snapshot_every_cycles, closed(0, 10'000'000));
  visit(
      Key{"output", "energy_ledger", "track the energy ledger (its /history and /cycles columns)"},
      o.energy_ledger, Bounds{});
  visit(Key{"output", "progress_seconds",
            "interval of the plain progress lines when not on a terminal"},
        o.progress_seconds, above(0));
  visit(Key{"output", "checkpoint_every_cycles",
            "`dem run` and `dem sweep` write a checkpoint every that many cycles for `--resume`; "
            "0: none (not compared on `--resume`)"},
        o.checkpoint_every_cycles, closed(0, 10'000'000));
  visit(Key{"output", "paraview",
            "also write the snapshots as VTU + PVD in `<run>_paraview/` (needs "
            "snapshot_every_cycles ≥ 1; not compared on `--resume`)"},
        o.paraview, Bounds{});
}

/// Calls `visit(key, field, bounds)` for every key of the scene, in the order they are
/// written. `S` is Scene or const Scene. Bounds that depend on other keys (k_t, time step)
/// are computed from the scene's current values, so the visit order matters: k_n before
/// k_t, integrator before time_step_factor.
template <class S, class Visitor>
void for_each_key(S& s, Visitor&& visit) {
  visit(Key{"", "units",
            "unit system: \"reduced\" (λ = ρ = k_n = 1, times in t_s = λ √(ρ/k_n)) or \"SI\" (m, "
            "kg, s, Pa; forces per unit thickness)"},
        s.units, Bounds{});
  for_each_grains_key(s.grains, visit);
  for_each_contact_key(s.contact, visit);
  for_each_walls_key(s.walls, visit);
  for_each_preparation_key(s.preparation, visit);
  for_each_loading_key(s.loading, visit);
  for_each_integration_key(s.integration, visit);
  for_each_output_key(s.output, visit);
}

/// `text` as a TOML basic string: quoted, with quotes, backslashes and control characters
/// escaped.
inline std::string toml_string(std::string_view text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto byte = static_cast<unsigned char>(ch);
    if (ch == '"') {
      out += "\\\"";
    } else if (ch == '\\') {
      out += "\\\\";
    } else if (byte < 0x20 || byte == 0x7f) {
      out += fmt::format("\\u{:04X}", byte);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

}  // namespace shakedown::dem::detail
