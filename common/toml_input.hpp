#pragma once
/// @file
/// The one TOML input layer of the program: parsing with the syntax error named by
/// file:line:column, the phrases of every message about a value (where it is, what was
/// found, the allowed range, a "did you mean" for a misspelt key), and a strict reader of one
/// table (`Table`) that refuses keys it does not know, checks each value's type and range,
/// and names the file, line, column, key and allowed range when it refuses one.
///
/// The scene file declares its keys in one schema visitor (dem/detail/scene_keys.hpp) and
/// uses the phrases and bounds here; the model, path, fit and demo readers use `Table`. One
/// message form for every file:
///   file:line:column: table.key = value is out of range: allowed 0 … 1
///   file:line:column: table.key must be a number (integer or floating-point), found a string ("x")
///   file:line:column: unknown key table.kee; allowed keys of [table]: a, b (did you mean key?)

#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "common/key_reference.hpp"
#include "common/number_format.hpp"

namespace shakedown::input {

/// Parses `text`; a syntax error throws Error "source:line:column: description".
toml::table parse_toml(const std::string& text, const std::string& source);
/// Reads and parses the file `path` (a missing or unreadable file is an Error naming it).
toml::table parse_toml_file(const std::string& path);

/// "source:line:column" of a region; "source, override \"k=v\"" for a value an override set
/// (apply_overrides); `source` when the region has no position (a value made by the program).
std::string position(std::string_view source, const toml::source_region& region);
/// "source:line:column" of a node.
std::string position(const toml::node& node, std::string_view source);

/// "a string (\"x\")", "an integer (3)", …: what a node holds, for type errors.
std::string found_phrase(const toml::node& node);
/// " (did you mean X?)" for the candidate nearest to `word` by edit distance, or "".
std::string suggestion(std::string_view word, const std::vector<std::string>& candidates);

/// Allowed interval of a numeric value (finite values only), with a unit and a note on
/// why the bound is what it is when it depends on other keys.
struct Bounds {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  std::string unit;  ///< printed after the range, e.g. "[stress]"; empty: none
  std::string note;

  [[nodiscard]] bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  /// The same with a unit.
  [[nodiscard]] Bounds in(std::string unit_text) const {
    Bounds b = *this;
    b.unit = std::move(unit_text);
    return b;
  }
};
Bounds closed(double lo, double hi);       ///< [lo, hi]
Bounds at_least(double lo);                ///< [lo, ∞)
Bounds above(double lo);                   ///< (lo, ∞)
Bounds above_up_to(double lo, double hi);  ///< (lo, hi]
Bounds below(double hi);                   ///< (−∞, hi)
Bounds any_finite();                       ///< (−∞, ∞), finite

/// "0 … 1 (0 excluded)", "> 0", "≥ 1", "any finite number", with the unit and the note.
std::string range_text(const Bounds& b);

/// Throws Error "where: name = value is out of range: allowed <range>".
[[noreturn]] void throw_out_of_range(std::string_view where, std::string_view name,
                                     std::string_view value, const Bounds& b);

/// Refuses top-level entries of `root` other than the tables named in `tables` ("unknown
/// table [x]; allowed tables: …", with a suggestion) and a non-table under one of their names.
void check_tables(const toml::table& root, std::string_view source,
                  const std::vector<std::string>& tables);

/// What `--set`-style overrides of one kind of input file may set (apply_overrides).
struct OverrideSchema {
  struct Key {
    std::string table;  ///< dotted table name, as in `tables` ("" = top level)
    std::string name;
    bool is_string = false;  ///< a string or a choice: may be given unquoted, as on a command line
    bool is_table = false;   ///< a sub-table (the X of a table "T.<name>")
  };
  std::string file_kind;  ///< "scene", "model", …: "x is not a table in the <kind> file"
  std::string example;    ///< overrides shown by the malformed message ("loading.cycles=5")
  /// Every table, dotted, in file order. "T.<name>" stands for T.X for every key X of [T]
  /// that is a table (the fit file's [parameters.shear_modulus], …).
  std::vector<std::string> tables;
  std::vector<Key> keys;
};

/// The schema of a file's key reference (its KeyDoc list): a key is a string when its type
/// is "string", a sub-table when it is "table".
OverrideSchema override_schema(const std::vector<KeyDoc>& keys, std::string file_kind,
                               std::string example);

/// Applies "table.key=value" overrides (the command line's `--set`) to a parsed file, in
/// order (a later one wins), before its reader sees it. A value is TOML ("5", "[1, 2]",
/// "\"text\""); a string key takes it unquoted too. Each value carries the override as its
/// position, so a reader's message about it reads "source, override \"k=v\": …". Throws
/// Error "source: override \"k=v\": …" for a malformed override, an unknown table or key
/// (with the allowed ones and a did-you-mean), a value that is not TOML, or a table name that
/// the file holds as something else. Returns each key set ("table.key") → the override that
/// set it.
std::map<std::string, std::string> apply_overrides(toml::table& root,
                                                   const std::vector<std::string>& overrides,
                                                   std::string_view source,
                                                   const OverrideSchema& schema);

/// Strict reader of one table of a TOML file. Keys not in `keys` are refused when it is
/// made; every getter checks the value's type (and range where one is given) and throws an
/// Error naming file:line:column and `name.key`. A missing table reads as empty (every key
/// takes its fallback). Asking for a key not in `keys` is a bug in the reader
/// (std::logic_error): the readers take `keys` from their key reference
/// (common/key_reference.hpp), which must hold every key they read.
class Table {
 public:
  /// `name` is the table's dotted name in messages ("model", "parameters.recall").
  Table(const toml::table* table, std::string name, std::string source,
        std::vector<std::string> keys);

  [[nodiscard]] bool present() const noexcept { return table_ != nullptr; }
  /// True if the table sets `key` (whatever its value).
  [[nodiscard]] bool has(std::string_view key) const;
  [[nodiscard]] const toml::node* node(std::string_view key) const;
  /// "table.key".
  [[nodiscard]] std::string full_name(std::string_view key) const;
  /// "file:line:column: table.key" (the table's position when the key is absent).
  [[nodiscard]] std::string where(std::string_view key) const;
  [[nodiscard]] const std::string& source() const noexcept { return source_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

  /// A number (integer or floating-point), or nothing if absent. NaN and ±inf are returned
  /// as written (a range check refuses them).
  [[nodiscard]] std::optional<double> number(std::string_view key) const;
  /// A number within `bounds`, `fallback` if absent (the fallback is not checked).
  [[nodiscard]] double number(std::string_view key, double fallback, const Bounds& bounds) const;
  /// The same for a key that must be present.
  [[nodiscard]] double required_number(std::string_view key, const Bounds& bounds) const;
  /// An integer (a TOML integer; 3.0 is refused) in [lo, hi], `fallback` if absent.
  [[nodiscard]] std::int64_t integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                                     std::int64_t hi) const;
  [[nodiscard]] std::int64_t required_integer(std::string_view key, std::int64_t lo,
                                              std::int64_t hi) const;
  [[nodiscard]] bool boolean(std::string_view key, bool fallback) const;
  [[nodiscard]] std::optional<std::string> text(std::string_view key) const;
  [[nodiscard]] std::string text(std::string_view key, const std::string& fallback) const;
  [[nodiscard]] std::string required_text(std::string_view key) const;
  /// A string that must be one of `allowed`; `fallback` if absent.
  [[nodiscard]] std::string choice(std::string_view key, const std::string& fallback,
                                   const std::vector<std::string>& allowed) const;
  /// A number or an array of numbers; a number is repeated `broadcast` times (at least
  /// once). Empty if absent.
  [[nodiscard]] std::vector<double> numbers(std::string_view key, std::size_t broadcast) const;
  /// A non-empty array of numbers, each within `each`; a required key.
  [[nodiscard]] std::vector<double> number_array(std::string_view key, const Bounds& each) const;
  /// An array of strings (empty if absent).
  [[nodiscard]] std::vector<std::string> texts(std::string_view key) const;
  /// An array of integers, each in [lo, hi] (empty if absent).
  [[nodiscard]] std::vector<std::int64_t> integers(std::string_view key, std::int64_t lo,
                                                   std::int64_t hi) const;
  /// A sub-table (nullptr if absent); anything else there is an Error.
  [[nodiscard]] const toml::table* table(std::string_view key) const;
  /// A strict reader of the sub-table `key`.
  [[nodiscard]] Table sub(std::string_view key, std::vector<std::string> keys) const;

 private:
  [[noreturn]] void wrong_type(std::string_view key, const toml::node& node,
                               std::string_view expected) const;
  void check_declared(std::string_view key) const;
  const toml::table* table_;
  std::string name_, source_;
  std::vector<std::string> keys_;
};

}  // namespace shakedown::input
