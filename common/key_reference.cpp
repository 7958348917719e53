#include "common/key_reference.hpp"

#include <algorithm>

#include <fmt/format.h>

#include <toml++/toml.h>

namespace shakedown::input {

namespace {

// A Markdown table cell: an unescaped '|' would end the cell, an empty one reads as a gap.
std::string cell(std::string_view text) {
  std::string out;
  for (const char c : text) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out.empty() ? "—" : out;
}

// A default that is a TOML value is shown as code; "required" and other phrases as words.
std::string default_cell(const std::string& fallback) {
  if (fallback.empty()) return "—";
  try {
    (void)toml::parse("v = " + fallback);
    return fmt::format("`{}`", cell(fallback));
  } catch (const toml::parse_error&) {
    return cell(fallback);
  }
}

std::string dotted(const KeyDoc& k) {
  return k.table.empty() ? k.key : fmt::format("{}.{}", k.table, k.key);
}

}  // namespace

std::vector<std::string> key_names(const std::vector<KeyDoc>& keys, std::string_view table) {
  std::vector<std::string> names;
  for (const KeyDoc& k : keys)
    if (k.table == table) names.push_back(k.key);
  return names;
}

std::vector<std::string> top_level_tables(const std::vector<KeyDoc>& keys) {
  std::vector<std::string> tables;
  for (const KeyDoc& k : keys) {
    const std::string top = k.table.substr(0, k.table.find('.'));
    if (!top.empty() && std::find(tables.begin(), tables.end(), top) == tables.end())
      tables.push_back(top);
  }
  return tables;
}

std::string key_reference(const std::vector<KeyDoc>& keys, bool markdown) {
  std::string out;
  if (markdown) {
    out += "| key | type | default | allowed | meaning |\n|---|---|---|---|---|\n";
    for (const KeyDoc& k : keys)
      out += fmt::format("| `{}` | {} | {} | {} | {} |\n", dotted(k), cell(k.type),
                         default_cell(k.fallback), cell(k.allowed), cell(k.meaning));
    return out;
  }
  for (const KeyDoc& k : keys)
    out +=
        fmt::format("{} = {}  ({}{}{})\n    {}\n", dotted(k), k.fallback.empty() ? "—" : k.fallback,
                    k.type, k.allowed.empty() ? "" : "; ", k.allowed, k.meaning);
  return out;
}

}  // namespace shakedown::input
