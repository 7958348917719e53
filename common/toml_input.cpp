#include "common/toml_input.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "common/error.hpp"

namespace shakedown::input {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string_view type_phrase(toml::node_type type) {
  switch (type) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

// Levenshtein distance, for "did you mean" hints on misspelt keys.
std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above_cell = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above_cell;
    }
  }
  return row[b.size()];
}

/// The source path of a value an override set: `override "k=v"` (position() prints it).
constexpr std::string_view kOverrideSource = "override \"";

std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t\r\n");
  return text.substr(first, last - first + 1);
}

std::vector<std::string> split_dotted(std::string_view path) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    parts.emplace_back(path.substr(start, dot == std::string_view::npos ? dot : dot - start));
    if (dot == std::string_view::npos) return parts;
    start = dot + 1;
  }
}

/// An integer outside [lo, hi] (the range printed as integers).
[[noreturn]] void integer_out_of_range(std::string_view where, std::string_view name,
                                       std::int64_t v, std::int64_t lo, std::int64_t hi) {
  throw Error(fmt::format("{}: {} = {} is out of range: allowed {} … {}", where, name, v, lo, hi));
}

}  // namespace

toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& r = e.source();
    throw Error(fmt::format("{}:{}:{}: {}", source, r.begin.line, r.begin.column, e.description()));
  }
}

toml::table parse_toml_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the file (does it exist?)", path));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw Error(fmt::format("{}: cannot read the file", path));
  return parse_toml(text.str(), path);
}

std::string position(std::string_view source, const toml::source_region& region) {
  // apply_overrides parses each value under the override's text as its source path.
  if (region.path && region.path->starts_with(kOverrideSource))
    return fmt::format("{}, {}", source, *region.path);
  if (region.begin.line == 0) return std::string(source);
  return fmt::format("{}:{}:{}", source, region.begin.line, region.begin.column);
}

std::string position(const toml::node& node, std::string_view source) {
  return position(source, node.source());
}

std::string found_phrase(const toml::node& node) {
  std::string text(type_phrase(node.type()));
  if (const auto* v = node.as_integer()) text += fmt::format(" ({})", v->get());
  if (const auto* v = node.as_floating_point()) text += fmt::format(" ({})", toml_number(v->get()));
  if (const auto* v = node.as_boolean()) text += v->get() ? " (true)" : " (false)";
  if (const auto* v = node.as_string()) text += fmt::format(" (\"{}\")", v->get());
  return text;
}

std::string suggestion(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  return best.empty() ? "" : fmt::format(" (did you mean {}?)", best);
}

Bounds closed(double lo, double hi) {
  return {lo, hi, false, false, {}, {}};
}
Bounds at_least(double lo) {
  return {lo, kInf, false, false, {}, {}};
}
Bounds above(double lo) {
  return {lo, kInf, true, false, {}, {}};
}
Bounds above_up_to(double lo, double hi) {
  return {lo, hi, true, false, {}, {}};
}
Bounds below(double hi) {
  return {-kInf, hi, false, true, {}, {}};
}
Bounds any_finite() {
  return {};
}

std::string range_text(const Bounds& b) {
  std::string text;
  std::vector<std::string> remarks;
  if (std::isfinite(b.lo) && std::isfinite(b.hi)) {
    text = fmt::format("{} … {}", number_text(b.lo), number_text(b.hi));
    if (b.lo_open && b.hi_open)
      remarks.push_back(fmt::format("{} and {} excluded", number_text(b.lo), number_text(b.hi)));
    else if (b.lo_open)
      remarks.push_back(fmt::format("{} excluded", number_text(b.lo)));
    else if (b.hi_open)
      remarks.push_back(fmt::format("{} excluded", number_text(b.hi)));
  } else if (std::isfinite(b.lo)) {
    text = fmt::format("{} {}", b.lo_open ? ">" : "≥", number_text(b.lo));
  } else if (std::isfinite(b.hi)) {
    text = fmt::format("{} {}", b.hi_open ? "<" : "≤", number_text(b.hi));
  } else {
    text = "any finite number";
  }
  if (!b.unit.empty()) text += " " + b.unit;
  if (!b.note.empty()) remarks.push_back(b.note);
  if (!remarks.empty()) text += fmt::format(" ({})", fmt::join(remarks, "; "));
  return text;
}

void throw_out_of_range(std::string_view where, std::string_view name, std::string_view value,
                        const Bounds& b) {
  throw Error(
      fmt::format("{}: {} = {} is out of range: allowed {}", where, name, value, range_text(b)));
}

void check_tables(const toml::table& root, std::string_view source,
                  const std::vector<std::string>& tables) {
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (std::find(tables.begin(), tables.end(), k) == tables.end())
      throw Error(fmt::format(
          "{}: unknown {} {}; allowed tables: [{}]{}", position(source, key.source()),
          node.is_table() ? "table" : "top-level key", node.is_table() ? fmt::format("[{}]", k) : k,
          fmt::join(tables, "], ["), suggestion(k, tables)));
    if (!node.is_table())
      throw Error(fmt::format("{}: {} must be a table ([{}]), found {}",
                              position(source, key.source()), k, k, found_phrase(node)));
  }
}

// ---- overrides ------------------------------------------------------------------------------

OverrideSchema override_schema(const std::vector<KeyDoc>& keys, std::string file_kind,
                               std::string example) {
  OverrideSchema schema;
  schema.file_kind = std::move(file_kind);
  schema.example = std::move(example);
  for (const KeyDoc& k : keys) {
    if (!k.table.empty() &&
        std::find(schema.tables.begin(), schema.tables.end(), k.table) == schema.tables.end())
      schema.tables.push_back(k.table);
    schema.keys.push_back({k.table, k.key, k.type == "string", k.type == "table"});
  }
  return schema;
}

namespace {

/// The schema's spelling of a table the override names ("parameters.<name>" for
/// "parameters.recall"), or "" if the schema has no such table.
std::string schema_table(const OverrideSchema& schema, const std::string& table) {
  if (std::find(schema.tables.begin(), schema.tables.end(), table) != schema.tables.end())
    return table;
  const std::size_t dot = table.rfind('.');
  if (dot == std::string::npos) return {};
  const std::string parent = table.substr(0, dot), name = table.substr(dot + 1);
  std::string generic = parent + ".<name>";
  if (std::find(schema.tables.begin(), schema.tables.end(), generic) == schema.tables.end())
    return {};
  for (const OverrideSchema::Key& k : schema.keys)
    if (k.table == parent && k.name == name && k.is_table) return generic;
  return {};
}

/// Every table an override may name, "T.<name>" spelt out (the candidates of a did-you-mean).
std::vector<std::string> spelt_tables(const OverrideSchema& schema) {
  std::vector<std::string> out;
  for (const std::string& t : schema.tables) {
    if (!t.ends_with(".<name>")) {
      out.push_back(t);
      continue;
    }
    const std::string parent = t.substr(0, t.size() - 7);
    for (const OverrideSchema::Key& k : schema.keys)
      if (k.table == parent && k.is_table) out.push_back(parent + "." + k.name);
  }
  return out;
}

/// One override applied; returns the key it set ("table.key").
std::string apply_override(toml::table& root, const std::string& text, std::string_view source,
                           const OverrideSchema& schema) {
  std::size_t depth = 1;
  for (const std::string& t : schema.tables)
    depth = std::max<std::size_t>(depth, split_dotted(t).size());
  const auto malformed = [&](std::string_view why) {
    return Error(
        fmt::format("{}: override \"{}\" is malformed: {}; write section.key=value, "
                    "e.g. {}",
                    source, text, why, schema.example));
  };
  const auto equals = text.find('=');
  if (equals == std::string::npos) throw malformed("no '='");
  std::string path(trim(std::string_view(text).substr(0, equals)));  // returned: moved
  const std::string_view value_text = trim(std::string_view(text).substr(equals + 1));
  if (path.empty()) throw malformed("no key before '='");
  if (value_text.empty()) throw malformed("no value after '='");

  const std::vector<std::string> parts = split_dotted(path);
  if (parts.size() > depth + 1 ||
      std::any_of(parts.begin(), parts.end(), [](const std::string& p) { return p.empty(); }))
    throw malformed(fmt::format("key \"{}\" is not of the form {}", path,
                                depth == 1 ? "section.key" : "section.key or section.table.key"));
  const std::string& key_name = parts.back();
  const std::string table_name = path.size() > key_name.size()
                                     ? path.substr(0, path.size() - key_name.size() - 1)
                                     : std::string();
  std::string generic;
  if (!table_name.empty()) {
    generic = schema_table(schema, table_name);
    if (generic.empty()) {
      std::string list;
      for (const std::string& t : schema.tables)
        list += fmt::format("{}[{}]", list.empty() ? "" : ", ", t);
      throw Error(fmt::format("{}: override \"{}\": unknown table [{}]; allowed tables: {}{}",
                              source, text, table_name, list,
                              suggestion(table_name, spelt_tables(schema))));
    }
  }
  const OverrideSchema::Key* entry = nullptr;
  std::vector<std::string> names;
  for (const OverrideSchema::Key& k : schema.keys) {
    if (k.table != generic) continue;
    names.push_back(k.name);
    if (k.name == key_name) entry = &k;
  }
  if (table_name.empty() && names.empty())
    throw malformed(fmt::format("key \"{}\" is not of the form {}", path,
                                depth == 1 ? "section.key" : "section.key or section.table.key"));
  if (entry == nullptr)
    throw Error(fmt::format(
        "{}: override \"{}\": unknown key {}; allowed keys{}: {}{}", source, text, path,
        table_name.empty() ? std::string(" at the top level") : fmt::format(" of [{}]", table_name),
        fmt::join(names, ", "), suggestion(key_name, names)));

  toml::table* table = &root;
  std::string walked;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    walked += (walked.empty() ? "" : ".") + parts[i];
    if (toml::node* section = table->get(parts[i])) {
      table = section->as_table();
      if (table == nullptr)
        throw Error(fmt::format("{}: override \"{}\": {} is not a table in the {} file", source,
                                text, walked, schema.file_kind));
    } else {
      table = table->insert(parts[i], toml::table{}).first->second.as_table();
    }
  }

  // The value is parsed under the override's text as its source path, which position()
  // prints instead of a line and column that would point into the one-line document.
  // String keys (choices, file names) may be given unquoted, as on a command line: then
  // the text is the string, written as a TOML literal first.
  const bool quoted = value_text.front() == '"' || value_text.front() == '\'';
  std::string document;
  if (entry->is_string && !quoted) {
    std::ostringstream literal;
    literal << toml::table{{"value", std::string(value_text)}};
    document = literal.str();
  } else {
    document = fmt::format("value = {}", value_text);
  }
  toml::table parsed;
  try {
    parsed = toml::parse(std::string_view(document), fmt::format("{}{}\"", kOverrideSource, text));
  } catch (const toml::parse_error& e) {
    throw Error(
        fmt::format("{}: override \"{}\": {} is not a TOML value ({}); quote strings "
                    "as in the file, e.g. key=\"text\"",
                    source, text, value_text, e.description()));
  }
  if (parsed.size() != 1 || !parsed.contains("value"))
    throw malformed(fmt::format("\"{}\" is more than one value", value_text));
  // Moved, not copied: a copied node drops its source region.
  table->insert_or_assign(key_name, std::move(*parsed.get("value")));
  return path;
}

}  // namespace

std::map<std::string, std::string> apply_overrides(toml::table& root,
                                                   const std::vector<std::string>& overrides,
                                                   std::string_view source,
                                                   const OverrideSchema& schema) {
  std::map<std::string, std::string> applied;
  for (const std::string& text : overrides)
    applied[apply_override(root, text, source, schema)] = text;
  return applied;
}

// ---- Table ---------------------------------------------------------------------------------

Table::Table(const toml::table* table, std::string name, std::string source,
             std::vector<std::string> keys)
    : table_(table), name_(std::move(name)), source_(std::move(source)), keys_(std::move(keys)) {
  if (!table_) return;
  for (const auto& [key, node] : *table_) {
    const std::string k(key.str());
    if (std::find(keys_.begin(), keys_.end(), k) == keys_.end())
      throw Error(fmt::format("{}: unknown key {}; allowed keys of [{}]: {}{}",
                              position(source_, key.source()), full_name(k), name_,
                              fmt::join(keys_, ", "), suggestion(k, keys_)));
  }
}

void Table::check_declared(std::string_view key) const {
  // A key read but not declared could never be set in a file (the constructor refuses it),
  // and would be missing from the key reference: a bug in the reader, not bad input.
  if (std::find(keys_.begin(), keys_.end(), key) == keys_.end())
    throw std::logic_error(
        fmt::format("the reader of [{}] reads {}, which is not among its keys", name_, key));
}

bool Table::has(std::string_view key) const {
  check_declared(key);
  return table_ != nullptr && table_->contains(key);
}

const toml::node* Table::node(std::string_view key) const {
  check_declared(key);
  return table_ ? table_->get(key) : nullptr;
}

std::string Table::full_name(std::string_view key) const {
  return name_.empty() ? std::string(key) : fmt::format("{}.{}", name_, key);
}

std::string Table::where(std::string_view key) const {
  const toml::node* n = node(key);
  const std::string at =
      n ? position(*n, source_) : (table_ ? position(*table_, source_) : source_);
  return fmt::format("{}: {}", at, full_name(key));
}

void Table::wrong_type(std::string_view key, const toml::node& n, std::string_view expected) const {
  throw Error(fmt::format("{} must be {}, found {}", where(key), expected, found_phrase(n)));
}

std::optional<double> Table::number(std::string_view key) const {
  const toml::node* n = node(key);
  if (!n) return std::nullopt;
  if (const auto* v = n->as_floating_point()) return v->get();
  if (const auto* v = n->as_integer()) return static_cast<double>(v->get());
  wrong_type(key, *n, "a number (integer or floating-point)");
}

double Table::number(std::string_view key, double fallback, const Bounds& bounds) const {
  const std::optional<double> v = number(key);
  if (!v) return fallback;
  if (!(std::isfinite(*v) && bounds.contains(*v)))
    throw_out_of_range(position(*node(key), source_), full_name(key), number_text(*v), bounds);
  return *v;
}

double Table::required_number(std::string_view key, const Bounds& bounds) const {
  if (!has(key))
    throw Error(
        fmt::format("{} (a number, allowed {}) is missing", where(key), range_text(bounds)));
  return number(key, 0.0, bounds);
}

std::int64_t Table::integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                            std::int64_t hi) const {
  const toml::node* n = node(key);
  if (!n) return fallback;
  const auto* v = n->as_integer();
  if (!v) wrong_type(key, *n, "an integer");
  if (v->get() < lo || v->get() > hi)
    integer_out_of_range(position(*n, source_), full_name(key), v->get(), lo, hi);
  return v->get();
}

std::int64_t Table::required_integer(std::string_view key, std::int64_t lo, std::int64_t hi) const {
  if (!has(key))
    throw Error(fmt::format("{} (an integer in {} … {}) is missing", where(key), lo, hi));
  return integer(key, 0, lo, hi);
}

bool Table::boolean(std::string_view key, bool fallback) const {
  const toml::node* n = node(key);
  if (!n) return fallback;
  if (const auto* v = n->as_boolean()) return v->get();
  wrong_type(key, *n, "a boolean (true or false)");
}

std::optional<std::string> Table::text(std::string_view key) const {
  const toml::node* n = node(key);
  if (!n) return std::nullopt;
  if (const auto* v = n->as_string()) return v->get();
  wrong_type(key, *n, "a string");
}

std::string Table::text(std::string_view key, const std::string& fallback) const {
  return text(key).value_or(fallback);
}

std::string Table::required_text(std::string_view key) const {
  std::optional<std::string> v = text(key);
  if (!v) throw Error(fmt::format("{} (a string) is missing", where(key)));
  return *v;
}

std::string Table::choice(std::string_view key, const std::string& fallback,
                          const std::vector<std::string>& allowed) const {
  const std::optional<std::string> v = text(key);
  if (!v) return fallback;
  if (std::find(allowed.begin(), allowed.end(), *v) == allowed.end())
    throw Error(fmt::format("{} = \"{}\" is not allowed: allowed values are \"{}\"{}", where(key),
                            *v, fmt::join(allowed, "\", \""), suggestion(*v, allowed)));
  return *v;
}

std::vector<double> Table::numbers(std::string_view key, std::size_t broadcast) const {
  const toml::node* n = node(key);
  if (!n) return {};
  if (n->is_number()) return std::vector<double>(std::max<std::size_t>(broadcast, 1), *number(key));
  const toml::array* array = n->as_array();
  if (!array) wrong_type(key, *n, "a number or an array of numbers");
  std::vector<double> out;
  for (const toml::node& item : *array) {
    if (const auto* v = item.as_floating_point())
      out.push_back(v->get());
    else if (const auto* i = item.as_integer())
      out.push_back(static_cast<double>(i->get()));
    else
      throw Error(fmt::format("{}: {} must contain only numbers, found {}", position(item, source_),
                              full_name(key), found_phrase(item)));
  }
  return out;
}

std::vector<double> Table::number_array(std::string_view key, const Bounds& each) const {
  const toml::node* n = node(key);
  if (!n)
    throw Error(
        fmt::format("{} (an array of numbers, each {}) is missing", where(key), range_text(each)));
  if (!n->is_array() || n->as_array()->empty())
    throw Error(fmt::format("{} must be a non-empty array of numbers, found {}", where(key),
                            found_phrase(*n)));
  std::vector<double> values = numbers(key, 1);
  const toml::array& array = *n->as_array();
  for (std::size_t i = 0; i < values.size(); ++i)
    if (!(std::isfinite(values[i]) && each.contains(values[i])))
      throw_out_of_range(position(*array.get(i), source_), fmt::format("{}[{}]", full_name(key), i),
                         number_text(values[i]), each);
  return values;
}

std::vector<std::string> Table::texts(std::string_view key) const {
  std::vector<std::string> out;
  const toml::node* n = node(key);
  if (!n) return out;
  const toml::array* array = n->as_array();
  if (!array) wrong_type(key, *n, "an array of strings");
  for (const toml::node& item : *array) {
    const auto* v = item.as_string();
    if (!v)
      throw Error(fmt::format("{}: {} must contain only strings, found {}", position(item, source_),
                              full_name(key), found_phrase(item)));
    out.push_back(v->get());
  }
  return out;
}

std::vector<std::int64_t> Table::integers(std::string_view key, std::int64_t lo,
                                          std::int64_t hi) const {
  std::vector<std::int64_t> out;
  const toml::node* n = node(key);
  if (!n) return out;
  const toml::array* array = n->as_array();
  if (!array) wrong_type(key, *n, "an array of integers");
  for (std::size_t i = 0; i < array->size(); ++i) {
    const toml::node& item = *array->get(i);
    const auto* v = item.as_integer();
    const std::string item_name = fmt::format("{}[{}]", full_name(key), i);
    if (!v)
      throw Error(fmt::format("{}: {} must be an integer, found {}", position(item, source_),
                              item_name, found_phrase(item)));
    if (v->get() < lo || v->get() > hi)
      integer_out_of_range(position(item, source_), item_name, v->get(), lo, hi);
    out.push_back(v->get());
  }
  return out;
}

const toml::table* Table::table(std::string_view key) const {
  const toml::node* n = node(key);
  if (!n) return nullptr;
  if (const toml::table* t = n->as_table()) return t;
  wrong_type(key, *n, "a table");
}

Table Table::sub(std::string_view key, std::vector<std::string> keys) const {
  return Table(table(key), full_name(key), source_, std::move(keys));
}

}  // namespace shakedown::input
