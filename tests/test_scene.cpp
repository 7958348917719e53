// Scene files: defaults, SI scaling, round trip through to_toml, every rejection a user can
// cause, overrides, and the integrators' stable time-step factors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "dem/scene/scene.hpp"

namespace shakedown::dem {
namespace {

// Every field, so that a round trip that loses one fails. Keep in step with scene.hpp.
void expect_same_scene(const Scene& a, const Scene& b) {
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.grains.count, b.grains.count);
  EXPECT_EQ(a.grains.mean_radius, b.grains.mean_radius);
  EXPECT_EQ(a.grains.radius_std_fraction, b.grains.radius_std_fraction);
  EXPECT_EQ(a.grains.truncation_sigmas, b.grains.truncation_sigmas);
  EXPECT_EQ(a.grains.density, b.grains.density);
  EXPECT_EQ(a.grains.seed, b.grains.seed);
  EXPECT_EQ(a.contact.normal_law, b.contact.normal_law);
  EXPECT_EQ(a.contact.k_n, b.contact.k_n);
  EXPECT_EQ(a.contact.k_t, b.contact.k_t);
  EXPECT_EQ(a.contact.friction, b.contact.friction);
  EXPECT_EQ(a.contact.damping_rate, b.contact.damping_rate);
  EXPECT_EQ(a.contact.allow_attraction, b.contact.allow_attraction);
  EXPECT_EQ(a.walls.mass, b.walls.mass);
  EXPECT_EQ(a.walls.damping_rate, b.walls.damping_rate);
  EXPECT_EQ(a.preparation.from_file, b.preparation.from_file);
  EXPECT_EQ(a.preparation.initial_packing_fraction, b.preparation.initial_packing_fraction);
  EXPECT_EQ(a.preparation.g0, b.preparation.g0);
  EXPECT_EQ(a.preparation.gf_over_g0, b.preparation.gf_over_g0);
  EXPECT_EQ(a.preparation.field_period, b.preparation.field_period);
  EXPECT_EQ(a.preparation.rest_kinetic_energy, b.preparation.rest_kinetic_energy);
  EXPECT_EQ(a.preparation.stress_tolerance, b.preparation.stress_tolerance);
  EXPECT_EQ(a.preparation.max_time, b.preparation.max_time);
  EXPECT_EQ(a.loading.p0, b.loading.p0);
  EXPECT_EQ(a.loading.amplitude, b.loading.amplitude);
  EXPECT_EQ(a.loading.period, b.loading.period);
  EXPECT_EQ(a.loading.cycles, b.loading.cycles);
  EXPECT_EQ(a.loading.collapse_strain, b.loading.collapse_strain);
  EXPECT_EQ(a.integration.integrator, b.integration.integrator);
  EXPECT_EQ(a.integration.time_step_factor, b.integration.time_step_factor);
  EXPECT_EQ(a.integration.skin, b.integration.skin);
  EXPECT_EQ(a.integration.threads, b.integration.threads);
  EXPECT_EQ(a.output.samples_per_cycle, b.output.samples_per_cycle);
  EXPECT_EQ(a.output.snapshot_every_cycles, b.output.snapshot_every_cycles);
  EXPECT_EQ(a.output.checkpoint_every_cycles, b.output.checkpoint_every_cycles);
  EXPECT_EQ(a.output.energy_ledger, b.output.energy_ledger);
  EXPECT_EQ(a.output.progress_seconds, b.output.progress_seconds);
  EXPECT_EQ(a.output.paraview, b.output.paraview);
}

// Runs `action`, expects shakedown::Error, and checks that what() contains every fragment.
void expect_error(const std::function<void()>& action, std::initializer_list<std::string> parts) {
  try {
    action();
    ADD_FAILURE() << "no shakedown::Error thrown; expected one mentioning " << *parts.begin();
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const std::string& part : parts)
      EXPECT_NE(what.find(part), std::string::npos) << "'" << part << "' missing in: " << what;
  }
}

void expect_scene_error(const std::string& toml, std::initializer_list<std::string> parts) {
  expect_error([&] { parse_scene(toml, "quick.toml"); }, parts);
}

void expect_override_error(const std::string& override_text,
                           std::initializer_list<std::string> parts) {
  expect_error([&] { parse_scene("", "quick.toml", {override_text}); }, parts);
}

// ---- defaults and round trip ----------------------------------------------------------------

TEST(Scene, EmptyFileGivesThePapersDefaults) {
  const Scene s = parse_scene("", "empty.toml");
  expect_same_scene(s, Scene{});
  EXPECT_EQ(s.source, "empty.toml");
  // docs/physics.md §2.6 in reduced units: t0 = 1000 t_s, t_r = 100 t_s, k_t = 0.33 k_n, μ = 0.1,
  // P0 = 6e-4 k_n, g0 = 6.25e-8, 400 disks.
  EXPECT_EQ(s.loading.period, 1000.0);
  EXPECT_EQ(1.0 / s.contact.damping_rate, 100.0);
  EXPECT_EQ(s.contact.k_t, 0.33);
  EXPECT_EQ(s.contact.friction, 0.1);
  EXPECT_EQ(s.loading.p0, 6e-4);
  EXPECT_EQ(s.preparation.g0, 6.25e-8);
  EXPECT_EQ(s.grains.count, 400);
  EXPECT_NO_THROW(validate(Scene{}));
}

TEST(Scene, DefaultsRoundTripThroughToToml) {
  const Scene defaults;
  const std::string text = to_toml(defaults);
  expect_same_scene(parse_scene(text, "resolved.toml"), defaults);
  // Doubles are written as TOML floats, also when integral.
  EXPECT_NE(text.find("mean_radius = 1.0"), std::string::npos) << text;
  EXPECT_NE(text.find("period = 1000.0"), std::string::npos) << text;
  EXPECT_NE(text.find("count = 400\n"), std::string::npos) << text;
}

// The key reference is the schema the reader and writer share: every key the resolved scene
// writes, in its order, with the default it writes, and a meaning for each.
TEST(Scene, KeyReferenceIsTheSchemaWithItsDefaults) {
  const std::vector<shakedown::input::KeyDoc> keys = scene_keys();
  std::istringstream resolved(to_toml(Scene{}));
  std::string line, table;
  std::size_t k = 0;
  while (std::getline(resolved, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      table = line.substr(1, line.size() - 2);
      continue;
    }
    ASSERT_LT(k, keys.size()) << line;
    EXPECT_EQ(keys[k].table, table) << line;
    EXPECT_EQ(keys[k].key + " = " + keys[k].fallback, line.substr(0, line.find("  #"))) << line;
    EXPECT_FALSE(keys[k].meaning.empty()) << line;
    ++k;
  }
  EXPECT_EQ(k, keys.size());
  // A bound that depends on the integrator gives both.
  const auto dt = std::find_if(keys.begin(), keys.end(),
                               [](const auto& key) { return key.key == "time_step_factor"; });
  ASSERT_NE(dt, keys.end());
  EXPECT_NE(dt->allowed.find("with gear5: 0 … 0.12"), std::string::npos) << dt->allowed;
}

TEST(Scene, EveryNonDefaultValueRoundTripsExactly) {
  Scene s;
  s.units = UnitSystem::si;
  s.grains = {12'345,
              7.0e-4 / 3.0,
              0.1 + 0.2,
              4.999999999999999,
              2650.000000000001,
              9'223'372'036'854'775'807ULL};
  s.contact = {NormalLaw::linear, 2e6 / 3.0, std::nextafter(2e6, 0.0), 0.3, 1.0 / 7.0, true};
  s.walls = {1e-300, 3.5};
  s.preparation = {"dir with space/pack \"1\"\\x.h5", 0.6, 0.0, 1.0, 1e-12, 5e-324, 1.0, 1e300};
  s.loading = {5e-7, 0.0, std::numbers::pi, 0, 1.0};
  s.integration = {IntegratorKind::velocity_verlet, 0.286, 2.0, 256};
  s.output = {100'000, 7, false, 1e-3, 0, true};
  ASSERT_NO_THROW(validate(s));
  expect_same_scene(parse_scene(to_toml(s), "resolved.toml"), s);
}

TEST(Scene, SourceIsACommentNotAKey) {
  Scene s;
  s.source = "paper.toml";
  const std::string text = to_toml(s);
  EXPECT_NE(text.find("# source: paper.toml"), std::string::npos);
  EXPECT_EQ(text.find("source ="), std::string::npos);
}

// ---- units ----------------------------------------------------------------------------------

TEST(Scene, SiSceneWithOnlyTheScalesGetsThePapersGroups) {
  const Scene s = parse_scene(
      "units = \"SI\"\n[grains]\nmean_radius = 1e-3\ndensity = 2650\n[contact]\nk_n = 2e6\n",
      "si.toml");
  const double t_s = 1e-3 * std::sqrt(2650.0 / 2e6);
  const double k_n = 2e6;
  // One multiplication or division each: equal to rounding (1e-15 relative).
  EXPECT_NEAR(s.time_scale(), t_s, 1e-15 * t_s);
  EXPECT_NEAR(s.loading.period, 1000 * t_s, 1e-15 * 1000 * t_s);
  EXPECT_NEAR(s.loading.p0, 6e-4 * k_n, 1e-15 * 6e-4 * k_n);
  EXPECT_NEAR(s.contact.k_t, 0.33 * k_n, 1e-15 * 0.33 * k_n);
  EXPECT_NEAR(s.contact.damping_rate, 0.01 / t_s, 1e-15 * 0.01 / t_s);
  EXPECT_NEAR(s.preparation.g0, 6.25e-8 / (t_s * t_s), 1e-15 * 6.25e-8 / (t_s * t_s));
  EXPECT_NEAR(s.preparation.field_period, 1000 * t_s, 1e-15 * 1000 * t_s);
  EXPECT_NEAR(s.preparation.max_time, 2e6 * t_s, 1e-15 * 2e6 * t_s);
  EXPECT_EQ(s.walls.mass, 0.0);  // 0 = auto stays auto
  EXPECT_EQ(s.walls.damping_rate, 0.0);
  // Dimensionless keys are not scaled.
  EXPECT_EQ(s.contact.friction, 0.1);
  EXPECT_EQ(s.loading.amplitude, 0.01);
  EXPECT_EQ(s.integration.time_step_factor, Scene{}.integration.time_step_factor);
  EXPECT_EQ(s.integration.skin, Scene{}.integration.skin);
  EXPECT_EQ(s.preparation.rest_kinetic_energy, Scene{}.preparation.rest_kinetic_energy);
  EXPECT_EQ(s.output.progress_seconds, 10.0);  // wall-clock seconds in both systems
}

TEST(Scene, SiDefaultScalesAndExplicitValuesAreNotRescaled) {
  const Scene s =
      parse_scene("units = \"SI\"\n[loading]\nperiod = 2\n[walls]\nmass = 0.5\n", "si.toml");
  EXPECT_EQ(s.grains.mean_radius, 1e-3);
  EXPECT_EQ(s.grains.density, 2650.0);
  EXPECT_EQ(s.contact.k_n, 2e6);
  EXPECT_EQ(s.loading.period, 2.0);
  EXPECT_EQ(s.walls.mass, 0.5);
  // to_toml writes the resolved values; reading them back must not scale them again.
  expect_same_scene(parse_scene(to_toml(s), "resolved.toml"), s);
}

TEST(Scene, SiWallMassDefaultScalesWithRhoLambdaSquared) {
  // A reduced wall mass given explicitly in SI is taken as is; only defaults scale. The
  // default is 0 (auto), which must stay 0 for any scales.
  const Scene s =
      parse_scene("units = \"SI\"\n[grains]\nmean_radius = 0.01\ndensity = 1000\n", "si.toml");
  EXPECT_EQ(s.walls.mass, 0.0);
  EXPECT_NEAR(s.time_scale(), 0.01 * std::sqrt(1000 / 2e6), 1e-18);
}

TEST(Scene, UnitLabels) {
  Scene reduced;
  EXPECT_EQ(reduced.time_scale(), 1.0);
  EXPECT_EQ(reduced.length_unit(), "lambda");
  EXPECT_EQ(reduced.stress_unit(), "k_n");
  EXPECT_EQ(reduced.time_unit(), "t_s");
  EXPECT_EQ(reduced.energy_unit(), "k_n*lambda^2");
  Scene si;
  si.units = UnitSystem::si;
  EXPECT_EQ(si.length_unit(), "m");
  EXPECT_EQ(si.stress_unit(), "Pa");
  EXPECT_EQ(si.time_unit(), "s");
  EXPECT_EQ(si.energy_unit(), "J/m");
}

TEST(Scene, ReducedUnitsFixTheScales) {
  expect_scene_error("[grains]\nmean_radius = 2.0\n",
                     {"quick.toml", "grains.mean_radius = 2", "units = \"SI\""});
  expect_scene_error("[grains]\ndensity = 2650\n", {"grains.density = 2650", "units = \"SI\""});
  expect_scene_error("[contact]\nk_n = 2e6\n", {"contact.k_n = 2000000", "units = \"SI\""});
  expect_scene_error("[contact]\nk_n = -1\n", {"contact.k_n = -1", "units = \"SI\""});
  // 1, written as an integer or a float, is allowed.
  EXPECT_NO_THROW(
      parse_scene("[grains]\nmean_radius = 1\ndensity = 1.0\n[contact]\nk_n = 1\n", "quick.toml"));
  Scene s;
  s.grains.mean_radius = 0.5;
  expect_error([&] { validate(s); }, {"scene: grains.mean_radius = 0.5", "units = \"SI\""});
}

// ---- rejections -----------------------------------------------------------------------------

TEST(SceneErrors, UnknownKeyNamesItAndTheAllowedKeys) {
  expect_scene_error(
      "[contact]\nfrictoin = 0.2\n",
      {"quick.toml:2:1", "contact.frictoin", "allowed keys of [contact]",
       "normal_law, k_n, k_t, friction, damping_rate, allow_attraction", "did you mean friction?"});
  expect_scene_error("unit = \"SI\"\n",
                     {"unknown top-level key unit", "[grains]", "did you mean units?"});
}

TEST(SceneErrors, UnknownTableNamesItAndTheAllowedTables) {
  expect_scene_error(
      "[contacts]\nk_n = 1\n",
      {"quick.toml:1:", "unknown table [contacts]", "[grains], [contact], [walls]",
       "[preparation], [loading], [integration], [output]", "did you mean contact?"});
  expect_scene_error("[contact.extra]\nx = 1\n", {"contact.extra", "allowed keys of [contact]"});
  expect_scene_error("contact = 5\n", {"contact must be a table", "integer"});
}

TEST(SceneErrors, WrongTypeNamesKeyExpectedAndFound) {
  expect_scene_error("[grains]\ncount = 400.0\n",
                     {"quick.toml:2:9", "grains.count", "must be an integer",
                      "found a floating-point number (400.0)"});
  expect_scene_error("[contact]\nfriction = \"0.1\"\n",
                     {"contact.friction", "must be a number", "found a string"});
  expect_scene_error("[contact]\nallow_attraction = 1\n",
                     {"contact.allow_attraction", "must be a boolean", "found an integer (1)"});
  expect_scene_error("[contact]\nnormal_law = 1\n",
                     {"contact.normal_law", "must be a string", "\"overlap_area\", \"linear\""});
  expect_scene_error("[loading]\np0 = [1, 2]\n", {"loading.p0", "found an array"});
  expect_scene_error("[grains]\nseed = 1.5\n", {"grains.seed", "integer"});
  expect_scene_error("units = 1\n", {"units must be a string", "\"reduced\", \"SI\""});
}

TEST(SceneErrors, OutOfRangeNamesFileKeyAndRange) {
  expect_scene_error("[contact]\nfriction = -0.1\n",
                     {"quick.toml: contact.friction = -0.1 is out of range: allowed 0 … 10"});
  expect_scene_error("[contact]\ndamping_rate = -1e-3\n",
                     {"contact.damping_rate = -0.001", "allowed ≥ 0"});
  expect_scene_error("[grains]\ncount = 1\n", {"grains.count = 1", "allowed 2 … 10000000"});
  // Too large for int: caught before narrowing.
  expect_scene_error("[grains]\ncount = 1000000000000\n",
                     {"grains.count = 1000000000000", "allowed 2 … 10000000"});
  expect_scene_error("[grains]\nseed = -1\n", {"grains.seed = -1", "allowed 0 … "});
  expect_scene_error("[loading]\nperiod = 0\n", {"loading.period = 0", "allowed > 0"});
  expect_scene_error("[preparation]\nstress_tolerance = 0\n",
                     {"preparation.stress_tolerance = 0", "allowed 0 … 1 (0 excluded)"});
  expect_scene_error("[integration]\nthreads = 0\n", {"integration.threads = 0", "1 … 256"});
  expect_scene_error("[output]\nsamples_per_cycle = 3\n",
                     {"output.samples_per_cycle = 3", "4 … 100000"});
}

TEST(SceneErrors, NegativeNormalStiffness) {
  expect_scene_error("units = \"SI\"\n[contact]\nk_n = -2e6\n",
                     {"quick.toml: contact.k_n = -2000000", "allowed > 0"});
  expect_scene_error("units = \"SI\"\n[contact]\nk_n = 0\n", {"contact.k_n = 0", "allowed > 0"});
}

TEST(SceneErrors, ParaviewNeedsSnapshots) {
  expect_scene_error(
      "[output]\nparaview = true\n",
      {"quick.toml: output.paraview = true", "output.snapshot_every_cycles = 0", "1 … 10000000"});
  EXPECT_NO_THROW(parse_scene("[output]\nparaview = true\nsnapshot_every_cycles = 2\n", "q.toml"));
}

TEST(SceneErrors, TangentialStiffnessAtMostTenNormal) {
  expect_scene_error("[contact]\nk_t = 10.5\n", {"contact.k_t = 10.5", "allowed 0 … 10", "k_n·10"});
  expect_scene_error("units = \"SI\"\n[contact]\nk_t = 3e7\n",
                     {"contact.k_t = 30000000", "allowed 0 … 20000000", "k_n·10"});
  EXPECT_NO_THROW(parse_scene("[contact]\nk_t = 10\n", "quick.toml"));
  expect_scene_error("[contact]\nk_t = -0.1\n", {"contact.k_t = -0.1"});
}

TEST(SceneErrors, NonFiniteNumbers) {
  expect_scene_error("[contact]\nfriction = nan\n", {"contact.friction = nan", "not a finite"});
  expect_scene_error("[loading]\np0 = inf\n", {"loading.p0 = inf", "not a finite", "> 0"});
  expect_scene_error("[walls]\ndamping_rate = +inf\n", {"walls.damping_rate = inf"});
}

TEST(SceneErrors, TimeStepAboveTheIntegratorsLimit) {
  const double gear = stable_time_step_factor(IntegratorKind::gear5);
  const double verlet = stable_time_step_factor(IntegratorKind::velocity_verlet);
  expect_scene_error("[integration]\nintegrator = \"gear5\"\ntime_step_factor = 0.13\n",
                     {"integration.time_step_factor = 0.13", "allowed 0 … 0.12", "gear5"});
  expect_scene_error(
      "[integration]\nintegrator = \"velocity_verlet\"\ntime_step_factor = 0.3\n",
      {"integration.time_step_factor = 0.3", "allowed 0 … 0.286", "velocity_verlet"});
  expect_scene_error("[integration]\ntime_step_factor = 0\n",
                     {"integration.time_step_factor = 0", "(0 excluded"});
  // The limits themselves are allowed.
  Scene s;
  s.integration.integrator = IntegratorKind::gear5;
  s.integration.time_step_factor = gear;
  EXPECT_NO_THROW(validate(s));
  s.integration.integrator = IntegratorKind::velocity_verlet;
  s.integration.time_step_factor = verlet;
  EXPECT_NO_THROW(validate(s));
  // Verlet's limit is not gear5's.
  s.integration.integrator = IntegratorKind::gear5;
  expect_error([&] { validate(s); }, {"integration.time_step_factor = 0.286", "gear5"});
}

TEST(SceneErrors, BadEnumListsAllowedValues) {
  expect_scene_error(
      "[contact]\nnormal_law = \"hertz\"\n",
      {"quick.toml:2:", "contact.normal_law = \"hertz\"", "\"overlap_area\", \"linear\""});
  expect_scene_error("[integration]\nintegrator = \"rk4\"\n",
                     {"integration.integrator = \"rk4\"", "\"gear5\", \"velocity_verlet\""});
  expect_scene_error("units = \"si\"\n", {"units = \"si\"", "\"reduced\", \"SI\""});
  Scene s;
  s.contact.normal_law = static_cast<NormalLaw>(7);
  expect_error([&] { validate(s); }, {"contact.normal_law", "invalid value (7)", "\"linear\""});
}

TEST(SceneErrors, SyntaxErrorGivesFileLineAndColumn) {
  expect_scene_error("[grains]\ncount = 400\nseed = \n", {"quick.toml:3:", "TOML syntax error"});
  expect_scene_error("[grains\n", {"quick.toml:1:", "TOML syntax error"});
}

TEST(SceneErrors, MissingFile) {
  expect_error([] { read_scene("/nonexistent/dir/scene.toml"); },
               {"cannot read scene file /nonexistent/dir/scene.toml"});
}

TEST(SceneErrors, CodeBuiltSceneIsValidatedToo) {
  Scene s;
  s.loading.p0 = -1;
  expect_error([&] { validate(s); }, {"scene: loading.p0 = -1 is out of range: allowed > 0"});
  s = Scene{};
  s.grains.seed = std::numeric_limits<std::uint64_t>::max();
  expect_error([&] { validate(s); }, {"grains.seed", "9223372036854775807"});
}

// ---- files and overrides --------------------------------------------------------------------

TEST(Scene, ReadsAFileAndAppliesOverrides) {
  const auto path = std::filesystem::temp_directory_path() / "shakedown_test_scene.toml";
  {
    std::ofstream out(path);
    out << "# a quick run\n[loading]\ncycles = 3\namplitude = 0.1\n";
  }
  const Scene s = read_scene(path.string(), {"loading.cycles=5"});
  EXPECT_EQ(s.source, path.string());
  EXPECT_EQ(s.loading.cycles, 5);  // the override wins over the file
  EXPECT_EQ(s.loading.amplitude, 0.1);
  std::filesystem::remove(path);
}

TEST(Scene, Overrides) {
  const Scene s =
      parse_scene("[contact]\nfriction = 0.3\n", "quick.toml",
                  {"loading.cycles=5", "contact.normal_law=\"linear\"",
                   "integration.integrator=velocity_verlet", "integration.time_step_factor = 0.2",
                   " contact.friction = 0.5 ", "preparation.from_file=packs/p 1.h5",
                   "output.energy_ledger=false", "walls.mass=2"});
  EXPECT_EQ(s.loading.cycles, 5);
  EXPECT_EQ(s.contact.normal_law, NormalLaw::linear);
  EXPECT_EQ(s.integration.integrator, IntegratorKind::velocity_verlet);
  EXPECT_EQ(s.integration.time_step_factor, 0.2);
  EXPECT_EQ(s.contact.friction, 0.5);
  EXPECT_EQ(s.preparation.from_file, "packs/p 1.h5");
  EXPECT_FALSE(s.output.energy_ledger);
  EXPECT_EQ(s.walls.mass, 2.0);

  // units=SI as an override switches the defaults to SI, as in a file.
  const Scene si = parse_scene("", "quick.toml", {"units=SI", "contact.k_n=1e6"});
  EXPECT_EQ(si.units, UnitSystem::si);
  EXPECT_EQ(si.contact.k_n, 1e6);
  EXPECT_NEAR(si.loading.p0, 6e-4 * 1e6, 1e-15 * 6e2);
  // Later overrides win over earlier ones.
  EXPECT_EQ(parse_scene("", "q", {"loading.cycles=5", "loading.cycles=6"}).loading.cycles, 6);
}

TEST(SceneErrors, BadOverridesNameTheOverride) {
  expect_override_error("loading.cycles", {"override \"loading.cycles\"", "malformed"});
  expect_override_error("=5", {"override \"=5\"", "malformed"});
  expect_override_error("loading.cycles=", {"override \"loading.cycles=\"", "malformed"});
  expect_override_error("a.b.c=1", {"override \"a.b.c=1\"", "malformed"});
  expect_override_error("loading.cycles=abc", {"override \"loading.cycles=abc\"", "TOML value"});
  expect_override_error("loading.cyclez=5", {"override \"loading.cyclez=5\"",
                                             "unknown key loading.cyclez", "did you mean cycles?"});
  expect_override_error("load.cycles=5", {"override \"load.cycles=5\"", "unknown table [load]"});
  expect_override_error("loading.cycles=5.5",
                        {"override \"loading.cycles=5.5\"", "loading.cycles must be an integer"});
  expect_override_error("contact.normal_law=hertz",
                        {"override \"contact.normal_law=hertz\"", "\"overlap_area\", \"linear\""});
  expect_override_error("loading.cycles=-1", {"loading.cycles = -1", "0 … 10000000"});
  expect_error([] { parse_scene("contact = 1\n", "quick.toml", {"contact.k_t=0.1"}); },
               {"override \"contact.k_t=0.1\"", "not a table"});
}

// ---- stable time step -----------------------------------------------------------------------
//
// Independent single-oscillator integrators, x'' = −ω² x − 2 ζ ω x' with h = ω dt, to check
// the constants of stable_time_step_factor(). dt = factor × 2π/ω, so h = 2π × factor.

// Gear's fifth-order predictor–corrector in Nordsieck form, r_k = dt^k/k! d^k x/dt^k.
// Returns max |x| / x0 over `steps` (stops early once it exceeds 1e30).
double gear5_max_amplitude(double factor, double zeta, long steps) {
  constexpr double alpha[6] = {3.0 / 20, 251.0 / 360, 1.0, 11.0 / 18, 1.0 / 6, 1.0 / 60};
  const double h = 2 * std::numbers::pi * factor;
  // x = cos(ω t) at t = 0: consistent derivatives of the undamped motion.
  double r[6] = {1, 0, -h * h / 2, 0, std::pow(h, 4) / 24, 0};
  double max_amplitude = 1;
  for (long step = 0; step < steps && max_amplitude < 1e30; ++step) {
    for (int k = 0; k < 5; ++k)  // Pascal-triangle predictor
      for (int j = 4; j >= k; --j) r[j] += r[j + 1];
    // Δ = dt²/2 · a(x_p, v_p) − r2_p, with dt²/2 a = −h²/2 r0 − ζ h r1.
    const double delta = -h * h / 2 * r[0] - zeta * h * r[1] - r[2];
    for (int k = 0; k < 6; ++k) r[k] += alpha[k] * delta;
    max_amplitude = std::max(max_amplitude, std::abs(r[0]));
  }
  return max_amplitude;
}

double verlet_max_amplitude(double factor, long steps) {
  const double h = 2 * std::numbers::pi * factor;  // time in units of 1/ω
  double x = 1, v = 0, a = -x, max_amplitude = 1;
  for (long step = 0; step < steps && max_amplitude < 1e30; ++step) {
    v += 0.5 * h * a;
    x += h * v;
    a = -x;
    v += 0.5 * h * a;
    max_amplitude = std::max(max_amplitude, std::abs(x));
  }
  return max_amplitude;
}

// True limits, from the eigenvalues of the amplification matrices (see scene.cpp):
// Verlet ω dt = 2; gear5 ω dt = 0.840168, where a parasitic root leaves the unit circle.
constexpr double kVerletTrueLimit = 1 / std::numbers::pi;
constexpr double kGear5TrueLimit = 0.840168 / (2 * std::numbers::pi);  // 0.133717

TEST(StableTimeStep, ConstantsAreNinetyPercentOfTheTrueLimits) {
  for (const auto& [kind, limit] : {std::pair{IntegratorKind::gear5, kGear5TrueLimit},
                                    std::pair{IntegratorKind::velocity_verlet, kVerletTrueLimit}}) {
    const double factor = stable_time_step_factor(kind);
    EXPECT_LE(factor, 0.9 * limit);
    EXPECT_GT(factor, 0.9 * limit - 0.001);  // rounded down to 3 significant digits
  }
}

TEST(StableTimeStep, VerletBoundedAtTheFactorAndUnstableAbove) {
  // Velocity Verlet conserves a shadow energy: |x| never exceeds x0 = 1 below the limit.
  EXPECT_LT(verlet_max_amplitude(stable_time_step_factor(IntegratorKind::velocity_verlet), 100'000),
            1.5);
  EXPECT_GT(verlet_max_amplitude(1.2 * kVerletTrueLimit, 100'000), 10);
}

TEST(StableTimeStep, Gear5BoundedAtTheFactorAndUnstableAbove) {
  // Gear5's principal root is weakly anti-damped at every step (see the next test), so the
  // bounded check uses a light damping ratio ζ = 0.01 (the paper's contacts have 0.003–0.02),
  // which outweighs it at the returned factor (decay ζh = 7.5e-3 vs. growth 4.3e-3 per step).
  // Above the true limit the parasitic root grows by ~25 % per step, damped or not. (Damping
  // also moves the boundary: at ζ = 0.01 it is at factor 0.127, still above the constant.)
  const double factor = stable_time_step_factor(IntegratorKind::gear5);
  EXPECT_LT(gear5_max_amplitude(factor, 0.01, 100'000), 1.5);
  EXPECT_GT(gear5_max_amplitude(1.2 * kGear5TrueLimit, 0.01, 100'000), 10);
  EXPECT_GT(gear5_max_amplitude(1.2 * kGear5TrueLimit, 0.0, 100'000), 10);
}

TEST(StableTimeStep, Gear5UndampedDriftIsWeakAtTheDefaultFactor) {
  // Documents the weak instability: the principal eigenvalue at h = 2π·0.05 has
  // |λ| = 1 + 6.36e-6, so 10^5 undamped steps grow the amplitude by exp(0.636) = 1.889.
  // It is why gear5 needs some physical damping in long runs, whatever the time step.
  const double growth = gear5_max_amplitude(0.05, 0.0, 100'000);
  EXPECT_NEAR(growth, 1.889, 0.02);
  // Within one load cycle of the paper (~ 2500 steps) it is negligible.
  EXPECT_LT(gear5_max_amplitude(0.05, 0.0, 2'500), 1.02);
}

}  // namespace
}  // namespace shakedown::dem
