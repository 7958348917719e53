#include "pipeline/demo_settings.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "common/error.hpp"

namespace shakedown::pipeline {

namespace {

namespace fs = std::filesystem;

/// Merges `over` into `base`, recursing into tables.
void merge(toml::table& base, const toml::table& over) {
  for (const auto& [key, value] : over) {
    if (value.is_table() && base.contains(key) && base[key].is_table())
      merge(*base[key].as_table(), *value.as_table());
    else
      base.insert_or_assign(key, value);
  }
}

std::vector<double> number_list(const toml::table& t, const std::string& key,
                                const std::string& where) {
  const toml::array* a = t[key].as_array();
  require(a != nullptr && !a->empty(),
          fmt::format("{}: {} must be a non-empty array of numbers", where, key));
  std::vector<double> v;
  for (const auto& e : *a) {
    const auto x = e.value<double>();
    require(x.has_value() && std::isfinite(*x) && *x > 0.0 && *x <= 100.0,
            fmt::format("{}: {} must hold numbers in (0, 100]", where, key));
    v.push_back(*x);
  }
  return v;
}

std::vector<std::uint64_t> seed_list(const toml::table& t, const std::string& where) {
  if (!t.contains("seeds")) return {};
  const toml::array* a = t["seeds"].as_array();
  const std::string range =
      fmt::format("{}: seeds must be an array of 1 … 64 distinct whole numbers in 0 … {}", where,
                  std::numeric_limits<std::int64_t>::max());
  require(a != nullptr && !a->empty() && a->size() <= 64, range);
  std::vector<std::uint64_t> seeds;
  for (const auto& e : *a) {
    const auto x = e.value_exact<std::int64_t>();
    require(x.has_value() && *x >= 0, range);
    const auto s = static_cast<std::uint64_t>(*x);
    require(std::find(seeds.begin(), seeds.end(), s) == seeds.end(),
            fmt::format("{}: seeds holds {} twice", where, s));
    seeds.push_back(s);
  }
  return seeds;
}

int integer(const toml::table& t, const std::string& key, int fallback, int lo, int hi,
            const std::string& where) {
  if (!t.contains(key)) return fallback;
  const auto x = t[key].value_exact<std::int64_t>();
  require(x.has_value() && *x >= lo && *x <= hi,
          fmt::format("{}: {} must be an integer in {} … {}", where, key, lo, hi));
  return static_cast<int>(*x);
}

}  // namespace

bool same_amplitude(double a, double b) {
  return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b));
}

DemoSettings read_demo_settings(const std::string& path, bool quick) {
  toml::table file;
  try {
    file = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}:{}:{}: {}", path, e.source().begin.line, e.source().begin.column,
                            e.description()));
  }
  // [demo] and [quick] are the demo's; everything else is the fit file it hands to the fit.
  toml::table demo = file["demo"].as_table() ? *file["demo"].as_table() : toml::table{};
  toml::table fit = file;
  fit.erase("demo");
  fit.erase("quick");
  if (quick && file["quick"].as_table()) {
    toml::table q = *file["quick"].as_table();
    for (const char* fit_table : {"fit", "parameters", "misfit", "optimizer", "integration"})
      if (q[fit_table].as_table()) {
        toml::table over;
        over.insert_or_assign(fit_table, *q[fit_table].as_table());
        merge(fit, over);
        q.erase(fit_table);
      }
    merge(demo, q);
  }
  if (const toml::table* f = fit["fit"].as_table())
    for (const char* key : {"runs", "validation"})
      require(!f->contains(key),
              fmt::format("{}: fit.{} is set by the demo from demo.amplitudes and "
                          "demo.fit_amplitudes; remove it",
                          path, key));
  const std::string where = path + (quick ? " [demo] with [quick]" : " [demo]");
  static const std::vector<std::string> keys = {
      "scene", "seeds", "amplitudes", "fit_amplitudes", "cycles", "limit_samples", "jobs"};
  for (const auto& [key, value] : demo)
    require(
        std::find(keys.begin(), keys.end(), key.str()) != keys.end(),
        fmt::format("{}: unknown key {} (allowed: {})", where, key.str(), fmt::join(keys, ", ")));
  DemoSettings s;
  s.source = path;
  s.quick = quick;
  const auto scene = demo["scene"].value<std::string>();
  require(scene.has_value() && !scene->empty(),
          fmt::format("{}: scene must name a scene file", where));
  s.scene = (fs::path(path).parent_path() / *scene).lexically_normal().string();
  require(fs::is_regular_file(s.scene),
          fmt::format("{}: scene = \"{}\": {} does not exist", where, *scene, s.scene));
  s.seeds = seed_list(demo, where);
  s.amplitudes = number_list(demo, "amplitudes", where);
  for (std::size_t i = 0; i < s.amplitudes.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      require(!same_amplitude(s.amplitudes[i], s.amplitudes[j]),
              fmt::format("{}: amplitudes holds {:g} twice", where, s.amplitudes[i]));
  s.fit_amplitudes = number_list(demo, "fit_amplitudes", where);
  for (double a : s.fit_amplitudes)
    require(std::any_of(s.amplitudes.begin(), s.amplitudes.end(),
                        [&](double b) { return same_amplitude(a, b); }),
            fmt::format("{}: fit_amplitudes holds {:g}, which is not in amplitudes", where, a));
  s.cycles = integer(demo, "cycles", 100, 3, 1'000'000, where);
  s.limit_samples = integer(demo, "limit_samples", 20, 0, 10000, where);
  s.jobs = integer(demo, "jobs", 0, 0, 1024, where);
  s.fit = fit;
  return s;
}

std::string bundled_examples_folder() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  // The build tree (build/<preset>/shakedown, or a build folder at the root) and the install
  // tree (<prefix>/bin/shakedown beside <prefix>/share/shakedown/examples).
  for (const char* rel : {"../../examples", "../examples", SHAKEDOWN_EXAMPLES_FROM_BIN}) {
    const fs::path folder = exe.parent_path() / rel;
    if (fs::is_regular_file(folder / "demo.toml", ec)) return fs::weakly_canonical(folder).string();
  }
  return {};
}

std::string default_demo_settings() {
  std::error_code ec;
  if (fs::is_regular_file("examples/demo.toml", ec))
    return fs::weakly_canonical("examples/demo.toml").string();
  const std::string bundled = bundled_examples_folder();
  if (!bundled.empty()) return (fs::path(bundled) / "demo.toml").string();
  throw Error(fmt::format(
      "cannot find examples/demo.toml (looked in the working directory, beside the program's "
      "build tree and in its install tree's {}): run from the repository root, install "
      "shakedown (cmake --install), or pass --settings FILE",
      SHAKEDOWN_EXAMPLES_FROM_BIN));
}

std::string demo_fit_file(const DemoSettings& s, const std::vector<std::string>& fit_files,
                          const std::vector<std::string>& validation_files) {
  toml::table t = s.fit;
  toml::array fit, validation;
  for (const auto& f : fit_files) fit.push_back(f);
  for (const auto& f : validation_files) validation.push_back(f);
  if (!t["fit"].as_table()) t.insert_or_assign("fit", toml::table{});
  t["fit"].as_table()->insert_or_assign("runs", fit);
  t["fit"].as_table()->insert_or_assign("validation", validation);
  std::ostringstream out;
  out << "# written by shakedown demo from " << s.source << "\n" << t << "\n";
  return out.str();
}

}  // namespace shakedown::pipeline
