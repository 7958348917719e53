#include "pipeline/demo_settings.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/key_reference.hpp"
#include "common/toml_input.hpp"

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

/// demo.refine and its options; none when refine is absent or 0.
template <typename From>
std::optional<calibration::RefineOptions> read_refinement(const From& from, const DemoSettings& s) {
  const double ratio = from("refine").has("refine")
                           ? from("refine").number("refine", 0.0, input::closed(0.0, 100.0))
                           : 0.0;
  const std::vector<std::string> options = {"refine_runs", "refine_core_hours", "refine_rounds",
                                            "refine_samples", "refine_onsets"};
  if (ratio == 0.0) {
    for (const std::string& key : options)
      require(!from(key).has(key),
              fmt::format("{} needs demo.refine > 1 (e.g. refine = 1.5)", from(key).where(key)));
    return std::nullopt;
  }
  require(ratio > 1.0, fmt::format("{} = {:g} is out of range: allowed 0 (none) or > 1 … 100",
                                   from("refine").where("refine"), ratio));
  require(!s.seeds.empty(),
          fmt::format("{}: the refinement adds samples where an ensemble splits, so it needs "
                      "demo.seeds",
                      from("refine").where("refine")));
  calibration::RefineOptions r;
  r.ratio = ratio;
  r.max_runs = static_cast<int>(from("refine_runs").integer("refine_runs", 0, 0, 1'000'000));
  r.max_core_seconds =
      3600.0 * from("refine_core_hours").number("refine_core_hours", 0.0, input::closed(0.0, 1e6));
  r.max_rounds =
      static_cast<int>(from("refine_rounds").integer("refine_rounds", r.max_rounds, 1, 100));
  r.samples_per_round = static_cast<int>(
      from("refine_samples").integer("refine_samples", r.samples_per_round, 1, 1000));
  if (from("refine_onsets").has("refine_onsets")) {
    r.onsets.clear();
    for (const std::string& name : from("refine_onsets").texts("refine_onsets")) {
      const auto it = std::find_if(calibration::kOnsets.begin(), calibration::kOnsets.end(),
                                   [&](calibration::Onset o) {
                                     std::string spaced = name;
                                     std::replace(spaced.begin(), spaced.end(), '_', ' ');
                                     return calibration::to_string(o) == spaced;
                                   });
      require(it != calibration::kOnsets.end(),
              fmt::format("{} holds \"{}\": allowed plastic_shakedown, ratcheting, "
                          "incremental_collapse",
                          from("refine_onsets").where("refine_onsets"), name));
      r.onsets.push_back(*it);
    }
    require(!r.onsets.empty(), fmt::format("{} is empty: name at least one onset",
                                           from("refine_onsets").where("refine_onsets")));
  }
  const std::size_t first_pass = s.seeds.size() * s.amplitudes.size();
  require(
      r.max_runs == 0 || static_cast<std::size_t>(r.max_runs) >= first_pass,
      fmt::format("{} = {} is fewer than the first pass's {} runs (seeds × amplitudes): "
                  "allowed 0 (no limit) or {} … 1000000",
                  from("refine_runs").where("refine_runs"), r.max_runs, first_pass, first_pass));
  calibration::validate(r, s.source + ": demo.refine");
  return r;
}

}  // namespace

std::vector<input::KeyDoc> demo_settings_keys() {
  const DemoSettings d;
  const calibration::RefineOptions r;
  return {
      {"demo", "scene", "string", "required", "an existing file, relative to the settings file",
       "the DEM scene of every sample and run"},
      {"demo", "seeds", "array of integers", "the scene's own seed",
       "1 … 64 distinct seeds, each 0 … 9223372036854775807",
       "one sample per seed (grains.seed): an ensemble per amplitude"},
      {"demo", "amplitudes", "array of numbers", "required", "each 0 … 100 (0 excluded), distinct",
       "the Δσ swept on every sample"},
      {"demo", "fit_amplitudes", "array of numbers", "required", "each one of amplitudes",
       "the amplitudes fitted; the others validate the fit"},
      {"demo", "cycles", "integer", std::to_string(d.cycles), "3 … 1000000", "load cycles per run"},
      {"demo", "limit_samples", "integer", std::to_string(d.limit_samples), "0 … 10000",
       "parameter vectors drawn from the fit's covariance for the spread of the model's limits"},
      {"demo", "jobs", "integer", std::to_string(d.jobs), "0 … 1024",
       "DEM runs at a time; 0: one per core"},
      {"demo", "refine", "number", "0 (no refinement)", "0, or > 1 … 100",
       "refine the DEM sweep until each onset's 90 % interval spans at most this factor (needs "
       "seeds; docs/calibration.md \"Refining a sweep\")"},
      {"demo", "refine_runs", "integer", "0 (no limit)", "0 … 1000000",
       "refine: DEM runs of the whole sweep at most"},
      {"demo", "refine_core_hours", "number", "0 (no limit)", "0 … 1000000",
       "refine: core-hours of the sweep's runs at most"},
      {"demo", "refine_rounds", "integer", std::to_string(r.max_rounds), "1 … 100",
       "refine: rounds after the first pass at most"},
      {"demo", "refine_samples", "integer", std::to_string(r.samples_per_round), "1 … 1000",
       "refine: samples added per round where an ensemble splits"},
      {"demo", "refine_onsets", "array of strings", "all three",
       "plastic_shakedown, ratcheting, incremental_collapse", "refine: the onsets to narrow"},
      {"demo", "reference_limits", "string", "none",
       "an existing limits table (a sweep's sweep_limits.csv), relative to the settings file",
       "a larger sweep's onsets (the calibration study's) that the report compares the DEM's "
       "with"},
  };
}

DemoSettings read_demo_settings(const std::string& path, bool quick) {
  const toml::table file = input::parse_toml_file(path);
  // [demo] and [quick] are the demo's; everything else is the fit file it hands to the fit.
  toml::table fit = file;
  fit.erase("demo");
  fit.erase("quick");
  if (quick && file["quick"].as_table()) {
    const toml::table& q = *file["quick"].as_table();
    for (const char* fit_table : {"fit", "parameters", "misfit", "optimizer", "integration"})
      if (q[fit_table].as_table()) {
        toml::table over;
        over.insert_or_assign(fit_table, *q[fit_table].as_table());
        merge(fit, over);
      }
  }
  if (const toml::table* f = fit["fit"].as_table())
    for (const char* key : {"runs", "validation"})
      if (f->contains(key))
        throw Error(
            fmt::format("{}: fit.{} is set by the demo from demo.amplitudes and "
                        "demo.fit_amplitudes; remove it",
                        input::position(*f->get(key), path), key));
  // The keys are read from the file's own tables (a copied toml++ node loses its position):
  // from [quick] when it sets the key and the run is quick, else from [demo].
  const std::vector<std::string> keys = input::key_names(demo_settings_keys(), "demo");
  std::vector<std::string> quick_keys = keys;
  for (const char* t : {"fit", "parameters", "misfit", "optimizer", "integration"})
    quick_keys.push_back(t);
  const input::Table demo_table(file["demo"].as_table(), "demo", path, keys);
  const input::Table quick_table(file["quick"].as_table(), "quick", path, quick_keys);
  auto from = [&](std::string_view key) -> const input::Table& {
    return quick && quick_table.has(key) ? quick_table : demo_table;
  };
  DemoSettings s;
  s.source = path;
  s.quick = quick;
  const std::string scene = from("scene").required_text("scene");
  s.scene = (fs::path(path).parent_path() / scene).lexically_normal().string();
  require(fs::is_regular_file(s.scene), fmt::format("{} = \"{}\": {} does not exist",
                                                    from("scene").where("scene"), scene, s.scene));
  if (from("seeds").has("seeds")) {
    const std::vector<std::int64_t> seeds =
        from("seeds").integers("seeds", 0, std::numeric_limits<std::int64_t>::max());
    require(!seeds.empty() && seeds.size() <= 64,
            fmt::format("{} must hold 1 … 64 seeds (it holds {})", from("seeds").where("seeds"),
                        seeds.size()));
    for (const std::int64_t x : seeds) {
      const auto seed = static_cast<std::uint64_t>(x);
      require(std::find(s.seeds.begin(), s.seeds.end(), seed) == s.seeds.end(),
              fmt::format("{} holds {} twice", from("seeds").where("seeds"), seed));
      s.seeds.push_back(seed);
    }
  }
  const input::Bounds amplitude = input::above_up_to(0.0, 100.0).in("(Δσ / P0)");
  s.amplitudes = from("amplitudes").number_array("amplitudes", amplitude);
  for (std::size_t i = 0; i < s.amplitudes.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      require(!run_file::same_loading_value(s.amplitudes[i], s.amplitudes[j]),
              fmt::format("{} holds {:g} twice", from("amplitudes").where("amplitudes"),
                          s.amplitudes[i]));
  s.fit_amplitudes = from("fit_amplitudes").number_array("fit_amplitudes", amplitude);
  for (double a : s.fit_amplitudes)
    require(std::any_of(s.amplitudes.begin(), s.amplitudes.end(),
                        [&](double b) { return run_file::same_loading_value(a, b); }),
            fmt::format("{} holds {:g}, which is not in demo.amplitudes",
                        from("fit_amplitudes").where("fit_amplitudes"), a));
  s.cycles = static_cast<int>(from("cycles").integer("cycles", 100, 3, 1'000'000));
  s.limit_samples = static_cast<int>(from("limit_samples").integer("limit_samples", 20, 0, 10000));
  s.jobs = static_cast<int>(from("jobs").integer("jobs", 0, 0, 1024));
  s.refine = read_refinement(from, s);
  if (from("reference_limits").has("reference_limits")) {
    const std::string given = from("reference_limits").required_text("reference_limits");
    const std::string file = (fs::path(path).parent_path() / given).lexically_normal().string();
    const std::string where = from("reference_limits").where("reference_limits");
    require(fs::is_regular_file(file),
            fmt::format("{} = \"{}\": {} does not exist", where, given, file));
    try {
      s.reference = calibration::read_reference_limits(file);
    } catch (const Error& e) {
      throw Error(fmt::format("{} = \"{}\": {}", where, given, e.what()));
    }
  }
  s.fit = fit;
  return s;
}

std::string bundled_examples_folder() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  // The program in the folder it was built in, wherever that folder is (also outside the
  // source tree): the examples it was built from. A copy elsewhere, an installed one above
  // all, does not look there.
  if (fs::equivalent(exe.parent_path(), SHAKEDOWN_BUILD_BIN, ec) &&
      fs::is_regular_file(fs::path(SHAKEDOWN_BUILD_EXAMPLES) / "demo.toml", ec))
    return fs::weakly_canonical(SHAKEDOWN_BUILD_EXAMPLES).string();
  // The install tree: <prefix>/bin/shakedown beside <prefix>/share/shakedown/examples. No
  // other guess: a folder called examples near an installed program (~/examples under the
  // prefix ~/.local, a source tree of another version) is not its examples.
  const fs::path folder = exe.parent_path() / SHAKEDOWN_EXAMPLES_FROM_BIN;
  if (fs::is_regular_file(folder / "demo.toml", ec)) return fs::weakly_canonical(folder).string();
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
