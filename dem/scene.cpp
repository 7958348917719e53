#include "dem/scene.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <span>
#include <sstream>
#include <string_view>
#include <type_traits>
#include <utility>

#include "common/error.hpp"
#include "common/key_reference.hpp"
#include "common/number_format.hpp"
#include "common/toml_input.hpp"

namespace shakedown::dem {

namespace {

// Stability limits, as the fraction dt / T of the shortest contact period T = 2π/ω, of an
// undamped harmonic contact x'' = −ω² x. The constants returned are 0.9 × the true limit,
// rounded down to 3 significant digits.
//
// Velocity Verlet: |trace| of the amplification matrix ≤ 2 gives ω dt ≤ 2 exactly, so the
// true limit is 1/π = 0.31831; 0.9 × = 0.28648.
constexpr double kVerletStableFactor = 0.286;
// Gear's fifth-order predictor–corrector (6-value Nordsieck vector, Pascal predictor,
// corrector {3/20, 251/360, 1, 11/18, 1/6, 1/60}): found numerically from the eigenvalues of
// the 6×6 amplification matrix (Eigen, long double, scan in ω dt with step 1e-3 and bisection).
// A parasitic root leaves the unit circle at ω dt = 0.840168, a true limit of 0.133717;
// 0.9 × = 0.120345. Caveats (see tests/test_scene.cpp):
//  * the principal root is weakly anti-damped at every step, |λ| − 1 ≈ 0.073 (ω dt)^8, so an
//    undamped contact gains amplitude slowly at any dt (×1.9 in 10^5 steps at factor 0.05);
//    the contact damping ν has to outweigh it, which it does for the paper's parameters;
//  * with a velocity-proportional damping force the boundary moves in: damping ratio
//    ζ = 0.05 → factor 0.104, ζ = 0.3 → 0.040, and ν dt ≳ 0.16 is unstable at any ω.
//    This depends on ω and ν together, so only the run setup (which knows ω) can check it.
constexpr double kGear5StableFactor = 0.120;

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

bool is_scale(Dim dim) {
  return dim == Dim::length_scale || dim == Dim::density_scale || dim == Dim::stress_scale;
}

/// A key of the scene: its table ("" for the top level), its name in that table and what it
/// sets (for the key reference, scene_keys()).
struct Key {
  std::string_view table;
  std::string_view name;
  std::string_view meaning;
};

std::string full_name(Key key) {
  return key.table.empty() ? std::string(key.name) : fmt::format("{}.{}", key.table, key.name);
}

/// Allowed interval of a numeric key (common/toml_input.hpp) and its dimension.
struct Bounds : input::Bounds {
  Dim dim = Dim::none;
};

Bounds with_dim(input::Bounds range, Dim dim) {
  Bounds b;
  static_cast<input::Bounds&>(b) = std::move(range);
  b.dim = dim;
  return b;
}
Bounds closed(double lo, double hi, Dim dim = Dim::none) {
  return with_dim(input::closed(lo, hi), dim);
}
Bounds at_least(double lo, Dim dim = Dim::none) {
  return with_dim(input::at_least(lo), dim);
}
Bounds above(double lo, Dim dim = Dim::none) {
  return with_dim(input::above(lo), dim);
}
Bounds above_up_to(double lo, double hi, Dim dim = Dim::none) {
  return with_dim(input::above_up_to(lo, hi), dim);
}

using input::range_text;

[[noreturn]] void throw_out_of_range(std::string_view source, Key key, std::string_view value,
                                     const Bounds& b) {
  input::throw_out_of_range(source, full_name(key), value, b);
}

// ---- enumerations ---------------------------------------------------------------------------

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

constexpr std::array<EnumName<UnitSystem>, 2> kUnitNames{
    {{UnitSystem::reduced, "reduced"}, {UnitSystem::si, "SI"}}};
constexpr std::array<EnumName<NormalLaw>, 2> kNormalLawNames{
    {{NormalLaw::overlap_area, "overlap_area"}, {NormalLaw::linear, "linear"}}};
constexpr std::array<EnumName<IntegratorKind>, 2> kIntegratorNames{
    {{IntegratorKind::gear5, "gear5"}, {IntegratorKind::velocity_verlet, "velocity_verlet"}}};

std::span<const EnumName<UnitSystem>> enum_names(UnitSystem) {
  return kUnitNames;
}
std::span<const EnumName<NormalLaw>> enum_names(NormalLaw) {
  return kNormalLawNames;
}
std::span<const EnumName<IntegratorKind>> enum_names(IntegratorKind) {
  return kIntegratorNames;
}

template <class E>
std::optional<std::string_view> name_of(E value) {
  for (const auto& entry : enum_names(E{}))
    if (entry.value == value) return entry.name;
  return std::nullopt;
}

template <class E>
std::string allowed_names(E) {
  std::string text;
  for (const auto& entry : enum_names(E{}))
    text += fmt::format("{}\"{}\"", text.empty() ? "" : ", ", entry.name);
  return text;
}

double stable_factor_or_nan(IntegratorKind integrator) {
  if (!name_of(integrator)) return std::numeric_limits<double>::quiet_NaN();
  return stable_time_step_factor(integrator);
}

// ---- the list of keys: one place for reading, scaling, validating and writing ---------------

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

  auto& g = s.grains;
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

  auto& c = s.contact;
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

  auto& w = s.walls;
  visit(Key{"walls", "mass", "mass of each moving wall; 0: √N × the mean disk mass"}, w.mass,
        at_least(0, Dim::mass));
  visit(Key{"walls", "damping_rate", "extra viscous damping of the wall velocity"}, w.damping_rate,
        at_least(0, Dim::rate));

  auto& p = s.preparation;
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

  auto& l = s.loading;
  visit(Key{"loading", "p0", "confining pressure P0"}, l.p0, above(0, Dim::stress));
  visit(Key{"loading", "amplitude", "Δσ: σ_1 = P0, σ_2 = P0 [1 + (Δσ/2)(1 − cos 2πt/t0)]"},
        l.amplitude, closed(0, 100));
  visit(Key{"loading", "period", "load period t0"}, l.period, above(0, Dim::time));
  visit(Key{"loading", "cycles", "number of load cycles"}, l.cycles, closed(0, 10'000'000));
  visit(Key{"loading", "collapse_strain",
            "a run stops as incremental collapse when |γ| or |ε_v| exceeds this"},
        l.collapse_strain, above_up_to(0, 1));

  auto& i = s.integration;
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

  auto& o = s.output;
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

/// The allowed tables and keys, collected once from for_each_key.
struct Schema {
  struct Entry {
    std::string name;
    bool is_string = false;  // string or enum: an override may give it unquoted
  };
  std::vector<std::string> tables;                              // in file order
  std::map<std::string, std::vector<Entry>, std::less<>> keys;  // "" = top level

  static const Schema& get() {
    static const Schema schema = [] {
      Schema s;
      Scene dummy;
      for_each_key(dummy, [&s](Key key, const auto& field, const Bounds&) {
        using T = std::remove_cvref_t<decltype(field)>;
        const std::string table(key.table);
        if (!table.empty() && std::find(s.tables.begin(), s.tables.end(), table) == s.tables.end())
          s.tables.push_back(table);
        s.keys[table].push_back(
            {std::string(key.name), std::is_same_v<T, std::string> || std::is_enum_v<T>});
      });
      return s;
    }();
    return schema;
  }

  [[nodiscard]] bool has_table(std::string_view table) const {
    return std::find(tables.begin(), tables.end(), table) != tables.end();
  }
  [[nodiscard]] const Entry* find(std::string_view table, std::string_view name) const {
    const auto it = keys.find(table);
    if (it == keys.end()) return nullptr;
    for (const Entry& e : it->second)
      if (e.name == name) return &e;
    return nullptr;
  }
  [[nodiscard]] std::string key_list(std::string_view table) const {
    std::string text;
    for (const Entry& e : keys.find(table)->second)
      text += fmt::format("{}{}", text.empty() ? "" : ", ", e.name);
    return text;
  }
  [[nodiscard]] std::string table_list() const {
    std::string text;
    for (const std::string& t : tables) text += fmt::format("{}[{}]", text.empty() ? "" : ", ", t);
    return text;
  }
};

using input::suggestion;

std::vector<std::string> names_in(const std::vector<Schema::Entry>& entries) {
  std::vector<std::string> names;
  for (const auto& e : entries) names.push_back(e.name);
  return names;
}

// ---- reading --------------------------------------------------------------------------------

using input::found_phrase;
using input::position;

/// Rejects unknown tables and keys and sections that are not tables.
void check_structure(const toml::table& root, std::string_view source) {
  const Schema& schema = Schema::get();
  for (const auto& [key, node] : root) {
    const std::string_view name = key.str();
    if (schema.find("", name)) continue;  // top-level keys (units) are type-checked on reading
    if (!schema.has_table(name)) {
      std::vector<std::string> candidates = schema.tables;
      for (const auto& e : schema.keys.find("")->second) candidates.push_back(e.name);
      throw Error(
          fmt::format("{}: unknown {} {}; allowed: the top-level key {} and the tables {}{}",
                      position(source, key.source()), node.is_table() ? "table" : "top-level key",
                      node.is_table() ? fmt::format("[{}]", name) : std::string(name),
                      schema.key_list(""), schema.table_list(), suggestion(name, candidates)));
    }
    const toml::table* table = node.as_table();
    if (table == nullptr) {
      throw Error(fmt::format("{}: {} must be a table ([{}]), found {}",
                              position(source, key.source()), name, name, found_phrase(node)));
    }
    for (const auto& [sub_key, sub_node] : *table) {
      if (schema.find(name, sub_key.str())) continue;
      const auto& entries = schema.keys.find(name)->second;
      throw Error(fmt::format("{}: unknown key {}.{}; allowed keys of [{}]: {}{}",
                              position(source, sub_key.source()), name, sub_key.str(), name,
                              schema.key_list(name), suggestion(sub_key.str(), names_in(entries))));
    }
  }
}

/// Reads the keys present in a parsed table into a Scene, checking their TOML types.
class Reader {
 public:
  Reader(const toml::table& root, std::string_view source,
         const std::map<std::string, std::string>& overrides, bool only_units_and_scales)
      : root_(root),
        source_(source),
        overrides_(overrides),
        only_units_and_scales_(only_units_and_scales) {}

  template <class T>
  void operator()(Key key, T& field, const Bounds& bounds) {
    if (only_units_and_scales_ && !key.table.empty() && !is_scale(bounds.dim)) return;
    const toml::table* table = key.table.empty() ? &root_ : root_.get_as<toml::table>(key.table);
    if (table == nullptr) return;
    const toml::node* node = table->get(key.name);
    if (node == nullptr) return;
    read(key, *node, field, bounds);
  }

 private:
  [[noreturn]] void wrong_type(Key key, const toml::node& node, std::string_view expected) const {
    throw Error(fmt::format("{}: {} must be {}, found {}", where(key, node), full_name(key),
                            expected, found_phrase(node)));
  }

  // "file:line:column", or "file, override "k=v"" for a value that came from an override.
  [[nodiscard]] std::string where(Key key, const toml::node& node) const {
    const auto it = overrides_.find(full_name(key));
    if (it != overrides_.end()) return fmt::format("{}, override \"{}\"", source_, it->second);
    return position(source_, node.source());
  }

  void read(Key key, const toml::node& node, int& field, const Bounds& bounds) const {
    const auto* value = node.as_integer();
    if (value == nullptr) wrong_type(key, node, "an integer");
    // Checked here, before narrowing to int; validate() checks the same bounds again.
    const std::int64_t v = value->get();
    if (!bounds.contains(static_cast<double>(v)))
      throw_out_of_range(source_, key, std::to_string(v), bounds);
    field = static_cast<int>(v);
  }

  void read(Key key, const toml::node& node, std::uint64_t& field, const Bounds&) const {
    const auto* value = node.as_integer();
    if (value == nullptr) wrong_type(key, node, "a non-negative integer");
    if (value->get() < 0) {
      throw_out_of_range(source_, key, std::to_string(value->get()),
                         closed(0, static_cast<double>(std::numeric_limits<std::int64_t>::max())));
    }
    field = static_cast<std::uint64_t>(value->get());
  }

  void read(Key key, const toml::node& node, double& field, const Bounds&) const {
    if (const auto* v = node.as_floating_point())
      field = v->get();
    else if (const auto* i = node.as_integer())
      field = static_cast<double>(i->get());
    else
      wrong_type(key, node, "a number (integer or floating-point)");
  }

  void read(Key key, const toml::node& node, bool& field, const Bounds&) const {
    const auto* value = node.as_boolean();
    if (value == nullptr) wrong_type(key, node, "a boolean (true or false)");
    field = value->get();
  }

  void read(Key key, const toml::node& node, std::string& field, const Bounds&) const {
    const auto* value = node.as_string();
    if (value == nullptr) wrong_type(key, node, "a string");
    field = value->get();
  }

  template <class E>
  requires std::is_enum_v<E>
  void read(Key key, const toml::node& node, E& field, const Bounds&) const {
    const auto* value = node.as_string();
    if (value == nullptr)
      wrong_type(key, node, fmt::format("a string, one of {}", allowed_names(E{})));
    for (const auto& entry : enum_names(E{})) {
      if (entry.name == value->get()) {
        field = entry.value;
        return;
      }
    }
    throw Error(fmt::format("{}: {} = \"{}\" is not allowed: allowed values are {}",
                            where(key, node), full_name(key), value->get(), allowed_names(E{})));
  }

  const toml::table& root_;
  std::string_view source_;
  const std::map<std::string, std::string>& overrides_;
  bool only_units_and_scales_;
};

/// Multiplies every dimensional key by its scale: reduced-unit defaults → SI defaults.
void scale_defaults_to_si(Scene& s) {
  const double length = s.grains.mean_radius;
  const double stress = s.contact.k_n;
  const double time = s.time_scale();
  const double mass = s.grains.density * length * length;
  if (!(std::isfinite(time) && time > 0 && std::isfinite(mass) && mass > 0)) return;  // validate
  for_each_key(s, [&](Key, auto& field, const Bounds& bounds) {
    if constexpr (std::is_same_v<std::remove_cvref_t<decltype(field)>, double>) {
      switch (bounds.dim) {
        case Dim::stress:
          field *= stress;
          break;
        case Dim::time:
          field *= time;
          break;
        case Dim::rate:
          field /= time;
          break;
        case Dim::rate2:
          field /= time * time;
          break;
        case Dim::mass:
          field *= mass;
          break;
        default:
          break;
      }
    }
  });
}

/// The overrides' view of the schema (input::apply_overrides).
const input::OverrideSchema& override_schema() {
  static const input::OverrideSchema schema = [] {
    const Schema& s = Schema::get();
    input::OverrideSchema o;
    o.file_kind = "scene";
    o.example = "loading.cycles=5 or contact.normal_law=linear";
    o.tables = s.tables;
    for (const auto& [table, entries] : s.keys)
      for (const Schema::Entry& e : entries) o.keys.push_back({table, e.name, e.is_string, false});
    return o;
  }();
  return schema;
}

Scene convert(const toml::table& root, const std::string& source_name, std::string_view source,
              const std::map<std::string, std::string>& overrides) {
  check_structure(root, source);
  Scene scene;
  scene.source = source_name;

  // First the unit system and the three scales, which set the defaults of everything else.
  for_each_key(scene, Reader(root, source, overrides, true));
  if (scene.units == UnitSystem::si) {
    scene.grains.mean_radius = 1e-3;                             // 1 mm
    scene.grains.density = 2650;                                 // quartz, kg/m³
    scene.contact.k_n = 2e6;                                     // the paper's 2 MPa
    for_each_key(scene, Reader(root, source, overrides, true));  // the file's scales win
    scale_defaults_to_si(scene);
  }
  // Then every key the file gives (the scales again, harmlessly).
  for_each_key(scene, Reader(root, source, overrides, false));
  validate(scene);
  return scene;
}

// ---- validating -----------------------------------------------------------------------------

class Validator {
 public:
  explicit Validator(const Scene& scene)
      : scene_(scene), source_(scene.source.empty() ? "scene" : scene.source) {}

  void operator()(Key key, const double& value, const Bounds& bounds) const {
    if (is_scale(bounds.dim) && scene_.units == UnitSystem::reduced && value != 1.0) {
      throw Error(fmt::format(
          "{}: {} = {} is not allowed: units = \"reduced\" fixes {} = 1 (the unit of {}); use "
          "units = \"SI\" to give the scales grains.mean_radius [m], grains.density [kg/m³] and "
          "contact.k_n [Pa]",
          source_, full_name(key), number_text(value), full_name(key),
          bounds.dim == Dim::length_scale    ? "length"
          : bounds.dim == Dim::density_scale ? "density"
                                             : "stress"));
    }
    if (!std::isfinite(value)) {
      throw Error(fmt::format("{}: {} = {} is not a finite number: allowed {}", source_,
                              full_name(key), number_text(value), range_text(bounds)));
    }
    if (!bounds.contains(value)) throw_out_of_range(source_, key, number_text(value), bounds);
  }

  void operator()(Key key, const int& value, const Bounds& bounds) const {
    if (!bounds.contains(value)) throw_out_of_range(source_, key, std::to_string(value), bounds);
  }

  void operator()(Key key, const std::uint64_t& value, const Bounds&) const {
    // TOML integers are signed 64-bit: a larger seed could not be written to a scene file.
    constexpr auto max = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
    if (value > max) {
      throw Error(
          fmt::format("{}: {} = {} is out of range: allowed 0 … {} (TOML integers are "
                      "signed 64-bit)",
                      source_, full_name(key), value, max));
    }
  }

  void operator()(Key, const bool&, const Bounds&) const {}
  void operator()(Key, const std::string&, const Bounds&) const {}

  template <class E>
  requires std::is_enum_v<E>
  void operator()(Key key, const E& value, const Bounds&) const {
    if (!name_of(value)) {
      throw Error(fmt::format("{}: {} has an invalid value ({}): allowed values are {}", source_,
                              full_name(key), static_cast<long long>(value), allowed_names(E{})));
    }
  }

 private:
  const Scene& scene_;
  std::string source_;
};

// ---- writing --------------------------------------------------------------------------------

std::string toml_string(std::string_view text) {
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

class Writer {
 public:
  explicit Writer(const Scene& scene) : scene_(scene) {
    std::string source = scene.source.empty() ? "(built in code)" : scene.source;
    std::replace_if(
        source.begin(), source.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
    text_ = fmt::format(
        "# shakedown scene, resolved: every key, defaults filled in\n# source: {}\n", source);
  }

  void operator()(Key key, const double& value, const Bounds& bounds) {
    line(key, toml_number(value), unit_label(bounds.dim));
  }
  void operator()(Key key, const int& value, const Bounds&) {
    line(key, std::to_string(value), "");
  }
  void operator()(Key key, const std::uint64_t& value, const Bounds&) {
    line(key, std::to_string(value), "");
  }
  void operator()(Key key, const bool& value, const Bounds&) {
    line(key, value ? "true" : "false", "");
  }
  void operator()(Key key, const std::string& value, const Bounds&) {
    line(key, toml_string(value), "");
  }
  template <class E>
  requires std::is_enum_v<E>
  void operator()(Key key, const E& value, const Bounds&) {
    // An invalid enum value is written as its number, so that reading it back fails loudly.
    const auto name = name_of(value);
    line(key, name ? toml_string(*name) : std::to_string(static_cast<long long>(value)), "");
  }

  [[nodiscard]] std::string text() const { return text_; }

 private:
  void line(Key key, const std::string& value, const std::string& unit) {
    if (key.table != table_) {
      text_ += fmt::format("\n[{}]\n", key.table);
      table_ = key.table;
    }
    text_ += fmt::format("{} = {}", key.name, value);
    if (!unit.empty()) text_ += fmt::format("  # [{}]", unit);
    text_ += '\n';
  }

  [[nodiscard]] std::string unit_label(Dim dim) const {
    const bool si = scene_.units == UnitSystem::si;
    switch (dim) {
      case Dim::length_scale:
        return scene_.length_unit();
      case Dim::density_scale:
        return si ? "kg/m^3" : "rho";
      case Dim::stress_scale:
      case Dim::stress:
        return scene_.stress_unit();
      case Dim::time:
        return scene_.time_unit();
      case Dim::rate:
        return "1/" + scene_.time_unit();
      case Dim::rate2:
        return "1/" + scene_.time_unit() + "^2";
      case Dim::mass:
        return si ? "kg/m" : "rho*lambda^2";
      default:
        return "";
    }
  }

  const Scene& scene_;
  std::string text_;
  std::string_view table_;
};

// ---- the key reference ----------------------------------------------------------------------

/// One KeyDoc per key of a default scene: type, default, allowed range and dimension from the
/// visitor's own fields and bounds.
class Documenter {
 public:
  void operator()(Key key, const double& value, const Bounds& bounds) {
    std::string meaning(key.meaning);
    if (const std::string_view dim = dimension(bounds.dim); !dim.empty())
      meaning += fmt::format(" [{}]", dim);
    add(key, "number", toml_number(value), range_text(bounds), meaning);
  }
  void operator()(Key key, const int& value, const Bounds& bounds) {
    add(key, "integer", std::to_string(value), range_text(bounds), std::string(key.meaning));
  }
  void operator()(Key key, const std::uint64_t& value, const Bounds&) {
    // TOML integers are signed 64-bit (Validator).
    add(key, "integer", std::to_string(value),
        fmt::format("0 … {}", std::numeric_limits<std::int64_t>::max()), std::string(key.meaning));
  }
  void operator()(Key key, const bool& value, const Bounds&) {
    add(key, "boolean", value ? "true" : "false", "true, false", std::string(key.meaning));
  }
  void operator()(Key key, const std::string& value, const Bounds&) {
    add(key, "string", toml_string(value), "", std::string(key.meaning));
  }
  template <class E>
  requires std::is_enum_v<E>
  void operator()(Key key, const E& value, const Bounds&) {
    add(key, "string", toml_string(name_of(value).value_or("?")), allowed_names(E{}),
        std::string(key.meaning));
  }

  std::vector<input::KeyDoc> keys;

 private:
  void add(Key key, std::string type, std::string fallback, std::string allowed,
           std::string meaning) {
    keys.push_back({std::string(key.table), std::string(key.name), std::move(type),
                    std::move(fallback), std::move(allowed), std::move(meaning)});
  }
  // The dimension in words: the unit is the scene's (reduced or SI).
  static std::string_view dimension(Dim dim) {
    switch (dim) {
      case Dim::length_scale:
        return "length";
      case Dim::density_scale:
        return "mass per volume";
      case Dim::stress_scale:
      case Dim::stress:
        return "stress";
      case Dim::time:
        return "time";
      case Dim::rate:
        return "1/time";
      case Dim::rate2:
        return "1/time²";
      case Dim::mass:
        return "mass per unit thickness";
      default:
        return "";
    }
  }
};

}  // namespace

// ---- public functions -----------------------------------------------------------------------

double Scene::time_scale() const {
  return grains.mean_radius * std::sqrt(grains.density / contact.k_n);
}

std::string Scene::stress_unit() const {
  return units == UnitSystem::si ? "Pa" : "k_n";
}
std::string Scene::length_unit() const {
  return units == UnitSystem::si ? "m" : "lambda";
}
std::string Scene::time_unit() const {
  return units == UnitSystem::si ? "s" : "t_s";
}
std::string Scene::energy_unit() const {
  return units == UnitSystem::si ? "J/m" : "k_n*lambda^2";
}

double stable_time_step_factor(IntegratorKind integrator) {
  switch (integrator) {
    case IntegratorKind::gear5:
      return kGear5StableFactor;
    case IntegratorKind::velocity_verlet:
      return kVerletStableFactor;
  }
  throw Error(fmt::format("stable_time_step_factor: unknown integrator ({})",
                          static_cast<int>(integrator)));
}

Scene read_scene(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw Error(fmt::format("cannot read scene file {}: it is a directory", path));
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw Error(
        fmt::format("cannot read scene file {}: {}", path,
                    std::filesystem::exists(path, ec) ? "permission denied" : "no such file"));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error(fmt::format("cannot read scene file {}: read error", path));
  return parse_scene(text.str(), path, overrides);
}

Scene parse_scene(const std::string& toml_text, const std::string& source_name,
                  const std::vector<std::string>& overrides) {
  const std::string source = source_name.empty() ? "scene" : source_name;
  toml::table root;
  try {
    root = toml::parse(std::string_view(toml_text), std::string_view(source));
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}:{}: TOML syntax error: {}", source, e.source().begin.line,
                            e.source().begin.column, e.description()));
  }
  const std::map<std::string, std::string> applied =  // full key → the override that set it
      input::apply_overrides(root, overrides, source, override_schema());
  return convert(root, source_name, source, applied);
}

void validate(const Scene& scene) {
  for_each_key(scene, Validator(scene));
  if (scene.output.paraview && scene.output.snapshot_every_cycles == 0)
    throw Error(fmt::format(
        "{}: output.paraview = true writes the snapshots for ParaView, but "
        "output.snapshot_every_cycles = 0 takes none: set output.snapshot_every_cycles to 1 … "
        "10000000 (cycles between snapshots), or output.paraview = false",
        scene.source.empty() ? "scene" : scene.source));
  // Sizes derived from several keys, each within its own range: the tables a run holds in
  // memory until it writes them.
  const std::string source = scene.source.empty() ? "scene" : scene.source;
  const double rows = static_cast<double>(scene.output.samples_per_cycle) * scene.loading.cycles;
  if (rows > kMaxTableRows)
    throw Error(fmt::format(
        "{}: output.samples_per_cycle = {} × loading.cycles = {} is {:.3g} /history rows, more "
        "than the {:.0e} a run holds in memory: lower output.samples_per_cycle (≥ 4) or "
        "loading.cycles (at most {} with this sampling)",
        source, scene.output.samples_per_cycle, scene.loading.cycles, rows, kMaxTableRows,
        static_cast<long long>(kMaxTableRows / scene.output.samples_per_cycle)));
  if (scene.output.snapshot_every_cycles > 0) {
    const double disks = (std::floor(static_cast<double>(scene.loading.cycles) /
                                     scene.output.snapshot_every_cycles) +
                          1.0) *
                         static_cast<double>(scene.grains.count);
    if (disks > kMaxTableRows)
      throw Error(fmt::format(
          "{}: snapshots every output.snapshot_every_cycles = {} of loading.cycles = {} cycles "
          "of grains.count = {} disks are {:.3g} disk states, more than the {:.0e} a run holds "
          "in memory: raise output.snapshot_every_cycles or set it to 0 (no snapshots)",
          source, scene.output.snapshot_every_cycles, scene.loading.cycles, scene.grains.count,
          disks, kMaxTableRows));
  }
}

std::vector<input::KeyDoc> scene_keys() {
  const Scene defaults;
  Documenter documenter;
  for_each_key(defaults, documenter);
  // The time step's bound depends on the integrator: the other one's bound is added.
  Scene gear5_scene;
  gear5_scene.integration.integrator = IntegratorKind::gear5;
  Documenter other;
  for_each_key(std::as_const(gear5_scene), other);
  for (std::size_t i = 0; i < documenter.keys.size(); ++i)
    if (other.keys[i].allowed != documenter.keys[i].allowed)
      documenter.keys[i].allowed += "; with gear5: " + other.keys[i].allowed;
  return documenter.keys;
}

std::string to_toml(const Scene& scene) {
  Writer writer(scene);
  for_each_key(scene, writer);
  return writer.text();
}

}  // namespace shakedown::dem
