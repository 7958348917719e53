// The one TOML input layer (common/toml_input.hpp): every refusal names file:line:column,
// the dotted key and what is allowed.

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "common/key_reference.hpp"
#include "common/toml_input.hpp"
#include "tests/test_support.hpp"

namespace in = shakedown::input;

namespace {

using shakedown::testing_support::error_of;

const char* const kText =
    "[run]\n"              // 1
    "period = 2.5\n"       // 2
    "cycles = 3.0\n"       // 3
    "count = 7\n"          // 4
    "law = \"lineer\"\n"   // 5
    "list = [1, 2, -4]\n"  // 6
    "flag = 1\n";          // 7

}  // namespace

TEST(TomlInput, SyntaxErrorsAndUnknownNamesCarryTheirPosition) {
  EXPECT_EQ(error_of([] { (void)in::parse_toml("a = [1,\n", "x.toml"); }).rfind("x.toml:", 0), 0u);
  const toml::table root = in::parse_toml(kText, "x.toml");
  const std::string e = error_of([&] {
    (void)in::Table(root["run"].as_table(), "run", "x.toml",
                    {"period", "cycles", "count", "law", "list", "flags"});
  });
  EXPECT_EQ(e,
            "x.toml:7:1: unknown key run.flag; allowed keys of [run]: period, cycles, count, "
            "law, list, flags (did you mean flags?)");
  EXPECT_EQ(error_of([&] { in::check_tables(root, "x.toml", {"runs"}); }),
            "x.toml:1:2: unknown table [run]; allowed tables: [runs] (did you mean runs?)");
  EXPECT_EQ(error_of([&] { in::check_tables(root, "x.toml", {"run"}); }), "");
}

TEST(TomlInput, ValuesAreTypeAndRangeChecked) {
  const toml::table root = in::parse_toml(kText, "x.toml");
  const in::Table t(root["run"].as_table(), "run", "x.toml",
                    {"period", "cycles", "count", "law", "list", "flag", "absent"});
  EXPECT_EQ(t.number("period", 1.0, in::above(0.0)), 2.5);
  EXPECT_EQ(t.number("absent", 1.0, in::above(0.0)), 1.0);   // the fallback
  EXPECT_EQ(t.number("count", 0.0, in::any_finite()), 7.0);  // an integer is a number
  EXPECT_EQ(error_of([&] { (void)t.number("period", 1.0, in::closed(0.0, 1.0).in("[s]")); }),
            "x.toml:2:10: run.period = 2.5 is out of range: allowed 0 … 1 [s]");
  EXPECT_EQ(error_of([&] {
              (void)t.number("period", 1.0, in::Bounds{0, 2.5, false, true, {}, {}});
            }),
            "x.toml:2:10: run.period = 2.5 is out of range: allowed 0 … 2.5 (2.5 excluded)");
  // 3.0 is not an integer in TOML.
  EXPECT_EQ(error_of([&] { (void)t.integer("cycles", 1, 1, 10); }),
            "x.toml:3:10: run.cycles must be an integer, found a floating-point number (3.0)");
  EXPECT_EQ(error_of([&] { (void)t.integer("count", 1, 1, 5); }),
            "x.toml:4:9: run.count = 7 is out of range: allowed 1 … 5");
  EXPECT_EQ(t.integer("count", 1, 1, 10), 7);
  EXPECT_EQ(error_of([&] {
              (void)t.choice("law", "linear", {"linear", "overlap_area"});
            }),
            "x.toml:5:7: run.law = \"lineer\" is not allowed: allowed values are \"linear\", "
            "\"overlap_area\" (did you mean linear?)");
  EXPECT_EQ(error_of([&] { (void)t.number_array("list", in::at_least(0.0)); }),
            "x.toml:6:15: run.list[2] = -4 is out of range: allowed ≥ 0");
  EXPECT_EQ(t.numbers("period", 3), (std::vector<double>{2.5, 2.5, 2.5}));
  EXPECT_EQ(error_of([&] { (void)t.boolean("flag", false); }),
            "x.toml:7:8: run.flag must be a boolean (true or false), found an integer (1)");
  EXPECT_EQ(error_of([&] { (void)t.required_text("absent"); }),
            "x.toml:1:1: run.absent (a string) is missing");
  // A missing table reads as empty.
  const in::Table none(nullptr, "other", "x.toml", {"a"});
  EXPECT_FALSE(none.present());
  EXPECT_EQ(none.number("a", 4.0, in::above(0.0)), 4.0);
}

// A reader asking for a key it did not declare is a bug: the key could never be set in a file
// and the key reference would not show it.
TEST(TomlInput, ReadingAnUndeclaredKeyIsABug) {
  const toml::table root = in::parse_toml(kText, "x.toml");
  const in::Table t(root["run"].as_table(), "run", "x.toml",
                    {"period", "cycles", "count", "law", "list", "flag"});
  EXPECT_THROW((void)t.number("periods", 1.0, in::above(0.0)), std::logic_error);
  EXPECT_THROW((void)t.has("periods"), std::logic_error);
  EXPECT_EQ(t.number("period", 1.0, in::above(0.0)), 2.5);
}

// The key reference: the keys of a table in order, the top-level tables of dotted names, and
// a Markdown table whose cells survive a '|' and show TOML defaults as code, phrases as words.
TEST(KeyReference, ListsKeysByTableAndRendersMarkdown) {
  const std::vector<in::KeyDoc> keys = {
      {"", "units", "string", "\"reduced\"", "\"reduced\", \"SI\"", "unit system"},
      {"misfit", "first_cycle", "integer", "1", "≥ 1", "first compared cycle"},
      {"misfit.weights", "gamma", "number", "1", "≥ 0", "weight of |γ|"},
      {"misfit", "floor_fraction", "number", "required", "0 … 1", "scale floor"},
  };
  EXPECT_EQ(in::key_names(keys, "misfit"),
            (std::vector<std::string>{"first_cycle", "floor_fraction"}));
  EXPECT_EQ(in::key_names(keys, ""), (std::vector<std::string>{"units"}));
  EXPECT_EQ(in::top_level_tables(keys), (std::vector<std::string>{"misfit"}));
  EXPECT_EQ(in::key_reference(keys, true),
            "| key | type | default | allowed | meaning |\n"
            "|---|---|---|---|---|\n"
            "| `units` | string | `\"reduced\"` | \"reduced\", \"SI\" | unit system |\n"
            "| `misfit.first_cycle` | integer | `1` | ≥ 1 | first compared cycle |\n"
            "| `misfit.weights.gamma` | number | `1` | ≥ 0 | weight of \\|γ\\| |\n"
            "| `misfit.floor_fraction` | number | required | 0 … 1 | scale floor |\n");
  EXPECT_EQ(in::key_reference({keys[1]}, false),
            "misfit.first_cycle = 1  (integer; ≥ 1)\n    first compared cycle\n");
}

// `--set`-style overrides of any file with a key reference: values land where the reader
// looks, a later override wins, string keys take unquoted text, a "T.<name>" table takes
// any table-valued key of [T], and a reader's message about an overridden value names the
// override instead of a line of the one-line document it was parsed from.
TEST(Overrides, ApplyToAnyKeyReferenceAndNameThemselvesInMessages) {
  const std::vector<in::KeyDoc> keys = {
      {"run", "period", "number", "1", "> 0", "period"},
      {"run", "law", "string", "\"linear\"", "\"linear\", \"hertz\"", "law"},
      {"run", "list", "array of numbers", "[]", "", "list"},
      {"parameters", "stiffness", "table", "required", "", "a parameter"},
      {"parameters", "recall", "table", "required", "", "a parameter"},
      {"parameters.<name>", "value", "number", "required", "", "its value"},
      {"parameters.<name>", "bounds", "array of 2 numbers", "none", "", "its bounds"},
  };
  const in::OverrideSchema schema = in::override_schema(keys, "test", "run.period=2");
  toml::table root = in::parse_toml(kText, "x.toml");
  const auto applied =
      in::apply_overrides(root,
                          {"run.period=4", "run.period = -3", "run.law=hertz", "run.list=[1, 2.5]",
                           "parameters.recall.bounds=[0, 0.5]"},
                          "x.toml", schema);
  EXPECT_EQ(applied.at("run.period"), "run.period = -3");
  EXPECT_EQ(applied.size(), 4u);
  EXPECT_EQ(root["run"]["law"].value<std::string>(), "hertz");
  EXPECT_EQ(root["run"]["list"][1].value<double>(), 2.5);
  EXPECT_EQ(root["parameters"]["recall"]["bounds"][1].value<double>(), 0.5);
  // A reader sees the value as the file's and says where it came from.
  const in::Table run(root["run"].as_table(), "run", "x.toml",
                      {"period", "cycles", "count", "law", "list", "flag"});
  EXPECT_EQ(error_of([&] { (void)run.number("period", 1.0, in::above(0.0)); }),
            "x.toml, override \"run.period = -3\": run.period = -3 is out of range: allowed > 0");
  EXPECT_EQ(run.where("law"), "x.toml, override \"run.law=hertz\": run.law");
  // Values from the file keep their line and column.
  EXPECT_EQ(run.where("count"), "x.toml:4:9: run.count");

  const auto refused = [&](const std::string& text) {
    toml::table r = in::parse_toml(kText, "x.toml");
    return error_of([&] { (void)in::apply_overrides(r, {text}, "x.toml", schema); });
  };
  EXPECT_EQ(refused("run.period"),
            "x.toml: override \"run.period\" is malformed: no '='; write section.key=value, e.g. "
            "run.period=2");
  EXPECT_NE(refused("a.b.c.d=1").find("is not of the form section.key or section.table.key"),
            std::string::npos);
  EXPECT_NE(refused("period=1").find("is not of the form"), std::string::npos);
  EXPECT_EQ(refused("run.perod=1"),
            "x.toml: override \"run.perod=1\": unknown key run.perod; allowed keys of [run]: "
            "period, law, list (did you mean period?)");
  EXPECT_EQ(refused("rn.period=1"),
            "x.toml: override \"rn.period=1\": unknown table [rn]; allowed tables: [run], "
            "[parameters], [parameters.<name>] (did you mean run?)");
  EXPECT_NE(refused("parameters.recal.value=1").find("(did you mean parameters.recall?)"),
            std::string::npos);
  EXPECT_NE(refused("run.period=abc").find("abc is not a TOML value"), std::string::npos);
  toml::table scalar = in::parse_toml("parameters = 3\n", "y.toml");
  EXPECT_EQ(error_of([&] {
              (void)in::apply_overrides(scalar, {"parameters.recall.value=1"}, "y.toml", schema);
            }),
            "y.toml: override \"parameters.recall.value=1\": parameters is not a table in the "
            "test file");
}
