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
