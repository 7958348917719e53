// Reading a scene: the TOML text parsed, the --set overrides applied, the structure checked
// against the key table, the unit system and scales read first (they set the SI defaults),
// then every key; validate() last.
#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string_view>
#include <type_traits>

#include "common/error.hpp"
#include "common/toml_input.hpp"
#include "dem/detail/scene_keys.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {

namespace {

using namespace detail;  // the key table: Key, Bounds, Dim, for_each_key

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

}  // namespace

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

}  // namespace shakedown::dem
