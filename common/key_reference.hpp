#pragma once
/// @file
/// The key reference of the input files (docs/reference.md, `shakedown keys`). Each file's
/// reader declares its keys as a list of KeyDoc in the layer that reads the file — the
/// scene's from its schema visitor (dem/detail/scene_keys.hpp), the others beside their
/// readers — and takes the keys a strict `input::Table` allows from that list, so every key a
/// reader accepts is in the reference. This header renders such lists.

#include <string>
#include <string_view>
#include <vector>

namespace shakedown::input {

/// One key of an input file as the reference shows it.
struct KeyDoc {
  std::string table;     ///< dotted table name ("elasticity", "misfit.weights"; "" = top level)
  std::string key;       ///< the key's name in that table
  std::string type;      ///< "number", "integer", "string", "boolean", "array of numbers", …
  std::string fallback;  ///< the default as TOML text; "required" if the key must be given
  std::string allowed;   ///< the allowed values or range, in words
  std::string meaning;   ///< what the key sets, with its unit in brackets
};

/// The keys of table `table` in `keys`, in their order: the keys a `Table` of it allows.
std::vector<std::string> key_names(const std::vector<KeyDoc>& keys, std::string_view table);
/// The top-level tables of `keys` (the first part of each dotted table name), in order.
std::vector<std::string> top_level_tables(const std::vector<KeyDoc>& keys);
/// `keys` as a Markdown table (key, type, default, allowed, meaning; a '|' in a cell
/// escaped), or, with `markdown` false, as plain text for a terminal.
std::string key_reference(const std::vector<KeyDoc>& keys, bool markdown);

}  // namespace shakedown::input
