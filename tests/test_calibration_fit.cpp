// Fitting the nested-surface model to DEM runs (calibration/fit.hpp). The "DEM" runs are
// written by the model itself with known parameters, in the file layout dem/ writes, so a
// fit must give those parameters back: exactly without noise, within the spread the noise
// implies with it.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <tuple>

#include "calibration/detail/backbone.hpp"
#include "calibration/detail/fit_misfit.hpp"
#include "calibration/detail/profile.hpp"
#include "calibration/detail/tail_rate.hpp"
#include "calibration/fit.hpp"
#include "calibration/regimes.hpp"
#include "calibration/report.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/limits.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using namespace shakedown;
using namespace shakedown::calibration;

namespace {

template <class F>
std::string error_of(F&& f) {
  return shakedown::testing_support::error_of(std::forward<F>(f), "(no error)");
}

fs::path scratch() {
  static const fs::path dir = shakedown::testing_support::make_scratch_folder("shakedown_fit");
  return dir;
}

constexpr double kP0 = 6e-4, kPeriod = 1000.0;
constexpr int kSurfaces = 6;
// The "true" material: G, K, R_1, R_n, H_1, H_{n−1}, recall, d_0, M_d, the optional
// terms off (viscosity, recall fading κ₀ and floor, densification), the analytic
// backbones' parameters unused (γ_ref, α, ρ) and no threshold on the recall (θ, β, a₀/a).
// At Δσ = 0.05 … 0.3 it yields on 2 … 5 surfaces and ratchets (recall), without reaching
// the failure surface.
const std::vector<double> kTruth = {0.05, 0.08, 4e-6, 1.2e-4, 0.3, 0.01, 0.3, 0.0, 1.0, 0.0,
                                    0.0,  0.0,  0.0,  0.0,    0.0, 0.0,  0.0, 0.0, 0.0};
static_assert(shakedown::calibration::kParameterCount == 19, "kTruth: one value per parameter");

/// A fit spec with every parameter fixed at kTruth (tests then free some). It compares the
/// rate cycle by cycle (dgamma_dN) and neither the tail rate nor a collapse, as fit files
/// did before those measures: the tests of the per-cycle misfit count and weigh its
/// residuals so; recovery_spec() and the tail-rate and collapse tests use the defaults.
FitSpec base_spec() {
  FitSpec s;
  s.source = "test.toml";
  s.weight_dgamma_dN = 1.0;
  s.weight_tail_rate = 0.0;
  s.weight_collapse = 0.0;
  s.surfaces = kSurfaces;
  for (std::size_t i = 0; i < parameter_names().size(); ++i) {
    ParameterSpec p;
    p.name = parameter_names()[i];
    p.value = kTruth[i];
    p.log_scale = i < 6;
    s.parameters.push_back(p);
  }
  s.integration.integrator = plasticity::Integrator::exact;
  return s;
}

void free_parameter(FitSpec& s, const std::string& name, double lower, double upper) {
  for (ParameterSpec& p : s.parameters)
    if (p.name == name) {
      p.fitted = true;
      p.lower = lower;
      p.upper = upper;
      p.value = 0.0;  // start at the centre
      p.has_start = false;
    }
}

/// Writes a "DEM" file in dem/'s layout from the model's own response at amplitude `a`.
/// `noise` > 0 multiplies every compared /cycles value by (1 + noise ξ), ξ ~ N(0, 1), seeded.
std::string write_run(const std::string& name, const std::vector<double>& truth, double a,
                      int cycles, double noise = 0.0, unsigned seed = 1,
                      double collapse_strain = 0.5, bool additive = false,
                      const char* nan_history_column = nullptr) {
  FitSpec s = base_spec();
  const auto model = model_from_parameters(s, truth);
  const auto path = plasticity::cyclic_biaxial_path(kP0, a, kPeriod, cycles);
  plasticity::IntegrationOptions o;
  o.integrator = plasticity::Integrator::exact;
  o.samples_per_cycle = 20;
  o.collapse_strain = collapse_strain;
  plasticity::Response r = plasticity::simulate(model, path, o);
  Table cycles_table = r.cycles;
  cycles_table.columns().push_back(
      {"sliding_fraction_max", "1", "", std::vector<double>(cycles_table.rows(), 0.0)});
  if (noise > 0.0) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> xi(0.0, 1.0);
    for (const char* column :
         {"gamma", "dgamma_dN", "resilient_strain", "loop_dissipation", "eps_v"}) {
      auto& values = cycles_table.columns()[cycles_table.index_of(column)].values;
      double rms = 0.0;  // the misfit's scale s of this measure (first_cycle = 1)
      for (double v : values) rms += v * v / values.size();
      rms = std::sqrt(rms);
      for (double& v : values)
        v = additive ? v + noise * rms * xi(rng) : v * (1.0 + noise * xi(rng));
    }
  }
  const std::string file = (scratch() / name).string();
  io::H5Writer out(file);
  const bool collapsed = r.status == plasticity::RunStatus::collapse;
  run_file::DemRunMeta meta;
  meta.stress_unit = "k_n";
  meta.time_unit = "t_s";
  meta.p0 = kP0;
  meta.amplitude = a;
  meta.period = kPeriod;
  meta.cycles_requested = cycles;
  meta.samples_per_cycle = 20;
  meta.complete = r.complete();
  meta.collapsed = collapsed;
  meta.status = collapsed ? "collapse" : "complete";
  meta.cycles_done = r.cycles_done;
  run_file::write_dem_run_meta(out, meta);
  out.write_table("/cycles", cycles_table);
  if (nan_history_column)  // a damaged file: one NaN in the middle of a history column
    r.history.columns()[r.history.index_of(nan_history_column)].values[5] = NAN;
  out.write_table("/history", r.history);
  out.commit();
  return file;
}

DemRun load_run(const std::string& file) {
  return load_dem_run(file);
}

const std::vector<double> kAmplitudes = {0.05, 0.1, 0.2, 0.3};
constexpr double kValidationAmplitude = 0.15;
constexpr int kCycles = 50;

const std::vector<DemRun>& clean_runs() {
  static const std::vector<DemRun> runs = [] {
    std::vector<DemRun> out;
    for (double a : kAmplitudes)
      out.push_back(load_run(write_run(fmt::format("clean_{}.h5", a), kTruth, a, kCycles)));
    return out;
  }();
  return runs;
}

const DemRun& validation_run() {
  static const DemRun run =
      load_run(write_run("validation.h5", kTruth, kValidationAmplitude, kCycles));
  return run;
}

double relative_error(double value, double truth) {
  return std::abs(value / truth - 1.0);
}

/// The six parameters the cycle data determine (K does not: ε_v is 0 at every cycle end
/// without dilatancy), free within a factor 3 … 5 of the truth.
FitSpec recovery_spec() {
  FitSpec s = base_spec();
  free_parameter(s, "shear_modulus", 0.01, 0.2);
  free_parameter(s, "radius_min", 1e-6, 2e-5);
  free_parameter(s, "radius_max", 6e-5, 3e-4);
  free_parameter(s, "modulus_max", 0.1, 1.0);
  free_parameter(s, "modulus_min", 3e-3, 3e-2);
  free_parameter(s, "recall", 0.0, 1.0);
  s.parameters[6].log_scale = false;
  s.weight_dgamma_dN = FitSpec{}.weight_dgamma_dN;  // the default misfit: the tail rate
  s.weight_tail_rate = FitSpec{}.weight_tail_rate;
  s.max_evaluations = 4000;
  s.global_fraction = 0.5;
  s.relative_tolerance = 1e-12;
  return s;
}

}  // namespace

TEST(DemRunFile, LoaderFillsTheTablesTheFitCompares) {
  // The fit compares /cycles and /history: load_dem_run (dem_run.hpp) promises both.
  const DemRun run = load_dem_run(write_run("loader.h5", kTruth, 0.1, 3));
  EXPECT_EQ(run.cycles, 3);
  EXPECT_EQ(run.cycle_table.rows(), 3u);
  EXPECT_EQ(run.history.rows(), 61u);
  EXPECT_EQ(run.samples_per_cycle, 20);
  // A NaN in the history the fit compares is a damaged file, named by column and row
  // (passed on, it would poison compare and fit).
  for (const char* column : {"q", "gamma", "eps_v"}) {
    const std::string file =
        write_run(fmt::format("nan_{}.h5", column), kTruth, 0.1, 3, 0.0, 1, 0.5, false, column);
    const std::string e = error_of([&] { load_dem_run(file); });
    EXPECT_NE(e.find(fmt::format("/history/{} row 5 is not finite", column)), std::string::npos)
        << e;
  }
}

TEST(ModelFromParameters, GeometricRadiiModuliAndRecallScale) {
  FitSpec s = base_spec();
  const auto m = model_from_parameters(s, kTruth);
  ASSERT_EQ(m.size(), kSurfaces);
  const double ratio_r = std::pow(kTruth[3] / kTruth[2], 1.0 / (kSurfaces - 1));
  const double ratio_h = std::pow(kTruth[5] / kTruth[4], 1.0 / (kSurfaces - 2));
  for (int k = 1; k < kSurfaces; ++k)
    EXPECT_NEAR(m.surfaces[k].radius / m.surfaces[k - 1].radius, ratio_r, 1e-12);
  for (int k = 1; k < kSurfaces - 1; ++k)
    EXPECT_NEAR(m.surfaces[k].modulus / m.surfaces[k - 1].modulus, ratio_h, 1e-12);
  EXPECT_EQ(m.surfaces.back().modulus, 0.0);  // failure surface
  EXPECT_EQ(m.surfaces.back().recall, 0.0);
  // recall = 1 saturates every element exactly at the failure surface: R_j + 1/(ζ_j c_j) = R_n.
  std::vector<double> v = kTruth;
  v[6] = 1.0;
  const auto m1 = model_from_parameters(s, v);
  const auto c = plasticity::element_compliances(m1);
  for (int j = 0; j < kSurfaces - 1; ++j)
    EXPECT_NEAR(m1.surfaces[j].radius + 1.0 / (m1.surfaces[j].recall * c[j]), kTruth[3],
                1e-12 * kTruth[3]);
  // Without a failure surface the moduli run geometrically over all n surfaces.
  s.failure_surface = false;
  const auto m2 = model_from_parameters(s, kTruth);
  EXPECT_DOUBLE_EQ(m2.surfaces.front().modulus, kTruth[4]);
  EXPECT_NEAR(m2.surfaces.back().modulus, kTruth[5], 1e-15);
  // The optional terms reach the model as given (a fit can vary them).
  v = kTruth;
  v[7] = 0.2;    // dilatancy rate, which densification needs
  v[9] = 3e-3;   // viscosity
  v[10] = 0.05;  // recall fading κ₀
  v[11] = 0.25;  // floor
  v[12] = 2.0;   // densification
  s.failure_surface = true;
  const auto m3 = model_from_parameters(s, v);
  EXPECT_EQ(m3.viscosity, 3e-3);
  EXPECT_EQ(m3.recall_fading.strain, 0.05);
  EXPECT_EQ(m3.recall_fading.floor, 0.25);
  EXPECT_EQ(m3.densification.hardening, 2.0);
  EXPECT_TRUE(model_from_parameters(s, kTruth).rate_independent());
  v[11] = 1.5;  // a floor above 1 is not a model
  EXPECT_NE(error_of([&] { model_from_parameters(s, v); }).find("floor"), std::string::npos);
  s.failure_surface = false;
  // Inconsistent values are Errors (the objective counts them as infeasible).
  v = kTruth;
  v[2] = 2 * v[3];  // R_1 > R_n
  EXPECT_NE(error_of([&] { model_from_parameters(s, v); }).find("radius"), std::string::npos);
}

TEST(FitFile, ParsesEveryTableAndResolvesRunsBesideIt) {
  const fs::path dir = scratch() / "fitfile";
  fs::create_directories(dir);
  write_run("fitfile/a.h5", kTruth, 0.1, 2);
  write_run("fitfile/b.h5", kTruth, 0.2, 2);
  const std::string text = R"(
[fit]
runs = ["a.h5"]
validation = ["b.h5"]
surfaces = 4
failure_surface = false
form = "stress"
[parameters.shear_modulus]
bounds = [0.01, 1.0]
[parameters.bulk_modulus]
value = 0.1
[parameters.radius_min]
bounds = [1e-6, 1e-4]
value = 1e-5
[parameters.radius_max]
bounds = [1e-4, 1e-3]
scale = "linear"
[parameters.modulus_max]
value = 0.3
[parameters.modulus_min]
value = 0.01
[parameters.recall]
bounds = [0.0, 2.0]
[misfit]
weights = { gamma = 2, loops = 0.5, tail_rate = 3 }
loop_every = 5
first_cycle = 2
floor_fraction = 0.1
centre = "median"
[optimizer]
global = "GN_ISRES"
local = "LN_SBPLX"
seed = 7
max_evaluations = 500
max_seconds = 10
relative_tolerance = 1e-6
global_fraction = 0.3
[integration]
integrator = "cvode-adams"
rtol = 1e-6
)";
  std::ofstream((dir / "fit.toml").string()) << text;
  const FitSpec s = load_fit_spec((dir / "fit.toml").string());
  ASSERT_EQ(s.fit_runs.size(), 1u);
  EXPECT_EQ(fs::path(s.fit_runs[0]), (dir / "a.h5").lexically_normal());
  EXPECT_EQ(fs::path(s.validation_runs[0]), (dir / "b.h5").lexically_normal());
  EXPECT_EQ(s.surfaces, 4);
  EXPECT_FALSE(s.failure_surface);
  ASSERT_EQ(s.parameters.size(), parameter_names().size());
  EXPECT_TRUE(s.parameters[0].fitted);
  EXPECT_TRUE(s.parameters[0].log_scale);          // moduli log by default
  EXPECT_NEAR(s.parameters[0].value, 0.1, 1e-15);  // start: the log centre
  EXPECT_FALSE(s.parameters[1].fitted);
  EXPECT_DOUBLE_EQ(s.parameters[2].value, 1e-5);  // given start
  EXPECT_FALSE(s.parameters[3].log_scale);        // scale = "linear"
  EXPECT_FALSE(s.parameters[6].log_scale);        // recall linear by default
  EXPECT_DOUBLE_EQ(s.parameters[6].value, 1.0);
  EXPECT_EQ(s.parameters[7].value, 0.0);  // dilatancy_rate default
  EXPECT_EQ(s.parameters[8].value, 1.0);  // dilatancy_ratio default
  EXPECT_EQ(s.weight_gamma, 2.0);
  EXPECT_EQ(s.weight_dgamma_dN, 0.0);  // omitted weights keep their defaults
  EXPECT_EQ(s.weight_tail_rate, 3.0);
  EXPECT_EQ(s.weight_loops, 0.5);
  EXPECT_EQ(s.loop_every, 5);
  EXPECT_EQ(s.first_cycle, 2);
  EXPECT_EQ(s.floor_fraction, 0.1);
  EXPECT_EQ(s.centre, EnsembleCentre::median);
  EXPECT_EQ(s.global_algorithm, "GN_ISRES");
  EXPECT_EQ(s.local_algorithm, "LN_SBPLX");
  EXPECT_EQ(s.seed, 7u);
  EXPECT_EQ(s.max_evaluations, 500);
  EXPECT_EQ(s.max_seconds, 10.0);
  EXPECT_EQ(s.relative_tolerance, 1e-6);
  EXPECT_EQ(s.global_fraction, 0.3);
  EXPECT_FALSE(s.auto_integrator);
  EXPECT_EQ(s.integration.integrator, plasticity::Integrator::cvode_adams);
  EXPECT_EQ(s.integration.relative_tolerance, 1e-6);
}

// The key reference's parameter tables are the parametrisation's, and its weights the
// measures the misfit compares: the parser reads them from the reference.
TEST(FitFile, KeyReferenceHoldsEveryParameterAndMeasure) {
  const std::vector<shakedown::input::KeyDoc> keys = fit_file_keys();
  EXPECT_EQ(shakedown::input::key_names(keys, "parameters"), parameter_names());
  EXPECT_EQ(shakedown::input::key_names(keys, "misfit.weights"), measure_names());
  EXPECT_EQ(shakedown::input::top_level_tables(keys),
            (std::vector<std::string>{"fit", "parameters", "misfit", "optimizer", "integration"}));
  for (const auto& key : keys) EXPECT_FALSE(key.meaning.empty()) << key.table << "." << key.key;
}

TEST(FitFile, ErrorsNameTheFileTheKeyAndTheRange) {
  const fs::path dir = scratch() / "fitfile_errors";
  fs::create_directories(dir);
  write_run("fitfile_errors/a.h5", kTruth, 0.1, 2);
  const std::string head =
      "[fit]\nruns = [\"a.h5\"]\n"
      "[parameters.shear_modulus]\nbounds = [0.01, 1.0]\n"
      "[parameters.bulk_modulus]\nvalue = 0.1\n[parameters.radius_min]\nvalue = 1e-6\n"
      "[parameters.radius_max]\nvalue = 1e-4\n[parameters.modulus_max]\nvalue = 0.3\n"
      "[parameters.modulus_min]\nvalue = 0.01\n";
  auto parse = [&](const std::string& tail) {
    return error_of([&] { parse_fit_spec(head + tail, "f.toml", dir.string()); });
  };
  EXPECT_EQ(parse(""), "(no error)");
  // Unknown keys: file, line (head has 14 lines), column and the key.
  EXPECT_NE(
      parse("[optimizer]\nglobl = \"GN_ISRES\"\n").find("f.toml:16:1: unknown key optimizer.globl"),
      std::string::npos)
      << parse("[optimizer]\nglobl = \"GN_ISRES\"\n");
  EXPECT_NE(parse("[misfit.weights]\ngama = 1\n").find("unknown key misfit.weights.gama"),
            std::string::npos);
  EXPECT_NE(parse("[parameters.recal]\nvalue = 1\n").find("unknown key parameters.recal"),
            std::string::npos);
  EXPECT_NE(parse("[fitting]\n").find("unknown key fit file.fitting"), std::string::npos);
  // Bounds.
  std::string e = error_of([&] {
    std::string t = head;
    t.replace(t.find("[0.01, 1.0]"), 11, "[1.0, 0.01]");
    parse_fit_spec(t, "f.toml", dir.string());
  });
  EXPECT_NE(e.find("f.toml:4:10: parameters.shear_modulus.bounds"), std::string::npos) << e;
  EXPECT_NE(e.find("lower < upper"), std::string::npos) << e;
  e = parse("[parameters.recall]\nbounds = [0, 1]\nscale = \"log\"\n");
  EXPECT_NE(e.find("parameters.recall.bounds"), std::string::npos) << e;
  EXPECT_NE(e.find("lower > 0 on the log scale"), std::string::npos) << e;
  e = parse("[parameters.recall]\nbounds = [-1, 1]\n");
  EXPECT_NE(e.find("f.toml:16:10: parameters.recall.bounds = [-1, 1] is out of range: allowed ≥ 0"),
            std::string::npos)
      << e;
  e = parse("[parameters.recall]\nbounds = [0, 1]\nvalue = 2\n");
  EXPECT_NE(e.find("parameters.recall.value = 2 (the start) must be inside bounds [0, 1]"),
            std::string::npos)
      << e;
  // Unknown algorithm: names the key and lists the valid names.
  e = parse("[optimizer]\nlocal = \"LN_BOBYCA\"\n");
  EXPECT_NE(e.find("f.toml:16:9: optimizer.local = \"LN_BOBYCA\" is not an NLopt algorithm"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("LN_BOBYQA"), std::string::npos) << e;
  EXPECT_NE(e.find("GN_MLSL_LDS"), std::string::npos) << e;
  e = parse("[misfit]\ncentre = \"mode\"\n");
  EXPECT_NE(e.find("f.toml:16:10: misfit.centre"), std::string::npos) << e;
  EXPECT_NE(e.find("\"median\""), std::string::npos) << e;
  // Ranges.
  e = parse("[fit]\n");  // a second [fit] is a TOML error with its position
  EXPECT_NE(e.find("f.toml:15:1"), std::string::npos) << e;
  e = error_of(
      [&] { parse_fit_spec("[fit]\nruns = [\"a.h5\"]\nsurfaces = 0\n", "f.toml", dir.string()); });
  EXPECT_NE(e.find("f.toml:3:12: fit.surfaces = 0 is out of range: allowed 1 … 50"),
            std::string::npos)
      << e;
  EXPECT_NE(parse("[optimizer]\nglobal_fraction = 1.5\n")
                .find("optimizer.global_fraction = 1.5 is out of range: allowed 0 … 1"),
            std::string::npos);
  EXPECT_NE(parse("[integration]\nintegrator = \"rk4\"\n").find("integration.integrator"),
            std::string::npos);
  EXPECT_NE(parse("[misfit]\nloop_every = 0\n")
                .find("misfit.loop_every = 0 is out of range: allowed 1 …"),
            std::string::npos);
  // Missing run file and missing parameter.
  e = error_of([&] { parse_fit_spec("[fit]\nruns = [\"nope.h5\"]\n", "f.toml", dir.string()); });
  EXPECT_NE(e.find("f.toml:2:8: fit.runs names \"nope.h5\": no such file"), std::string::npos) << e;
  e = error_of([&] { parse_fit_spec("[fit]\nruns = [\"a.h5\"]\n", "f.toml", dir.string()); });
  EXPECT_NE(e.find("[parameters.shear_modulus] is missing"), std::string::npos) << e;
}

// A fit file takes the command line's `--set` overrides (`shakedown fit --set`) through the
// TOML layer the scene's use: a parameter's table, a nested table and an array, each checked
// by the fit file's own reader, which names the override when it refuses one.
TEST(FitFile, OverridesReachParameterTablesAndNameThemselves) {
  const fs::path dir = scratch() / "fitfile_overrides";
  fs::create_directories(dir);
  write_run("fitfile_overrides/a.h5", kTruth, 0.1, 2);
  const std::string text =
      "[fit]\nruns = [\"a.h5\"]\n"
      "[parameters.shear_modulus]\nbounds = [0.01, 1.0]\n"
      "[parameters.bulk_modulus]\nvalue = 0.1\n[parameters.radius_min]\nvalue = 1e-6\n"
      "[parameters.radius_max]\nvalue = 1e-4\n[parameters.modulus_max]\nvalue = 0.3\n"
      "[parameters.modulus_min]\nvalue = 0.01\n";
  const FitSpec s = parse_fit_spec(
      text, "f.toml", dir.string(),
      {"parameters.recall.bounds=[0, 0.5]", "misfit.weights.eps_v=2", "optimizer.threads=3"});
  const auto recall = std::find_if(s.parameters.begin(), s.parameters.end(),
                                   [](const ParameterSpec& p) { return p.name == "recall"; });
  ASSERT_NE(recall, s.parameters.end());
  EXPECT_TRUE(recall->fitted);
  EXPECT_EQ(recall->upper, 0.5);
  EXPECT_EQ(s.weight_eps_v, 2.0);
  EXPECT_EQ(s.threads, 3);
  EXPECT_NE(
      error_of([&] {
        parse_fit_spec(text, "f.toml", dir.string(), {"optimizer.max_evaluations=0"});
      }).find("f.toml, override \"optimizer.max_evaluations=0\": optimizer.max_evaluations = 0"),
      std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_fit_spec(text, "f.toml", dir.string(), {"parameters.recal.value=1"});
            }).find("unknown table [parameters.recal]"),
            std::string::npos);
}

TEST(Misfit, ZeroAtTheTruthAndDefinedByTheDocumentedScales) {
  FitSpec s = base_spec();
  s.weight_loops = 1.0;
  s.loop_every = 7;
  const auto truth = model_from_parameters(s, kTruth);
  std::vector<double> r;
  const auto c = compare_runs(s, truth, clean_runs(), true, &r);
  ASSERT_EQ(c.size(), kAmplitudes.size());
  // Residuals: 4 cycle measures (eps_v is 0 at every cycle end: not compared) × 50 cycles,
  // plus 20 samples of the loops of cycles 1, 8, …, 50 (8 loops), per run.
  EXPECT_EQ(r.size(), kAmplitudes.size() * (4 * 50 + 8 * 20));
  for (double e : r) EXPECT_NEAR(e, 0.0, 1e-9);
  for (const auto& run : c) {
    EXPECT_TRUE(run.feasible);
    EXPECT_LT(run.misfit, 1e-18);
    EXPECT_TRUE(std::isnan(run.misfit_by_measure[4]));    // eps_v not compared
    EXPECT_EQ(run.model.history.rows(), 50u * 20u + 1u);  // history at the DEM samples
  }
  // A model 1 % stiffer elastically: the resilient strain residuals follow from the
  // closed form of the elastic part (Δγ^e = q_range/G), the others do not vanish.
  std::vector<double> v = kTruth;
  v[0] *= 1.01;
  const auto off = compare_runs(s, model_from_parameters(s, v), clean_runs(), true);
  for (const auto& run : off) {
    EXPECT_GT(run.misfit_by_measure[2], 1e-8);
    EXPECT_GT(run.misfit_by_measure[5], 1e-8);  // loops
    EXPECT_LT(run.misfit, 1.0);
  }
}

TEST(Misfit, InfeasibleParametersAreCountedNotThrown) {
  FitSpec s = base_spec();
  // R_n below q_max of the Δσ = 0.3 run (9e-5): the model collapses where the DEM did not.
  std::vector<double> v = kTruth;
  v[3] = 8e-5;
  const auto c = compare_runs(s, model_from_parameters(s, v), clean_runs(), true);
  EXPECT_TRUE(c[0].feasible);
  EXPECT_FALSE(c[3].feasible);
  EXPECT_EQ(c[3].misfit, s.infeasible_misfit);
  // A fit whose bounds reach into collapse and into R_1 > R_n: counted, never thrown.
  free_parameter(s, "radius_max", 1e-5, 3e-4);
  free_parameter(s, "radius_min", 1e-6, 1e-4);
  s.global_algorithm = "GN_CRS2_LM";
  s.max_evaluations = 300;
  FitOptions o;
  o.identifiability = false;
  const FitResult f = fit_model(s, clean_runs(), {}, o);
  EXPECT_GT(f.infeasible, 10);
  EXPECT_LT(f.infeasible, f.evaluations);
  EXPECT_LT(f.misfit, s.infeasible_misfit);
  EXPECT_NE(f.status, FitStatus::failed);
}

TEST(Misfit, ACollapsedDemRunIsComparedOverTheCyclesBothHave) {
  // With a strain cap of 0.012 the Δσ = 0.3 "DEM" run (γ_1 = 3.3e-3, γ_10 = 8.1e-3, within
  // cycle γ rises 3.5e-3 above γ_N) collapses at about cycle 11.
  const DemRun collapsed = load_run(write_run("collapsed.h5", kTruth, 0.3, 20, 0.0, 1, 0.012));
  ASSERT_TRUE(collapsed.collapsed);
  ASSERT_GE(collapsed.cycles, 1);
  ASSERT_LT(collapsed.cycles, 20);
  FitSpec s = base_spec();
  s.integration.collapse_strain = 0.012;
  const std::vector<DemRun> runs = {collapsed};
  std::vector<double> r;
  auto c = compare_runs(s, model_from_parameters(s, kTruth), runs, true, &r);
  EXPECT_TRUE(c[0].feasible);
  EXPECT_EQ(r.size(), 4u * collapsed.cycles);
  EXPECT_LT(c[0].misfit, 1e-18);
  // A model that collapses earlier (softer): still feasible, but every cycle it lacks costs
  // a residual of w (= 1), so its misfit is at least that share.
  std::vector<double> v = kTruth;
  v[5] = 0.003;
  c = compare_runs(s, model_from_parameters(s, v), runs, true, &r);
  EXPECT_TRUE(c[0].feasible);
  EXPECT_LT(c[0].model.cycles_done, collapsed.cycles);
  const double missing = collapsed.cycles - c[0].model.cycles_done;
  EXPECT_GE(c[0].misfit, missing / collapsed.cycles - 1e-12);
}

TEST(Fit, RecoversTheParametersWithoutNoise) {
  const FitSpec s = recovery_spec();
  const FitResult f = fit_model(s, clean_runs(), {validation_run()});
  std::printf(
      "noise-free fit: %d evaluations (%d infeasible), %.2f s (%.0f us per evaluation of "
      "4 runs x 50 cycles), misfit %.3g, validation misfit %.3g, status %s\n",
      f.evaluations, f.infeasible, f.seconds, 1e6 * f.seconds / f.evaluations, f.misfit,
      f.validation_misfit, to_string(f.status).c_str());
  for (int i : fitted_indices(s))
    std::printf("  %-16s %.9g (truth %.9g, error %.2e)\n", parameter_names()[i].c_str(),
                f.parameters[i], kTruth[i], relative_error(f.parameters[i], kTruth[i]));
  EXPECT_LT(f.misfit, 1e-10);
  EXPECT_LT(f.validation_misfit, 1e-10);
  for (int i : fitted_indices(s))
    // Noise-free data: the fit converges to the truth (measured 6e-15 … 5e-14; the local
    // stage's xtol_rel 1e-7 bounds where it may stop, with a margin of 10).
    EXPECT_LT(relative_error(f.parameters[i], kTruth[i]), 1e-6) << parameter_names()[i];
  EXPECT_LE(f.evaluations, s.max_evaluations);
  EXPECT_EQ(static_cast<int>(f.progress.size()), f.evaluations);
  // Progress: numbered 1…n, best non-increasing and equal to the least misfit so far, the
  // global stage first.
  double best = INFINITY;
  for (std::size_t k = 0; k < f.progress.size(); ++k) {
    const ProgressPoint& p = f.progress[k];
    EXPECT_EQ(p.evaluation, static_cast<int>(k) + 1);
    best = std::min(best, p.misfit);
    EXPECT_EQ(p.best, best);
    if (k > 0) {
      EXPECT_GE(p.seconds, f.progress[k - 1].seconds);
    }
  }
  EXPECT_EQ(f.progress.front().stage, "global");
  EXPECT_EQ(f.progress.back().stage, "local");
  EXPECT_EQ(f.misfit, best);
  EXPECT_EQ(f.identifiability.names.size(), 6u);
  EXPECT_TRUE(f.identifiability.undetermined.empty());
}

/// Noisy copies of the fitting runs.
std::vector<DemRun> noisy_runs(const std::string& stem, double noise, bool additive) {
  std::vector<DemRun> runs;
  for (std::size_t i = 0; i < kAmplitudes.size(); ++i)
    runs.push_back(load_run(write_run(fmt::format("{}_{}.h5", stem, kAmplitudes[i]), kTruth,
                                      kAmplitudes[i], kCycles, noise, 11 + i, 0.5, additive)));
  return runs;
}

double misfit_of(const FitSpec& s, const std::vector<double>& values,
                 const std::vector<DemRun>& runs) {
  std::vector<double> r;
  compare_runs(s, model_from_parameters(s, values), runs, true, &r);
  double sum = 0.0;
  for (double e : r) sum += e * e;
  return sum / r.size();
}

TEST(Fit, RecoversTheParametersWithinMultiplicativeNoise) {
  // 1 % multiplicative noise on every compared cycle value (ξ ~ N(0, 1) per value).
  // - The misfit at the truth is the noise: Σ (0.01 ξ dem / s)² / count ≈ 1e-4 (s = RMS
  //   of dem), and the fit must do at least as well as the truth (it is the least-squares
  //   optimum, not the truth, that an optimiser finds).
  // - Each parameter within 5 × the noise level: the cycle measures of 4 runs × 50 cycles
  //   average the noise down, but a parameter that only a few values see (R_1: the small
  //   loops) is not averaged much, and its sensitivity d ln(measure) / d ln(parameter) can
  //   be well below 1 (measured: 0.01 % … 1.8 %).
  // - A noise-free run at an amplitude the fit has not seen is matched to a misfit well
  //   below the noise level (≤ 1e-4: RMS ≤ 1 % of the typical size).
  const std::vector<DemRun> runs = noisy_runs("noisy", 0.01, false);
  FitSpec s = recovery_spec();
  s.max_evaluations = 3000;
  const FitResult f = fit_model(s, runs, {validation_run()});
  const double at_truth = misfit_of(s, kTruth, runs);
  std::printf(
      "1%% multiplicative noise: %d evaluations, %.2f s, misfit %.3g (at the truth "
      "%.3g), validation misfit %.3g\n",
      f.evaluations, f.seconds, f.misfit, at_truth, f.validation_misfit);
  for (int i : fitted_indices(s)) {
    std::printf("  %-16s %.6g (truth %.6g, error %.2e)\n", parameter_names()[i].c_str(),
                f.parameters[i], kTruth[i], relative_error(f.parameters[i], kTruth[i]));
    EXPECT_LT(relative_error(f.parameters[i], kTruth[i]), 0.05) << parameter_names()[i];
  }
  EXPECT_GT(at_truth, 0.3e-4);
  EXPECT_LT(at_truth, 3e-4);
  EXPECT_LE(f.misfit, at_truth);
  EXPECT_LT(f.validation_misfit, 1e-4);
}

TEST(Fit, StandardErrorsCoverTheTruthUnderResidualNoise) {
  // Additive noise of 1 % of the misfit's scale s_{m,r}: every residual e gets the same
  // N(0, 0.01²) noise, the setting in which σ² (JᵀJ)⁻¹ is the covariance of a linearised
  // least-squares estimate. The truth must lie within 4 standard errors (a 4σ band fails
  // by chance with p ≈ 6e-5 per parameter), and the errors are small (< 5 %).
  const std::vector<DemRun> runs = noisy_runs("additive", 0.01, true);
  FitSpec s = recovery_spec();
  s.floor_fraction = 0.0;    // s_{m,r} = the RMS the noise was scaled by, in every run
  s.weight_dgamma_dN = 1.0;  // the measures the noise was added to, every residual alike
  s.weight_tail_rate = 0.0;
  s.max_evaluations = 3000;
  const FitResult f = fit_model(s, runs, {});
  const Identifiability& id = f.identifiability;
  ASSERT_EQ(id.names.size(), 6u);
  EXPECT_TRUE(id.undetermined.empty());
  std::printf("1%% residual noise: %d evaluations, %.2f s, misfit %.3g\n", f.evaluations, f.seconds,
              f.misfit);
  const std::vector<int> fitted = fitted_indices(s);
  for (std::size_t k = 0; k < fitted.size(); ++k) {
    const double truth = kTruth[fitted[k]];
    std::printf("  %-16s %.6g ± %.2g (truth %.6g, %.1f σ)\n", id.names[k].c_str(), id.value[k],
                id.std_error[k], truth, std::abs(id.value[k] - truth) / id.std_error[k]);
    // Additive noise of known size: the truth lies within 3 standard errors (measured
    // 0.1–1.6); a wrong covariance scale or Jacobian would miss that.
    EXPECT_LT(std::abs(id.value[k] - truth), 3.0 * id.std_error[k]) << id.names[k];
    EXPECT_LT(relative_error(id.value[k], truth), 0.05) << id.names[k];
  }
  // Σ e² / count ≈ 1e-4 (1 − 6/800) with a χ² spread of √(2/800) = 5 %: 4 of those.
  EXPECT_NEAR(f.misfit, 1e-4, 0.2e-4);
}

TEST(Fit, SameSeedSameFitAndTheSeedMatters) {
  FitSpec s = recovery_spec();
  s.max_evaluations = 300;
  FitOptions o;
  o.identifiability = false;
  const std::vector<DemRun> runs = {clean_runs()[1], clean_runs()[3]};
  const FitResult a = fit_model(s, runs, {}, o);
  const FitResult b = fit_model(s, runs, {}, o);
  ASSERT_EQ(a.evaluations, b.evaluations);
  EXPECT_EQ(a.parameters, b.parameters);  // bit for bit
  EXPECT_EQ(a.misfit, b.misfit);
  for (std::size_t k = 0; k < a.progress.size(); ++k)
    ASSERT_EQ(a.progress[k].misfit, b.progress[k].misfit) << k;
  s.seed = 2;
  const FitResult c = fit_model(s, runs, {}, o);
  bool differs = c.evaluations != a.evaluations;
  for (std::size_t k = 0; !differs && k < c.progress.size(); ++k)
    differs = c.progress[k].misfit != a.progress[k].misfit;
  EXPECT_TRUE(differs);
}

TEST(Fit, InterruptReturnsTheBestPointSoFar) {
  FitSpec s = recovery_spec();
  const std::atomic<bool> stop{true};
  FitOptions o;
  o.interrupt = &stop;
  const FitResult f = fit_model(s, clean_runs(), {}, o);
  EXPECT_EQ(f.status, FitStatus::interrupted);
  EXPECT_EQ(f.evaluations, 1);  // the start point only
  const std::vector<double> start = start_parameters(s);
  for (std::size_t i = 0; i < start.size(); ++i)
    EXPECT_NEAR(f.parameters[i], start[i], 1e-12 * start[i]);  // via the unit cube
  EXPECT_TRUE(std::isfinite(f.misfit));
  EXPECT_LT(f.misfit, s.infeasible_misfit);
  ASSERT_EQ(f.fitting.size(), clean_runs().size());
  // Set during the fit (by the progress callback at evaluation 50): stops there.
  std::atomic<bool> later{false};
  o.interrupt = &later;
  o.progress = [&](const ProgressPoint& p) {
    if (p.evaluation == 50) later = true;
  };
  const FitResult g = fit_model(s, clean_runs(), {}, o);
  EXPECT_EQ(g.status, FitStatus::interrupted);
  EXPECT_EQ(g.evaluations, 50);
  EXPECT_EQ(g.misfit, g.progress.back().best);
}

// `fit --start-from`: a fit continues from the best point of an earlier one (its report),
// so a fit that was interrupted or ran out of evaluations is not lost. The start point is
// evaluated first, so the continued fit's first misfit is the earlier best (equal up to
// the unit-cube round trip, 1e-12 relative in the parameters) and its best is no worse.
TEST(Fit, StartFromAnEarlierReportContinuesFromItsBestPoint) {
  FitSpec s = recovery_spec();
  s.max_evaluations = 150;
  FitOptions o;
  o.identifiability = false;
  const std::vector<DemRun> runs = {clean_runs()[1], clean_runs()[3]};
  const FitResult earlier = fit_model(s, runs, {}, o);
  ReportInput in;
  in.spec = s;
  in.runs = runs;
  in.model = earlier.model;
  in.fit = earlier;
  const fs::path report = scratch() / "earlier_report";
  fs::create_directories(report);
  std::ofstream(report / "report.json") << report_json(in);

  FitSpec continued = s;
  start_from_report(continued, report.string());
  const FitResult first = [&] {
    FitSpec one = continued;
    one.max_evaluations = 1;
    return fit_model(one, runs, {}, o);
  }();
  ASSERT_FALSE(first.progress.empty());
  EXPECT_NEAR(first.progress.front().misfit, earlier.misfit, 1e-9 * earlier.misfit);
  const FitResult more = fit_model(continued, runs, {}, o);
  EXPECT_LE(more.misfit, earlier.misfit * (1.0 + 1e-9));
  // Without --start-from the fit starts at the centre of the bounds, not there.
  const FitResult fresh = [&] {
    FitSpec one = s;
    one.max_evaluations = 1;
    return fit_model(one, runs, {}, o);
  }();
  EXPECT_GT(fresh.progress.front().misfit, 1.01 * earlier.misfit);

  // Errors name the file and the parameter: a point outside this fit's bounds, no fit.
  FitSpec narrow = s;
  for (ParameterSpec& p : narrow.parameters)
    if (p.name == "shear_modulus") {
      p.lower = 0.19;
      p.upper = 0.2;
    }
  ASSERT_LT(earlier.parameters[0], 0.19);  // shear_modulus, fitted towards the truth 0.05
  const std::string outside = error_of([&] { start_from_report(narrow, report.string()); });
  EXPECT_NE(outside.find("shear_modulus = "), std::string::npos) << outside;
  EXPECT_NE(outside.find("outside the bounds [0.19, 0.2]"), std::string::npos) << outside;
  std::ofstream(report / "report.json") << "{\"runs\": []}";
  EXPECT_NE(error_of([&] { start_from_report(continued, report.string()); }).find("holds no fit"),
            std::string::npos);
}

TEST(Fit, StopsAtTheEvaluationAndTimeBudgets) {
  FitSpec s = recovery_spec();
  s.local_algorithm = "none";
  s.max_evaluations = 120;
  FitOptions o;
  o.identifiability = false;
  FitResult f = fit_model(s, clean_runs(), {}, o);
  EXPECT_EQ(f.status, FitStatus::max_evaluations);
  EXPECT_EQ(f.evaluations, 120);
  s.max_evaluations = 1000000;
  s.max_seconds = 0.3;
  f = fit_model(s, clean_runs(), {}, o);
  EXPECT_EQ(f.status, FitStatus::max_time);
  // Stopped by the clock, not the budget (tests do not time things: no bound on seconds).
  EXPECT_LT(f.evaluations, 1000000);
  EXPECT_GE(f.seconds, 0.3);
}

TEST(Identifiability, FlagsParametersTheDataCannotSee) {
  // K cannot matter: without dilatancy ε_v is elastic and 0 at every cycle end, and the
  // loops compare γ only.
  FitSpec s = recovery_spec();
  free_parameter(s, "bulk_modulus", 0.01, 1.0);
  Identifiability id = identifiability(s, clean_runs(), kTruth);
  ASSERT_EQ(id.names.size(), 7u);
  EXPECT_EQ(id.undetermined, std::vector<std::string>{"bulk_modulus"});
  EXPECT_EQ(id.singular_values.back(), 0.0);
  // Per run: γ_N, resilient strain and loop dissipation at 50 cycles, and the tail rate.
  EXPECT_EQ(id.residuals, 4 * (3 * 50 + 1));
  // At the truth the misfit is 0, so σ² = 0: the determined parameters have zero error,
  // the undetermined one the spread of its bounds (√(1/12) of ln(100) in log).
  EXPECT_NEAR(id.std_error[1] / kTruth[1], std::sqrt(1.0 / 12.0) * std::log(100.0), 1e-9);
  EXPECT_LT(id.std_error[0], 1e-9);
  EXPECT_NEAR(id.correlation(0, 0), 1.0, 1e-15);
  // Dilatancy with weight_eps_v = 0: the compared γ measures do not depend on it (stress
  // form: dε_v^p = D |dγ^p| feeds nothing back); with weight 1 it is determined. CVODE
  // runs it (dilatancy is outside the exact integrator): two short runs.
  FitSpec d = base_spec();
  d.auto_integrator = true;
  d.integration.relative_tolerance = 1e-6;
  free_parameter(d, "shear_modulus", 0.01, 0.2);
  free_parameter(d, "dilatancy_rate", 0.0, 1.0);
  d.parameters[7].log_scale = false;
  const std::vector<DemRun> runs = {load_run(write_run("dil_a.h5", kTruth, 0.1, 5)),
                                    load_run(write_run("dil_b.h5", kTruth, 0.2, 5))};
  std::vector<double> v = kTruth;
  v[7] = 0.2;
  d.weight_eps_v = 0.0;
  id = identifiability(d, runs, v);
  EXPECT_EQ(id.undetermined, std::vector<std::string>{"dilatancy_rate"});
}

TEST(CompareAlgorithms, TabulatesEachPair) {
  FitSpec s = recovery_spec();
  s.max_evaluations = 200;
  const std::vector<DemRun> runs = {clean_runs()[1], clean_runs()[3]};
  const std::vector<std::pair<std::string, std::string>> pairs = {{"GN_CRS2_LM", "LN_BOBYQA"},
                                                                  {"GN_MLSL_LDS", "LN_BOBYQA"},
                                                                  {"GN_ISRES", "none"},
                                                                  {"none", "LN_NELDERMEAD"},
                                                                  {"GN_DIRECT_L", "LN_SBPLX"}};
  const auto rows = compare_algorithms(s, runs, pairs);
  ASSERT_EQ(rows.size(), pairs.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const auto& r = rows[k];
    std::printf("  %-12s %-14s misfit %.3g  %d evaluations  %.3f s  %s\n",
                r.global_algorithm.c_str(), r.local_algorithm.c_str(), r.misfit, r.evaluations,
                r.seconds, to_string(r.status).c_str());
    EXPECT_EQ(r.global_algorithm, pairs[k].first);
    EXPECT_LE(r.evaluations, s.max_evaluations);
    EXPECT_EQ(static_cast<int>(r.progress.size()), r.evaluations);
    EXPECT_NE(r.status, FitStatus::failed) << r.message;
    // A local polish improves clearly on the start (evaluated first).
    if (r.local_algorithm != "none") {
      EXPECT_LT(r.misfit, 0.5 * r.progress.front().misfit);
    }
  }
  EXPECT_NE(error_of([&] {
              compare_algorithms(s, runs, {{"GN_FOO", "none"}});
            }).find("\"GN_FOO\" is not an NLopt algorithm"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------
// Ensembles: several samples of one loading, compared through their mean and scaled by
// their noise.
// ---------------------------------------------------------------------------------------

namespace {

constexpr int kSamples = 3;
constexpr double kNoise = 0.01;  ///< multiplicative noise of every compared cycle value

/// kSamples noisy "samples" (seeds) at each of two amplitudes, interleaved in the set.
const std::vector<DemRun>& ensemble_runs() {
  static const std::vector<DemRun> runs = [] {
    std::vector<DemRun> out;
    for (int k = 0; k < kSamples; ++k)
      for (double a : {0.1, 0.3})
        out.push_back(load_run(write_run(fmt::format("ensemble_{}_{}.h5", a, k), kTruth, a, kCycles,
                                         kNoise, 100 + k + (a > 0.2 ? 50 : 0))));
    return out;
  }();
  return runs;
}

}  // namespace

TEST(Ensemble, SamplesOfOneLoadingAreOneGroupScaledByTheirNoise) {
  FitSpec s = base_spec();
  s.floor_fraction = 0.0;  // the relative scales are then the plain RMS checked below
  std::vector<double> r;
  const auto c = compare_runs(s, model_from_parameters(s, kTruth), ensemble_runs(), true, &r);
  ASSERT_EQ(c.size(), ensemble_runs().size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(c[i].file, ensemble_runs()[i].file);  // in the order of the set
    EXPECT_EQ(c[i].ensemble_size, kSamples);
    EXPECT_EQ(c[i].ensemble, static_cast<int>(i % 2));  // two groups, by amplitude
  }
  // One residual per group, measure and cycle, not per sample: 4 measures × 50 cycles × 2.
  EXPECT_EQ(r.size(), 2u * 4u * kCycles);
  // At the truth, mean − truth has the variance σ_N²/n of each cycle, and the scale is
  // σ̄/√n with σ̄² the mean over cycles of the sample variances: Σ e²/count is a ratio of
  // χ² averages, expected 1 (1.02 for the 2 × 50 degrees of freedom of σ̄²). Its spread
  // over the 8 (measure, group) pairs: √(2/50 + 2/100)/√8 = 0.087; 4 of those.
  double sum = 0.0;
  for (double e : r) sum += e * e;
  const double at_truth = sum / r.size();
  std::printf("ensemble misfit at the truth %.4f, relative %.3g\n", at_truth, c[0].relative_misfit);
  EXPECT_NEAR(at_truth, 1.0, 0.35);
  // The documented definitions, from the files: σ_m = RMS over cycles of the sample
  // standard deviation; relative misfit = Σ ((model − mean)/RMS(mean))² / count over the
  // group's measures and cycles (model = truth = the noise-free values).
  const DemRun clean = load_run(write_run("ensemble_clean.h5", kTruth, 0.1, kCycles));
  double relative = 0.0;
  int count = 0;
  for (int m : {0, 1, 2, 3}) {
    const std::string& name = measure_names()[m];
    std::vector<double> mean(kCycles, 0.0);
    double variance = 0.0, squares = 0.0;
    for (int N = 0; N < kCycles; ++N) {
      for (int k = 0; k < kSamples; ++k)
        mean[N] += ensemble_runs()[2 * k].cycle_table.values(name)[N] / kSamples;
      double v = 0.0;
      for (int k = 0; k < kSamples; ++k)
        v += std::pow(ensemble_runs()[2 * k].cycle_table.values(name)[N] - mean[N], 2);
      variance += v / (kSamples - 1) / kCycles;
      squares += mean[N] * mean[N] / kCycles;
    }
    EXPECT_NEAR(c[0].noise_by_measure[m], std::sqrt(variance), 1e-12 * std::sqrt(variance)) << m;
    // 1 % multiplicative noise: σ_m / RMS ≈ 0.01 (to its sampling spread, 4 × 7 %).
    EXPECT_NEAR(c[0].noise_by_measure[m] / std::sqrt(squares), kNoise, 0.3 * kNoise) << m;
    for (int N = 0; N < kCycles; ++N, ++count)
      relative += std::pow((clean.cycle_table.values(name)[N] - mean[N]) / std::sqrt(squares), 2);
  }
  EXPECT_NEAR(c[0].relative_misfit, relative / count, 1e-9 * relative / count);
  // The noise floor of the relative misfit: over both groups' compared points, the mean of
  // (σ_m/√n / RMS_m)², RMS_m that of the group's mean.
  double floor_sum = 0.0;
  int floor_count = 0;
  for (int group = 0; group < 2; ++group)
    for (int m : {0, 1, 2, 3}) {
      const std::string& name = measure_names()[m];
      double squares = 0.0;
      for (int N = 0; N < kCycles; ++N) {
        double mean = 0.0;
        for (int k = 0; k < kSamples; ++k)
          mean += ensemble_runs()[2 * k + group].cycle_table.values(name)[N] / kSamples;
        squares += mean * mean / kCycles;
      }
      const double sigma = c[group].noise_by_measure[m];
      floor_sum += kCycles * sigma * sigma / kSamples / squares;
      floor_count += kCycles;
    }
  const double floor = relative_noise_floor(s, ensemble_runs());
  EXPECT_NEAR(floor, floor_sum / floor_count, 1e-9 * floor);
  EXPECT_NEAR(floor, kNoise * kNoise / kSamples, 0.3 * kNoise * kNoise / kSamples);
  // At the truth the relative misfit is the floor in expectation: per measure their ratio
  // is that measure's χ², and with 1 % noise on every measure the floor weighs the 8
  // (measure, group) pairs about equally, so the ratio spreads like the χ² above.
  EXPECT_NEAR(0.5 * (c[0].relative_misfit + c[1].relative_misfit) / floor, 1.0, 0.35);
  // Counting: from first_cycle = 11 the 40 later cycles are compared (σ and the RMS over
  // them), and a single run adds its 4 × 40 points to the count and nothing to the sum.
  FitSpec s11 = s;
  s11.first_cycle = 11;
  std::vector<DemRun> with_single = ensemble_runs();
  with_single.push_back(validation_run());
  const auto c11 = compare_runs(s11, model_from_parameters(s, kTruth), with_single, true);
  double sum11 = 0.0;
  for (int group = 0; group < 2; ++group)
    for (int m : {0, 1, 2, 3}) {
      const std::string& name = measure_names()[m];
      double squares = 0.0;
      for (int N = 11; N <= kCycles; ++N) {
        double mean = 0.0;
        for (int k = 0; k < kSamples; ++k)
          mean += ensemble_runs()[2 * k + group].cycle_table.values(name)[N - 1] / kSamples;
        squares += mean * mean / (kCycles - 10);
      }
      const double sigma = c11[group].noise_by_measure[m];
      sum11 += (kCycles - 10) * sigma * sigma / kSamples / squares;
    }
  const double floor11 = relative_noise_floor(s11, with_single);
  EXPECT_NEAR(floor11, sum11 / (3 * 4 * (kCycles - 10)), 1e-9 * floor11);
  for (const RunComparison& run : c11) EXPECT_EQ(run.compared_cycles, kCycles - 10);
  EXPECT_EQ(c[0].noise_by_measure[4], 0.0);            // eps_v: 0 throughout, so
  EXPECT_TRUE(std::isnan(c[0].misfit_by_measure[4]));  // not compared
}

TEST(Ensemble, TheMedianFollowsTheMajorityOfASplitEnsemble) {
  // Three samples of one loading: two of the truth (1 % noise) and one that ratchets
  // faster (recall 0.3 → 1.5), as at the demo's amplitudes where one sample of three
  // ratchets and two shake down. The mean is dragged by the odd sample; the median is a
  // majority sample at every cycle, so the truth fits it to the noise only.
  std::vector<double> odd = kTruth;
  odd[6] = 1.5;
  const std::vector<DemRun> runs = {load_run(write_run("split_a.h5", kTruth, 0.2, 30, kNoise, 11)),
                                    load_run(write_run("split_b.h5", kTruth, 0.2, 30, kNoise, 12)),
                                    load_run(write_run("split_c.h5", odd, 0.2, 30, kNoise, 13))};
  FitSpec s = base_spec();
  s.floor_fraction = 0.0;
  const auto truth = model_from_parameters(s, kTruth);
  const auto by_mean = compare_runs(s, truth, runs, true);
  s.centre = EnsembleCentre::median;
  const auto by_median = compare_runs(s, truth, runs, true);
  ASSERT_EQ(by_median.size(), 3u);
  EXPECT_EQ(by_median[0].ensemble_size, 3);
  // The definitions, from the files: d_N = the middle of the three values; the relative
  // misfit Σ ((model − d)/RMS(d))² / count, the misfit the same with the scale σ √(π/6).
  const DemRun clean = load_run(write_run("split_clean.h5", kTruth, 0.2, 30));
  double relative = 0.0, chi2 = 0.0;
  int count = 0;
  for (int m : {0, 1, 2, 3}) {
    const std::string& name = measure_names()[m];
    std::vector<double> median(30);
    double squares = 0.0;
    for (int N = 0; N < 30; ++N) {
      double v[3] = {runs[0].cycle_table.values(name)[N], runs[1].cycle_table.values(name)[N],
                     runs[2].cycle_table.values(name)[N]};
      std::sort(v, v + 3);
      median[N] = v[1];
      squares += v[1] * v[1] / 30;
    }
    const double scale = by_median[0].noise_by_measure[m] * std::sqrt(std::numbers::pi / 6.0);
    for (int N = 0; N < 30; ++N, ++count) {
      const double d = clean.cycle_table.values(name)[N] - median[N];
      relative += d * d / squares;
      chi2 += d * d / (scale * scale);
    }
  }
  EXPECT_NEAR(by_median[0].relative_misfit, relative / count, 1e-9 * relative / count);
  EXPECT_NEAR(by_median[0].misfit, chi2 / count, 1e-9 * chi2 / count);
  // The noise σ is the samples' spread either way; the median sits with the majority: its
  // relative misfit is that of the noise (1 % → ~1e-4; 1e-3 allows the odd cycle where
  // the odd sample is the middle one), the mean's is dragged by a third of the odd one's
  // distance.
  EXPECT_EQ(by_median[0].noise_by_measure[0], by_mean[0].noise_by_measure[0]);
  EXPECT_LT(by_median[0].relative_misfit, 1e-3);
  EXPECT_GT(by_mean[0].relative_misfit, 10.0 * by_median[0].relative_misfit);
}

TEST(Ensemble, ASingleRunKeepsItsScaleAndDifferentPathsStaySeparate) {
  const FitSpec s = base_spec();
  std::vector<double> v = kTruth;
  v[0] *= 1.01;  // a model off the truth, so that the misfits are not 0
  const auto model = model_from_parameters(s, v);
  // Two identical samples carry no noise estimate: the group keeps the single-run scale,
  // and its mean is the run, so its misfit is the single run's, bit for bit.
  const DemRun one = load_run(write_run("twin_a.h5", kTruth, 0.2, 20, kNoise, 7));
  const DemRun twin = load_run(write_run("twin_b.h5", kTruth, 0.2, 20, kNoise, 7));
  const auto single = compare_runs(s, model, {one}, true);
  const auto pair = compare_runs(s, model, {one, twin}, true);
  ASSERT_EQ(pair.size(), 2u);
  EXPECT_EQ(single[0].ensemble_size, 1);
  EXPECT_EQ(pair[0].ensemble_size, 2);
  EXPECT_EQ(pair[0].misfit, single[0].misfit);
  EXPECT_EQ(pair[1].misfit, single[0].misfit);
  EXPECT_EQ(single[0].relative_misfit, single[0].misfit);  // a single run: the same scale
  EXPECT_TRUE(std::isnan(single[0].noise_by_measure[0]));
  EXPECT_EQ(pair[0].noise_by_measure[0], 0.0);
  // Same amplitude but a different number of cycles: another path, kept apart.
  const DemRun shorter = load_run(write_run("twin_c.h5", kTruth, 0.2, 15, kNoise, 8));
  const auto apart = compare_runs(s, model, {one, shorter}, true);
  EXPECT_EQ(apart[0].ensemble_size, 1);
  EXPECT_EQ(apart[1].ensemble_size, 1);
  EXPECT_NE(apart[0].ensemble, apart[1].ensemble);
  // The same file twice is refused by the loader (it would count one sample as two).
  EXPECT_NE(error_of([&] {
              load_dem_runs({one.file, one.file});
            }).find("given twice"),
            std::string::npos);
  EXPECT_EQ(load_dem_runs({one.file, twin.file}).size(), 2u);
}

TEST(Ensemble, FitReachesTheNoiseLevelAndCompareInSetGivesTheFitsMisfit) {
  FitSpec s = recovery_spec();
  // With the rate compared once per group (tail_rate) rather than cycle by cycle, the
  // global stage needs ~1000 evaluations to find the optimum's basin (with 750 it ends in
  // a local minimum at misfit 1.14, above the truth's 1.01; with 1000 at 0.98).
  s.max_evaluations = 2000;
  const FitResult f = fit_model(s, ensemble_runs(), {validation_run()});
  std::vector<double> r;
  compare_runs(s, model_from_parameters(s, kTruth), ensemble_runs(), true, &r);
  double at_truth = 0.0;
  for (double e : r) at_truth += e * e;
  at_truth /= r.size();
  std::printf(
      "ensemble fit: %d evaluations, %.2f s, misfit %.4f (at the truth %.4f), relative %.3g, "
      "validation relative %.3g, %s\n",
      f.evaluations, f.seconds, f.misfit, at_truth, f.relative_misfit, f.validation_relative_misfit,
      to_string(f.status).c_str());
  for (int i : fitted_indices(s))
    std::printf("  %-16s %.6g (truth %.6g, error %.2e)\n", parameter_names()[i].c_str(),
                f.parameters[i], kTruth[i], relative_error(f.parameters[i], kTruth[i]));
  // The least-squares optimum is at least as good as the truth, and the truth is within
  // the noise (see SamplesOfOneLoadingAreOneGroupScaledByTheirNoise).
  EXPECT_LE(f.misfit, at_truth * (1.0 + 1e-9));
  EXPECT_GT(f.misfit, 0.4);
  // A noise-free run at an unseen amplitude: the acceptance scale (relative ≤ 0.05) with a
  // wide margin — the fitted model is within the ensemble noise (1 %/√3) of the truth.
  EXPECT_LT(f.validation_relative_misfit, 1e-3);
  EXPECT_EQ(f.validation_relative_misfit, f.validation_misfit);  // a single run
  // `compare --fit`: the misfit of each run as the fit reports it.
  ASSERT_EQ(f.fitting.size(), ensemble_runs().size());
  for (std::size_t i = 0; i < f.fitting.size(); ++i) {
    const RunComparison c =
        compare_run_in_set(s, f.model, ensemble_runs(), true, f.fitting[i].file);
    EXPECT_NEAR(c.misfit, f.fitting[i].misfit, 1e-12 * f.fitting[i].misfit) << i;
    EXPECT_NEAR(c.relative_misfit, f.fitting[i].relative_misfit,
                1e-12 * f.fitting[i].relative_misfit)
        << i;
  }
  EXPECT_NE(error_of([&] {
              compare_run_in_set(s, f.model, ensemble_runs(), true, "x.h5");
            }).find("x.h5 is not one of the 6 runs"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------
// The tail rate: one residual per group, the least-squares rate of the tail with its error.
// ---------------------------------------------------------------------------------------

namespace {

/// Only the tail rate compared.
FitSpec tail_rate_spec() {
  FitSpec s = base_spec();
  s.weight_gamma = s.weight_dgamma_dN = s.weight_resilient_strain = s.weight_loop_dissipation = 0.0;
  s.weight_tail_rate = 1.0;
  return s;
}

/// `run` with `slope` × N added to its γ_N (in memory): another sample of the same loading
/// that ratchets faster or slower by `slope` per cycle.
DemRun with_added_rate(const DemRun& run, double slope, double offset = 0.0) {
  DemRun out = run;
  auto& gamma = out.cycle_table.columns()[out.cycle_table.index_of("gamma")].values;
  for (std::size_t i = 0; i < gamma.size(); ++i) gamma[i] += offset + slope * (i + 1.0);
  return out;
}

const DemRun& ratcheting_run() {
  static const DemRun run = load_run(write_run("tail_rate_0.3.h5", kTruth, 0.3, kCycles));
  return run;
}

std::vector<double> cycle_numbers(int cycles) {
  std::vector<double> N(cycles);
  std::iota(N.begin(), N.end(), 1.0);
  return N;
}

}  // namespace

TEST(TailRateMisfit, ZeroWhenTheModelHasTheEnsemblesRateWhoseErrorIsTheSpread) {
  // Three samples that differ from the truth's response only in rate, by −δ, 0, +δ per
  // cycle: their mean tail rate is the truth's, so the truth's residual is 0 (to round-off),
  // and the spread of their rates is δ exactly, so the error of the mean is δ/√3 — the
  // members' own errors (the truth's γ_N is nearly a line over its tail) are far below δ.
  const FitSpec s = tail_rate_spec();
  const auto truth = model_from_parameters(s, kTruth);
  const std::vector<double> N = cycle_numbers(kCycles);
  const auto& gamma = ratcheting_run().cycle_table.values("gamma");
  const int tail_first = kCycles - static_cast<int>(detail::tail_length(kCycles, 0)) + 1;
  const detail::TailRate own = detail::tail_rate(N, gamma, tail_first - 1, kCycles);
  ASSERT_GT(own.rate, 0.0);  // Δσ = 0.3 ratchets
  const double delta = 0.2 * own.rate;
  ASSERT_LT(own.std_error, 1e-3 * delta);
  std::vector<DemRun> runs;
  for (int k = -1; k <= 1; ++k) runs.push_back(with_added_rate(ratcheting_run(), k * delta));
  for (int k = 0; k < 3; ++k) runs[k].file = fmt::format("sample_{}.h5", k);
  std::vector<double> r;
  const auto c = compare_runs(s, truth, runs, true, &r);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0].ensemble_size, 3);
  ASSERT_EQ(r.size(), 1u);  // one residual for the group
  EXPECT_EQ(c[0].tail_first, tail_first);
  EXPECT_NEAR(c[0].dem_tail_rate, own.rate, 1e-12 * own.rate);
  EXPECT_NEAR(c[0].model_tail_rate, own.rate, 1e-12 * own.rate);  // the same cycles
  EXPECT_NEAR(c[0].noise_by_measure[detail::kTailRate], delta, 1e-9 * delta);
  EXPECT_NEAR(c[0].dem_tail_rate_error, delta / std::sqrt(3.0), 1e-9 * delta);
  EXPECT_LT(std::abs(r[0]), 1e-8);
  EXPECT_EQ(c[0].misfit, r[0] * r[0]);
  // The same samples each ratcheting faster by Δ: the truth is off by −Δ, e = −Δ √3/δ.
  const double shift = 0.05 * own.rate;
  std::vector<DemRun> faster;
  for (const DemRun& run : runs) faster.push_back(with_added_rate(run, shift));
  compare_runs(s, truth, faster, true, &r);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_NEAR(r[0], -shift * std::sqrt(3.0) / delta, 1e-6 * shift * std::sqrt(3.0) / delta);
  // The relative misfit scales by the RMS of the members' rates, d² + 2δ²/3 in square:
  // Δ²/(d² + 2δ²/3); the noise floor is (δ/√3)²/(d² + 2δ²/3), the relative misfit that a
  // model at the expected rate has in expectation.
  const auto cf = compare_runs(s, truth, faster, true);
  const double d = own.rate + shift, size2 = d * d + 2.0 * delta * delta / 3.0;
  EXPECT_NEAR(cf[0].relative_misfit, shift * shift / size2, 1e-6 * shift * shift / size2);
  EXPECT_NEAR(relative_noise_floor(s, faster), delta * delta / 3.0 / size2,
              1e-6 * delta * delta / 3.0 / size2);
  // The classification judges the same tail with the same slope.
  EXPECT_EQ(classify_dem_run(ratcheting_run()).tail_first, tail_first);
  EXPECT_DOUBLE_EQ(classify_dem_run(ratcheting_run()).rate, own.rate);
}

TEST(TailRateMisfit, SamplesAgreeingMoreThanTheirErrorsAllowKeepTheErrors) {
  // Two samples with the same noise on γ_N and different offsets: the same tail rate, so
  // their spread is 0, below what their own errors s_r imply. The error of the mean is
  // then √(mean s_r² / n) = s_r/√2, not 0.
  const FitSpec s = tail_rate_spec();
  const DemRun noisy = load_run(write_run("tail_rate_noisy.h5", kTruth, 0.3, kCycles, kNoise, 5));
  std::vector<DemRun> runs = {noisy, with_added_rate(noisy, 0.0, 1e-4)};
  runs[1].file = "offset.h5";
  const std::vector<double> N = cycle_numbers(kCycles);
  const int tail_first = kCycles - static_cast<int>(detail::tail_length(kCycles, 0)) + 1;
  const detail::TailRate own =
      detail::tail_rate(N, noisy.cycle_table.values("gamma"), tail_first - 1, kCycles);
  ASSERT_GT(own.std_error, 0.0);
  const auto c = compare_runs(s, model_from_parameters(s, kTruth), runs, true);
  ASSERT_EQ(c[0].ensemble_size, 2);
  EXPECT_LT(c[0].noise_by_measure[detail::kTailRate], 1e-6 * own.std_error);
  EXPECT_NEAR(c[0].dem_tail_rate_error, own.std_error / std::sqrt(2.0), 1e-6 * own.std_error);
  // A single run: its misfit is scale-free like its other measures', ((model − r)/r)², and
  // its own error enters the noise floor, (s_r / r)².
  const auto single = compare_runs(s, model_from_parameters(s, kTruth), {noisy}, true);
  EXPECT_EQ(single[0].ensemble_size, 1);
  EXPECT_EQ(single[0].misfit, single[0].relative_misfit);
  EXPECT_NEAR(single[0].dem_tail_rate_error, own.std_error, 1e-12 * own.std_error);
  const double relative = (single[0].model_tail_rate - own.rate) / own.rate;
  EXPECT_NEAR(single[0].misfit, relative * relative, 1e-9 * relative * relative);
  EXPECT_NEAR(relative_noise_floor(s, {noisy}), std::pow(own.std_error / own.rate, 2),
              1e-9 * std::pow(own.std_error / own.rate, 2));
}

TEST(CollapseMisfit, ALaterCollapseCostsTheDecadesTheModelFallsShort) {
  // As in ACollapsedDemRunIsComparedOverTheCyclesBothHave: with a cap of 0.012 the "DEM"
  // run collapses at about cycle 11 (N_c). γ_c is the DEM's strain at its last history row
  // (a DEM file's is the step past its cap; this file's, the model's, the last sample
  // before it). The truth pays nothing, with the same cap (it collapses in N_c) or with a
  // cap of 0.5 (it does not collapse, but its largest strain in N_c, γ_N + the resilient
  // strain, passes γ_c). A model that ratchets 10 times more slowly (recall 0.3 → 0.03)
  // pays w log10(γ_c / γ_m), γ_m its largest strain in N_c run on its own.
  const DemRun collapsed = load_run(write_run("collapse_late.h5", kTruth, 0.3, 20, 0.0, 1, 0.012));
  ASSERT_TRUE(collapsed.collapsed);
  ASSERT_GE(collapsed.cycles, 5);
  FitSpec s = base_spec();
  s.weight_collapse = 2.0;
  s.integration.collapse_strain = 0.012;
  std::vector<double> r;
  auto c = compare_runs(s, model_from_parameters(s, kTruth), {collapsed}, true, &r);
  ASSERT_TRUE(c[0].feasible);
  ASSERT_EQ(r.size(), 4u * collapsed.cycles + 1u) << "one collapse residual for the run";
  EXPECT_EQ(r.back(), 0.0);
  EXPECT_TRUE(c[0].model_collapsed);
  const double gamma_c = std::max(std::abs(collapsed.history.values("gamma").back()),
                                  std::abs(collapsed.history.values("eps_v").back()));
  EXPECT_NEAR(c[0].dem_collapse_strain, gamma_c, 1e-15);

  s.integration.collapse_strain = 0.5;
  c = compare_runs(s, model_from_parameters(s, kTruth), {collapsed}, true, &r);
  ASSERT_TRUE(c[0].feasible);
  EXPECT_FALSE(c[0].model_collapsed);
  EXPECT_GE(c[0].model_collapse_strain, gamma_c);
  EXPECT_EQ(r.back(), 0.0) << "the truth reaches the DEM's collapse strain in N_c";
  // The cycles before the collapse are compared as before: the same residuals as without
  // the collapse measure (the model is causal; running it one cycle further changes none).
  FitSpec without = s;
  without.weight_collapse = 0.0;
  std::vector<double> r0;
  compare_runs(without, model_from_parameters(s, kTruth), {collapsed}, true, &r0);
  ASSERT_EQ(r0.size() + 1, r.size());
  for (std::size_t i = 0; i < r0.size(); ++i) EXPECT_EQ(r0[i], r[i]) << i;

  std::vector<double> slow = kTruth;
  slow[6] = 0.03;
  c = compare_runs(s, model_from_parameters(s, slow), {collapsed}, true, &r);
  ASSERT_TRUE(c[0].feasible);
  plasticity::IntegrationOptions o;
  o.integrator = plasticity::Integrator::exact;
  const plasticity::Response through = plasticity::simulate(
      model_from_parameters(s, slow),
      plasticity::cyclic_biaxial_path(kP0, 0.3, kPeriod, collapsed.cycles + 1), o);
  ASSERT_EQ(through.cycles_done, collapsed.cycles + 1);
  const double gamma_m =
      through.cycles.values("gamma").back() + through.cycles.values("resilient_strain").back();
  ASSERT_LT(gamma_m, gamma_c);
  EXPECT_NEAR(c[0].model_collapse_strain, gamma_m, 1e-12 * gamma_m);
  EXPECT_NEAR(r.back(), 2.0 * std::log10(gamma_c / gamma_m), 1e-12);
  EXPECT_GT(r.back(), 0.0);
}

TEST(CollapseMisfit, SamplesCollapsingInOneCycleAreOneGroupWithTheirMeanStrain) {
  // Two samples that collapse in cycle 1 (caps of 0.002 and 0.0021, γ_1 = 3.3e-3), so at
  // different strains and times, are one group when the collapse is compared: one residual,
  // against the mean of their strains at the collapse. Without the measure nothing is
  // compared.
  const DemRun a = load_run(write_run("collapse_group_a.h5", kTruth, 0.3, 20, 0.0, 1, 0.002));
  const DemRun b = load_run(write_run("collapse_group_b.h5", kTruth, 0.3, 20, 0.0, 2, 0.0021));
  ASSERT_EQ(a.cycles, 0);
  ASSERT_EQ(b.cycles, 0);
  FitSpec s = base_spec();
  s.weight_loops = 1.0;  // loops are not compared in a cycle not closed: no obstacle
  s.weight_collapse = 1.0;
  s.integration.collapse_strain = 0.5;
  std::vector<double> stiff = kTruth;
  stiff[0] *= 10.0;
  stiff[2] *= 3.0;
  stiff[3] *= 3.0;
  std::vector<double> r;
  const auto c = compare_runs(s, model_from_parameters(s, stiff), {a, b}, true, &r);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(c[0].ensemble_size, 2);
  const auto strain = [](const DemRun& run) {
    return std::max(std::abs(run.history.values("gamma").back()),
                    std::abs(run.history.values("eps_v").back()));
  };
  const double mean = 0.5 * (strain(a) + strain(b));
  EXPECT_NEAR(c[0].dem_collapse_strain, mean, 1e-15);
  ASSERT_LT(c[0].model_collapse_strain, mean);
  EXPECT_NEAR(r[0], std::log10(mean / c[0].model_collapse_strain), 1e-12);
  s.weight_collapse = 0.0;
  compare_runs(s, model_from_parameters(s, stiff), {a, b}, true, &r);
  EXPECT_TRUE(r.empty());
}

TEST(CollapseMisfit, ACollapseInTheFirstCycleIsComparedNow) {
  // A cap of 0.002, below γ_1 = 3.3e-3: the run closes no cycle. Without the measure it
  // compares nothing; with it, one residual: 0 for a model that collapses in cycle 1 too or
  // strains past γ_c by the end of it (the truth with a cap of 0.5: γ_1 = 3.3e-3), else
  // log10(γ_c / γ_1) of the model (a model 10 times stiffer, with surfaces 3 times larger).
  const DemRun first = load_run(write_run("collapse_first.h5", kTruth, 0.3, 20, 0.0, 1, 0.002));
  ASSERT_TRUE(first.collapsed);
  ASSERT_EQ(first.cycles, 0);
  FitSpec s = base_spec();
  std::vector<double> r;
  compare_runs(s, model_from_parameters(s, kTruth), {first}, true, &r);
  EXPECT_TRUE(r.empty()) << "weight 0: nothing compared";
  s.weight_collapse = 1.0;
  s.integration.collapse_strain = 0.002;
  auto c = compare_runs(s, model_from_parameters(s, kTruth), {first}, true, &r);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0], 0.0);
  EXPECT_TRUE(c[0].model_collapsed);
  s.integration.collapse_strain = 0.5;
  c = compare_runs(s, model_from_parameters(s, kTruth), {first}, true, &r);
  ASSERT_EQ(r.size(), 1u);
  // This file's history (the model's samples) ends at the last sample before the cap.
  const double gamma_c = std::max(std::abs(first.history.values("gamma").back()),
                                  std::abs(first.history.values("eps_v").back()));
  EXPECT_NEAR(c[0].dem_collapse_strain, gamma_c, 1e-15);
  EXPECT_FALSE(c[0].model_collapsed);
  EXPECT_GT(c[0].model_collapse_strain, gamma_c);
  EXPECT_EQ(r[0], 0.0);
  std::vector<double> stiff = kTruth;
  stiff[0] *= 10.0;
  stiff[2] *= 3.0;
  stiff[3] *= 3.0;
  c = compare_runs(s, model_from_parameters(s, stiff), {first}, true, &r);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(c[0].model.cycles_done, 1);
  ASSERT_LT(c[0].model_collapse_strain, gamma_c);
  EXPECT_NEAR(r[0], std::log10(gamma_c / c[0].model_collapse_strain), 1e-12);
  // It is one point of the noise floor, with no noise: the floor of this set is 0.
  EXPECT_EQ(relative_noise_floor(s, {first}), 0.0);
}

TEST(CollapseMisfit, ARoundTripWithCollapsesRecoversTheRecallAndWhereItFails) {
  // DEM-like ensembles from the truth with a strain cap of 0.012, three samples each with
  // 1 % noise on their cycles: at Δσ = 0.2 they complete 20 cycles, at 0.3 they collapse in
  // cycle N_c ≈ 11. Fitted back (recall free, started at 0.6) with the collapse and
  // tail-rate terms on, the model run without that cap (0.5), so that the collapse is judged
  // by its strain: the recall is recovered to the noise's level (1 % per sample, 0.6 % on
  // the mean of three), the collapse residual is 0 there, and the fitted model with the
  // DEM's cap collapses where the data do — in cycle N_c at 0.3, not within 20 cycles at
  // 0.2. The collapse term is weighted up 100 times, so that a term charging the truth
  // anything (its strain at the cycle's end instead of its peak, say) pulls the fit off it.
  std::vector<DemRun> runs;
  for (unsigned seed : {1u, 2u, 3u})
    for (double a : {0.2, 0.3})
      runs.push_back(load_run(write_run(fmt::format("trip_collapse_{}_{}.h5", a, seed), kTruth, a,
                                        20, kNoise, 40 + seed, 0.012)));
  int n_c = 0;
  for (const DemRun& r : runs) {
    if (r.amplitude != 0.3) {
      ASSERT_FALSE(r.collapsed);
      continue;
    }
    ASSERT_TRUE(r.collapsed);
    ASSERT_TRUE(n_c == 0 || n_c == r.cycles + 1) << "the samples collapse in one cycle";
    n_c = r.cycles + 1;
  }
  FitSpec s = base_spec();
  s.weight_collapse = 100.0;
  s.weight_tail_rate = 1.0;
  s.weight_dgamma_dN = 0.0;
  free_parameter(s, "recall", 0.05, 1.0);
  s.parameters[6].log_scale = false;
  s.parameters[6].value = 0.6;
  s.parameters[6].has_start = true;
  s.global_algorithm = "none";
  s.max_evaluations = 300;
  s.relative_tolerance = 1e-10;
  FitOptions o;
  o.identifiability = false;
  const FitResult f = fit_model(s, runs, {}, o);
  ASSERT_NE(f.status, FitStatus::failed) << f.message;
  EXPECT_NEAR(f.parameters[6], kTruth[6], 0.02 * kTruth[6]);
  for (const RunComparison& run : compare_runs(s, f.model, runs, true)) {
    if (run.amplitude != 0.3) continue;
    EXPECT_EQ(run.misfit_by_measure[7], 0.0) << run.file;
    EXPECT_GE(run.model_collapse_strain, run.dem_collapse_strain) << run.file;
  }
  plasticity::IntegrationOptions capped;
  capped.integrator = plasticity::Integrator::exact;
  capped.collapse_strain = 0.012;
  const auto at = [&](double a) {
    return plasticity::simulate(f.model, plasticity::cyclic_biaxial_path(kP0, a, kPeriod, 20),
                                capped);
  };
  const plasticity::Response fails = at(0.3), holds = at(0.2);
  EXPECT_EQ(fails.status, plasticity::RunStatus::collapse);
  EXPECT_EQ(fails.cycles_done + 1, n_c) << "the fitted model collapses in the DEM's cycle";
  EXPECT_EQ(holds.status, plasticity::RunStatus::complete);
}

TEST(TailRateMisfit, AModelThatCollapsesBeforeTheTailPaysTheWeight) {
  // As in ACollapsedDemRunIsComparedOverTheCyclesBothHave: the DEM run collapses at about
  // cycle 11, a softer model earlier; the model lacks the tail, so its one residual is w.
  const DemRun collapsed = load_run(write_run("tail_collapsed.h5", kTruth, 0.3, 20, 0.0, 1, 0.012));
  ASSERT_TRUE(collapsed.collapsed);
  FitSpec s = tail_rate_spec();
  s.weight_tail_rate = 2.0;
  s.integration.collapse_strain = 0.012;
  std::vector<double> v = kTruth;
  v[5] = 0.003;
  std::vector<double> r;
  const auto c = compare_runs(s, model_from_parameters(s, v), {collapsed}, true, &r);
  ASSERT_TRUE(c[0].feasible);
  ASSERT_LT(c[0].model.cycles_done, collapsed.cycles);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0], 2.0);
  EXPECT_TRUE(std::isnan(c[0].model_tail_rate));
}

// ---------------------------------------------------------------------------------------
// Parallel evaluation: the groups on threads, summed in order.
// ---------------------------------------------------------------------------------------

TEST(Parallel, OneAndTwoThreadsGiveTheSameFitBitForBit) {
  FitSpec s = recovery_spec();
  s.max_evaluations = 200;
  FitOptions o;
  o.identifiability = false;
  std::vector<double> r1, r2;
  s.threads = 1;
  const auto model = model_from_parameters(s, start_parameters(s));
  compare_runs(s, model, clean_runs(), true, &r1);
  const FitResult a = fit_model(s, clean_runs(), {}, o);
  s.threads = 2;
  compare_runs(s, model, clean_runs(), true, &r2);
  const FitResult b = fit_model(s, clean_runs(), {}, o);
  EXPECT_EQ(r1, r2);
  ASSERT_EQ(a.evaluations, b.evaluations);
  EXPECT_EQ(a.parameters, b.parameters);
  EXPECT_EQ(a.misfit, b.misfit);
  for (std::size_t k = 0; k < a.progress.size(); ++k)
    ASSERT_EQ(a.progress[k].misfit, b.progress[k].misfit) << k;
}

// ---------------------------------------------------------------------------------------
// Bounds: an optimum on a bound is flagged with the bound.
// ---------------------------------------------------------------------------------------

TEST(Identifiability, FlagsAnOptimumOnABound) {
  FitSpec s = base_spec();
  // G's truth 0.05 lies below these bounds: the best G is the lower bound. R_1's bounds
  // hold its truth: not flagged.
  free_parameter(s, "shear_modulus", 0.06, 0.2);
  free_parameter(s, "radius_min", 1e-6, 2e-5);
  s.max_evaluations = 400;
  FitOptions o;
  o.identifiability = false;
  const FitResult f = fit_model(s, {clean_runs()[1], clean_runs()[3]}, {}, o);
  ASSERT_EQ(f.at_bound.size(), 1u);
  EXPECT_EQ(f.at_bound[0].name, "shear_modulus");
  EXPECT_FALSE(f.at_bound[0].upper);
  EXPECT_LE(f.at_bound[0].distance, kBoundDistance);
  EXPECT_NEAR(f.parameters[0], 0.06, kBoundDistance * 0.06 * std::log(0.2 / 0.06));
  // Upper: the truth above the bounds.
  free_parameter(s, "shear_modulus", 0.01, 0.04);
  const FitResult g = fit_model(s, {clean_runs()[1], clean_runs()[3]}, {}, o);
  ASSERT_EQ(g.at_bound.size(), 1u);
  EXPECT_TRUE(g.at_bound[0].upper);
}

// ---------------------------------------------------------------------------------------
// Backbones.
// ---------------------------------------------------------------------------------------

namespace {

/// The model's strain under monotonic loading q: 0 → q_max at constant p (exact
/// integrator), sampled `samples` times.
plasticity::Response monotonic(const plasticity::ModelParameters& model, double q_max,
                               int samples) {
  plasticity::LoadPath path;
  path.p.control = plasticity::Control::stress;
  path.p.kind = plasticity::Channel::Kind::cosine;
  path.p.base = kP0;
  path.p.range = 0.0;
  path.p.period = 1.0;
  path.q.control = plasticity::Control::stress;
  path.q.kind = plasticity::Channel::Kind::table;
  path.q.times = {0.0, 1.0};
  path.q.values = {0.0, q_max};
  path.period = 1.0;
  path.cycles = 1;
  plasticity::IntegrationOptions o;
  o.integrator = plasticity::Integrator::exact;
  o.samples_per_cycle = samples;
  return plasticity::simulate(model, path, o);
}

FitSpec backbone_spec(Backbone backbone, int surfaces) {
  FitSpec s = base_spec();
  s.backbone = backbone;
  s.surfaces = surfaces;
  return s;
}

/// Hyperbolic truth: G = 0.05, γ_ref = 3e-3 (τ_max = 1.5e-4), τ_f = R_n = 1.2e-4, R_1 = 4e-6,
/// recall 0.3: at Δσ = 0.3 (q_max = 9e-5) γ is 2.5 times the elastic strain.
std::vector<double> hyperbolic_truth() {
  std::vector<double> v = kTruth;
  v[4] = v[5] = 0.0;  // the geometric moduli: unused
  v[13] = 3e-3;
  return v;
}

}  // namespace

TEST(Backbone, MonotonicCurveInterpolatesTheAnalyticBackboneWithinTheDerivedError) {
  struct Case {
    Backbone backbone;
    int surfaces;
    std::vector<double> values;
  };
  std::vector<double> ro = kTruth;
  ro[4] = ro[5] = 0.0;
  ro[14] = 2.0;  // α: plastic strain twice the elastic at the failure stress
  ro[15] = 2.5;  // ρ
  // Without recall: recall adds strain on first loading as the elements near saturation,
  // so the monotonic curve is the backbone's only at recall = 0.
  std::vector<double> hyperbolic = hyperbolic_truth();
  hyperbolic[6] = ro[6] = 0.0;
  for (const Case& c :
       {Case{Backbone::hyperbolic, 6, hyperbolic}, Case{Backbone::hyperbolic, 30, hyperbolic},
        Case{Backbone::ramberg_osgood, 8, ro}}) {
    const FitSpec s = backbone_spec(c.backbone, c.surfaces);
    const auto model = model_from_parameters(s, c.values);
    BackboneCurve curve;
    curve.kind = c.backbone;
    curve.shear_modulus = c.values[0];
    curve.failure_stress = c.values[3];
    curve.reference_strain = c.values[13];
    curve.alpha = c.values[14];
    curve.exponent = c.values[15];
    std::vector<double> radius;
    for (const auto& surface : model.surfaces) radius.push_back(surface.radius);
    // Nodes: the model's strain at R_k is the backbone's minus δ_1 = g(R_1), in closed
    // form from the surfaces (elastic R_k/G plus Σ (R_{j+1} − R_j)/H_j).
    const double delta = curve.plastic_strain(radius[0]);
    double plastic = 0.0;
    for (int k = 1; k < c.surfaces; ++k) {
      plastic += (radius[k] - radius[k - 1]) / model.surfaces[k - 1].modulus;
      EXPECT_NEAR(radius[k] / curve.shear_modulus + plastic, curve.strain(radius[k]) - delta,
                  1e-12 * curve.strain(radius[k]))
          << k;
    }
    // The nested model run to 0.999 R_n: every sample within the derived interval (to
    // round-off, 1e-12 of γ), and the interval is not vacuous: the largest error is at
    // least a tenth of the interval's width.
    const plasticity::Response r = monotonic(model, 0.999 * radius.back(), 2000);
    ASSERT_EQ(r.status, plasticity::RunStatus::complete) << r.message;
    const auto& q = r.history.values("q");
    const auto& gamma = r.history.values("gamma");
    double worst = 0.0, width = 0.0;
    for (std::size_t i = 1; i < q.size(); ++i) {
      const double e = gamma[i] - curve.strain(q[i]);
      const auto [lo, hi] = backbone_error_interval(curve, radius, q[i]);
      const double tol = 1e-12 * gamma[i];
      EXPECT_GE(e, lo - tol) << i;
      EXPECT_LE(e, hi + tol) << i;
      worst = std::max(worst, std::abs(e));
      width = std::max(width, std::max(std::abs(lo), std::abs(hi)));
    }
    std::printf("backbone %s, %d surfaces: largest |e| %.3g of γ(R_n) %.3g (bound %.3g)\n",
                to_string(c.backbone).c_str(), c.surfaces, worst, curve.strain(radius.back()),
                width);
    EXPECT_GT(worst, 0.1 * width);
  }
}

TEST(Backbone, AFitRecoversTheHyperbolicParameters) {
  const std::vector<double> truth = hyperbolic_truth();
  FitSpec s = backbone_spec(Backbone::hyperbolic, 8);
  std::vector<DemRun> runs;
  // "DEM" runs from the hyperbolic model (write_run's model comes from base_spec).
  for (double a : kAmplitudes) {
    const auto model = model_from_parameters(s, truth);
    const auto path = plasticity::cyclic_biaxial_path(kP0, a, kPeriod, 30);
    plasticity::IntegrationOptions o;
    o.integrator = plasticity::Integrator::exact;
    o.samples_per_cycle = 20;
    plasticity::Response r = plasticity::simulate(model, path, o);
    ASSERT_TRUE(r.complete());
    Table cycles_table = r.cycles;
    cycles_table.columns().push_back(
        {"sliding_fraction_max", "1", "", std::vector<double>(cycles_table.rows(), 0.0)});
    const std::string file = (scratch() / fmt::format("hyperbolic_{}.h5", a)).string();
    io::H5Writer out(file);
    run_file::DemRunMeta meta;
    meta.stress_unit = "k_n";
    meta.time_unit = "t_s";
    meta.p0 = kP0;
    meta.amplitude = a;
    meta.period = kPeriod;
    meta.cycles_requested = 30;
    meta.samples_per_cycle = 20;
    meta.complete = true;
    meta.status = "complete";
    meta.cycles_done = r.cycles_done;
    run_file::write_dem_run_meta(out, meta);
    out.write_table("/cycles", cycles_table);
    out.write_table("/history", r.history);
    out.commit();
    runs.push_back(load_run(file));
  }
  s.parameters[4].value = s.parameters[5].value = 0.0;
  s.parameters[13].value = truth[13];
  s.parameters[13].log_scale = true;
  free_parameter(s, "shear_modulus", 0.01, 0.2);
  free_parameter(s, "reference_strain", 1e-3, 1e-2);
  free_parameter(s, "radius_min", 1e-6, 2e-5);
  free_parameter(s, "recall", 0.0, 1.0);
  s.parameters[6].log_scale = false;
  s.max_evaluations = 2500;
  s.global_fraction = 0.5;
  s.relative_tolerance = 1e-12;
  const FitResult f = fit_model(s, runs, {});
  std::printf("hyperbolic fit: %d evaluations (%d infeasible), %.2f s, misfit %.3g\n",
              f.evaluations, f.infeasible, f.seconds, f.misfit);
  for (int i : fitted_indices(s)) {
    std::printf("  %-16s %.9g (truth %.9g, error %.2e)\n", parameter_names()[i].c_str(),
                f.parameters[i], truth[i], relative_error(f.parameters[i], truth[i]));
    // Noise-free: converges to the truth (as RecoversTheParametersWithoutNoise).
    EXPECT_LT(relative_error(f.parameters[i], truth[i]), 1e-6) << parameter_names()[i];
  }
  EXPECT_LT(f.misfit, 1e-10);
}

TEST(FitFile, BackboneKeysAndTheirErrors) {
  const fs::path dir = scratch() / "fitfile_backbone";
  fs::create_directories(dir);
  write_run("fitfile_backbone/a.h5", kTruth, 0.1, 2);
  const std::string common =
      "[parameters.shear_modulus]\nbounds = [0.01, 1.0]\n"
      "[parameters.bulk_modulus]\nvalue = 0.1\n[parameters.radius_min]\nvalue = 1e-6\n"
      "[parameters.radius_max]\nvalue = 1e-4\n";
  auto parse = [&](const std::string& fit, const std::string& tail) {
    return error_of([&] {
      parse_fit_spec("[fit]\nruns = [\"a.h5\"]\n" + fit + common + tail, "f.toml", dir.string());
    });
  };
  const std::string hyperbolic = "backbone = \"hyperbolic\"\n";
  EXPECT_EQ(parse(hyperbolic, "[parameters.reference_strain]\nbounds = [1e-4, 1e-2]\n"),
            "(no error)");
  const FitSpec s =
      parse_fit_spec("[fit]\nruns = [\"a.h5\"]\n" + hyperbolic + common +
                         "[parameters.reference_strain]\nvalue = 1e-3\n[optimizer]\nthreads = 3\n",
                     "f.toml", dir.string());
  EXPECT_EQ(s.backbone, Backbone::hyperbolic);
  EXPECT_EQ(s.threads, 3);
  EXPECT_EQ(s.parameters[13].value, 1e-3);
  EXPECT_EQ(s.parameters[4].value, 0.0);  // modulus_max: unused
  std::string e = parse("backbone = \"cubic\"\n", "");
  EXPECT_NE(e.find("f.toml:3:12: fit.backbone = \"cubic\" is not allowed: allowed values are "
                   "\"geometric\", \"hyperbolic\", \"ramberg_osgood\""),
            std::string::npos)
      << e;
  e = parse(hyperbolic, "");
  EXPECT_NE(e.find("[parameters.reference_strain] is missing (fit.backbone = \"hyperbolic\" "
                   "needs it)"),
            std::string::npos)
      << e;
  e = parse(hyperbolic,
            "[parameters.reference_strain]\nvalue = 1e-3\n[parameters.modulus_max]\nvalue = 1\n");
  EXPECT_NE(e.find("f.toml:14:1: [parameters.modulus_max] is not used by fit.backbone = "
                   "\"hyperbolic\""),
            std::string::npos)
      << e;
  e = parse("backbone = \"ramberg_osgood\"\n",
            "[parameters.ro_alpha]\nvalue = 1\n[parameters.ro_exponent]\nvalue = 1\n");
  EXPECT_NE(e.find("parameters.ro_exponent.value = 1 is out of range: allowed > 1"),
            std::string::npos)
      << e;
  e = parse("backbone = \"hyperbolic\"\nform = \"stress_ratio\"\n", "");
  EXPECT_NE(e.find("fit.backbone = \"hyperbolic\" needs form = \"stress\""), std::string::npos)
      << e;
  e = parse("",
            "[parameters.modulus_max]\nvalue = 0.3\n[parameters.modulus_min]\nvalue = 0.01\n"
            "[optimizer]\nthreads = -1\n");
  EXPECT_NE(e.find("optimizer.threads = -1 is out of range: allowed 0 … 1024"), std::string::npos)
      << e;
  // A hyperbola whose asymptote is below the failure stress is no model.
  FitSpec b = backbone_spec(Backbone::hyperbolic, 4);
  std::vector<double> v = hyperbolic_truth();
  v[13] = 1e-3;  // G γ_ref = 5e-5 < R_n = 1.2e-4
  EXPECT_NE(error_of([&] { model_from_parameters(b, v); }).find("must be below the asymptote"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------
// `shakedown compare DEM.h5 MODEL.toml --fit FIT.toml`: the misfit the fit reports for it.
// ---------------------------------------------------------------------------------------

namespace {

int run_shakedown(const std::string& args, std::string* output = nullptr) {
  const fs::path log = scratch() / "command.log";
  const std::string binary = std::string(SHAKEDOWN_BINARY_DIR) + "/shakedown";
  const int status = std::system((binary + " " + args + " > " + log.string() + " 2>&1").c_str());
  if (output) {
    std::stringstream ss;
    ss << std::ifstream(log).rdbuf();
    *output = ss.str();
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// runs[].misfit of `file` in a report.json.
double report_misfit(const fs::path& report, const std::string& file) {
  std::ifstream in(report / "report.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const auto& r : j.at("runs"))
    if (fs::path(r.at("file").get<std::string>()).filename() == fs::path(file).filename())
      return r.at("misfit").get<double>();
  return NAN;
}

}  // namespace

TEST(CompareCli, WithFitReportsTheMisfitTheFitGivesTheRun) {
  const fs::path dir = scratch() / "compare_cli";
  fs::create_directories(dir);
  const std::string a = write_run("compare_cli/a.h5", kTruth, 0.1, 12, kNoise, 3);
  const std::string b = write_run("compare_cli/b.h5", kTruth, 0.3, 12, kNoise, 4);
  // Non-default misfit settings (first_cycle, loops), which compare without --fit ignores.
  std::ofstream(dir / "fit.toml") << R"([fit]
runs = ["a.h5", "b.h5"]
surfaces = 6
[parameters.shear_modulus]
bounds = [0.01, 0.2]
[parameters.bulk_modulus]
value = 0.08
[parameters.radius_min]
value = 4e-6
[parameters.radius_max]
value = 1.2e-4
[parameters.modulus_max]
bounds = [0.1, 1.0]
[parameters.modulus_min]
value = 0.01
[parameters.recall]
value = 0.3
[misfit]
weights = { loops = 1 }
loop_every = 4
first_cycle = 2
[optimizer]
max_evaluations = 40
[integration]
integrator = "exact"
)";
  std::string log;
  ASSERT_EQ(run_shakedown(fmt::format("fit {} -o {} --no-limits -q", (dir / "fit.toml").string(),
                                      (dir / "fit_report").string()),
                          &log),
            0)
      << log;
  const fs::path model = dir / "fit_report" / "model.toml";
  for (const std::string& run : {a, b}) {
    const fs::path out = dir / ("compare_" + fs::path(run).stem().string());
    ASSERT_EQ(run_shakedown(fmt::format("compare {} {} --fit {} -o {} -q", run, model.string(),
                                        (dir / "fit.toml").string(), out.string()),
                            &log),
              0)
        << log;
    const double fit_misfit = report_misfit(dir / "fit_report", run);
    const double compared = report_misfit(out, run);
    // The fitted model round-trips through model.toml with 17 digits: the same numbers.
    EXPECT_NEAR(compared, fit_misfit, 1e-12 * fit_misfit) << run;
    // Without --fit: the default weights and the run's own scales, another number.
    ASSERT_EQ(run_shakedown(fmt::format("compare {} {} -o {} -q", run, model.string(),
                                        (out.string() + "_plain")),
                            &log),
              0)
        << log;
    EXPECT_GT(std::abs(report_misfit(out.string() + "_plain", run) / fit_misfit - 1.0), 1e-3);
    // The summary (stdout) is out before the line saying where the report is (stderr), also
    // when both go to one file, where stdout is buffered until the program exits.
    std::string tail = log.substr(0, log.find_last_not_of('\n') + 1);
    tail = tail.substr(tail.find_last_of('\n') + 1);
    EXPECT_NE(tail.find("wrote "), std::string::npos) << log;
  }
  // A run the fit does not compare: bad input (2), named.
  const std::string c = write_run("compare_cli/c.h5", kTruth, 0.2, 12);
  EXPECT_EQ(run_shakedown(fmt::format("compare {} {} --fit {} -o {} -q", c, model.string(),
                                      (dir / "fit.toml").string(), (dir / "compare_c").string()),
                          &log),
            2);
  EXPECT_NE(log.find("is not one of the runs or validation runs of"), std::string::npos) << log;
}

// ---------------------------------------------------------------------------------------
// Profile intervals of a derived scalar.
// ---------------------------------------------------------------------------------------

TEST(Profile, QuadraticMisfitGivesTheClosedFormInterval) {
  // misfit(x) = m0 + Σ ((x_i − c_i)/s_i)², f(x) = a·x: over misfit ≤ T the range of f is
  // a·c ± √(T − m0) √(Σ a_i² s_i²) (the support function of an ellipsoid).
  const std::vector<double> c = {0.4, 0.5, 0.6}, s = {0.1, 0.05, 0.2}, a = {1.0, -2.0, 0.5};
  const double m0 = 1.0, T = 1.5;
  int calls = 0;
  auto misfit = [&](const std::vector<double>& x) {
    ++calls;
    double q = m0;
    for (int i = 0; i < 3; ++i) q += std::pow((x[i] - c[i]) / s[i], 2);
    return q;
  };
  int f_calls = 0;
  auto f = [&](const std::vector<double>& x) {
    ++f_calls;
    return a[0] * x[0] + a[1] * x[1] + a[2] * x[2];
  };
  const ProfileInterval p = profile_range(misfit, f, c, T, 2000);
  // f (which may be costly, e.g. a limit of the model) once per point: at the best point,
  // at the 3 first steps that scale it, and at most once per point of the searches.
  EXPECT_LE(f_calls, p.evaluations + 3);
  double centre = 0.0, spread = 0.0;
  for (int i = 0; i < 3; ++i) centre += a[i] * c[i], spread += a[i] * a[i] * s[i] * s[i];
  const double half = std::sqrt(T - m0) * std::sqrt(spread);
  std::printf("quadratic profile: [%.9g, %.9g], closed form [%.9g, %.9g], %d evaluations\n",
              p.lower, p.upper, centre - half, centre + half, p.evaluations);
  EXPECT_DOUBLE_EQ(p.value, centre);
  // The extremes are feasible points (never outside), within COBYLA's xtol_rel 1e-6 of the
  // optimum: 1e-5 of the half width.
  EXPECT_LE(p.upper, centre + half + 1e-12);
  EXPECT_GE(p.lower, centre - half - 1e-12);
  EXPECT_NEAR(p.upper, centre + half, 1e-5 * half);
  EXPECT_NEAR(p.lower, centre - half, 1e-5 * half);
  EXPECT_LE(misfit(p.upper_at), T);
  EXPECT_EQ(p.evaluations, calls - 1);
  // A bound cuts the region: f = x_0 with c_0 = 0.02 < s_0 √(T − m0) = 0.0707: lower = 0.
  const std::vector<double> near_bound = {0.02, 0.5, 0.6};
  auto misfit_b = [&](const std::vector<double>& x) {
    return misfit({x[0] - near_bound[0] + c[0], x[1], x[2]});
  };
  const ProfileInterval b = profile_range(
      misfit_b, [](const std::vector<double>& x) { return x[0]; }, near_bound, T);
  EXPECT_NEAR(b.lower, 0.0, 1e-9);
  EXPECT_NEAR(b.upper, 0.02 + s[0] * std::sqrt(T - m0), 1e-5 * s[0]);
  // Δχ² of one degree of freedom: 1 at 68.27 %, 3.841 at 95 %.
  EXPECT_NEAR(chi2_quantile_1(0.682689492137086), 1.0, 1e-12);
  EXPECT_NEAR(chi2_quantile_1(0.95), 3.841458820694124, 1e-12);
}

TEST(Profile, IntervalOfAFittedParameterIsItsStandardErrorWhereTheModelIsNearlyLinear) {
  // The additive-noise fit of StandardErrorsCoverTheTruthUnderResidualNoise: there the
  // linearised covariance is right, so the 68 % profile interval of f = G is G ± its
  // standard error to the nonlinearity over one standard error (0.1–1 %: 5 % allowed).
  const std::vector<DemRun> runs = noisy_runs("profile_additive", 0.01, true);
  FitSpec s = recovery_spec();
  s.floor_fraction = 0.0;
  s.max_evaluations = 3000;
  const FitResult fit = fit_model(s, runs, {});
  ASSERT_EQ(fit.identifiability.names[0], "shear_modulus");
  const double se = fit.identifiability.std_error[0];
  const ProfileInterval p = profile_interval(
      s, runs, fit, [](const std::vector<double>& v) { return v[0]; }, 0.682689492137086, 3000);
  std::printf("profile of G: %.6g [%.6g, %.6g], standard error %.3g, %d evaluations\n", p.value,
              p.lower, p.upper, se, p.evaluations);
  EXPECT_EQ(p.value, fit.parameters[0]);
  EXPECT_NEAR((p.upper - p.value) / se, 1.0, 0.05);
  EXPECT_NEAR((p.value - p.lower) / se, 1.0, 0.05);
  EXPECT_NEAR(p.delta_chi2, 1.0, 1e-9);
}

// ---------------------------------------------------------------------------------------
// The synthetic round trip: DEM-like ensembles generated by a known model (1 %
// noise per sample, three samples per amplitude), fitted back; the model's limits at the
// fit are those of the truth to 2 %; the report leads with them.
// ---------------------------------------------------------------------------------------

TEST(RoundTrip, AnEnsembleFitRecoversTheLimitsAndTheReportLeadsWithThem) {
  FitSpec s = recovery_spec();
  s.max_evaluations = 2000;  // as in Ensemble.FitReachesTheNoiseLevel…
  const FitResult f = fit_model(s, ensemble_runs(), {validation_run()});
  plasticity::LimitOptions lo;
  lo.relative_tolerance = 1e-3;
  const plasticity::ShakedownLimits truth =
      plasticity::find_limits(model_from_parameters(s, kTruth), kP0, kPeriod, lo);
  const ModelLimits fitted = model_limits(s, f, kP0, kPeriod, 20, lo);
  ASSERT_EQ(fitted.failed, 0);
  // Recall makes this model ratchet from its first yield (R_1) on, and collapse where the
  // recall saturates; both onsets are inside the searched range.
  for (const auto& [key, t, b] :
       {std::tuple<std::string, const plasticity::LimitBracket*, const plasticity::LimitBracket*>{
            "ratcheting", &truth.ratcheting, &fitted.best.ratcheting},
        {"collapse", &truth.collapse, &fitted.best.collapse}}) {
    ASSERT_TRUE(t->found() && b->found()) << key;
    const std::array<double, 3>* p = nullptr;
    for (std::size_t i = 0; i < fitted.names.size(); ++i)
      if (fitted.names[i] == key) p = &fitted.percentiles[i];
    ASSERT_NE(p, nullptr) << key;
    // Recovered: within 2 % of the truth (the data carry 1 % noise per sample, 0.6 % on the
    // mean of three). NOT asserted: the truth lies 0.8 (ratcheting) and 1.4 (collapse)
    // 16–84 % half-widths from the fit's estimate (4.3 and 2.2 when the rate was compared
    // cycle by cycle), a spread from the covariance that need not hold for the limits of a
    // nonlinear model; the profile interval of the limit
    // (calibration/detail/profile.hpp) is narrower still, COBYLA on a limit that bisection makes a
    // step function of the parameters.
    const double half_width = 0.5 * ((*p)[2] - (*p)[0]);
    std::printf("round trip %s: truth %.6g, fit %.6g, 16–84 %% %.6g … %.6g: %.2f half-widths\n",
                key.c_str(), t->estimate, b->estimate, (*p)[0], (*p)[2],
                std::abs(b->estimate - t->estimate) / half_width);
    EXPECT_GT(half_width, 0.0) << key;
    EXPECT_LE(std::abs(b->estimate - t->estimate), 0.02 * t->estimate) << key;
  }

  // The report of this fit leads with those limits (scripts/check_report.py's layout check).
  ReportInput in;
  in.title = "round trip";
  std::vector<DemRun> runs = ensemble_runs();
  runs.push_back(validation_run());
  in.runs = runs;
  in.spec = s;
  in.fit = f;
  in.model = f.model;
  in.dem_limits = dem_limits(runs);
  in.model_limits = fitted;
  in.model_rates =
      model_ratcheting_rates(f.model, kP0, kPeriod, kCycles, {0.01, 0.1, 0.3, 1.0}, s.integration);
  const fs::path dir = scratch() / "round_trip_report";
  fs::remove_all(dir);
  (void)write_report(dir.string(), in);
  const std::string cmd = "/usr/bin/python3 " + std::string(SHAKEDOWN_SOURCE_DIR) +
                          "/scripts/check_report.py " + dir.string() + " > /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream md(dir / "report.md");
  std::stringstream text;
  text << md.rdbuf();
  const std::string answer = text.str().substr(0, text.str().find("## DEM runs"));
  EXPECT_NE(answer.find(fmt::format("{:.4g}", fitted.best.ratcheting.estimate)), std::string::npos)
      << answer;
}

// A run name longer than the file system allows (a fuzz_fit_file input) is bad input
// naming the key, not a std::filesystem::filesystem_error escaping the parser.
TEST(FitFile, RunNameTooLongIsAnError) {
  const std::string data = std::string(SHAKEDOWN_SOURCE_DIR) + "/tests/data";
  std::ifstream in(data + "/fuzz_fit_file_long_name.toml");
  std::stringstream text;
  text << in.rdbuf();
  try {
    (void)parse_fit_spec(text.str(), "fuzz.toml", data);
    ADD_FAILURE() << "the fit file was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos) << e.what();
  }
}

// The threshold on the recall (plasticity/model.hpp) in a fit: the "true" material with
// θ = 0.5 ratchets only above Δσ_r = 2 [θ R_n + (1 − θ) R_1]/P0 = 0.2067 (docs/plasticity.md
// §7). Runs on both sides of it determine θ and the recall apart; runs below it see neither
// (Mróz loops: the recall never acts), and a single run above it holds one steady rate, which
// a combination of the two can match: the pair is confounded. A fit from a start away from
// the truth recovers θ (noise-free data: to the local optimiser's tolerance).
TEST(FitThreshold, RecoversTheThresholdAndTellsWhenTheDataCannotSeparateIt) {
  std::vector<double> truth = kTruth;
  const auto theta = static_cast<std::size_t>(Parameter::recall_threshold);
  truth[theta] = 0.5;
  const double onset = 2.0 * (0.5 * truth[3] + 0.5 * truth[2]) / kP0;
  ASSERT_NEAR(onset, 0.2067, 1e-4);
  std::vector<DemRun> below, above;
  for (double a : {0.1, 0.18})
    below.push_back(load_run(write_run(fmt::format("theta_{}.h5", a), truth, a, 20)));
  for (double a : {0.25, 0.32})
    above.push_back(load_run(write_run(fmt::format("theta_{}.h5", a), truth, a, 20)));
  FitSpec s = base_spec();
  free_parameter(s, "recall", 0.0, 1.0);
  s.parameters[6].log_scale = false;
  free_parameter(s, "recall_threshold", 0.0, 0.9);
  std::vector<DemRun> both = below;
  both.insert(both.end(), above.begin(), above.end());
  const Identifiability all = identifiability(s, both, truth);
  EXPECT_TRUE(all.undetermined.empty());
  EXPECT_TRUE(all.confounded.empty()) << all.correlation;
  const Identifiability blind = identifiability(s, below, truth);
  EXPECT_EQ(blind.undetermined, (std::vector<std::string>{"recall", "recall_threshold"}));
  const Identifiability one = identifiability(s, {above.front()}, truth);
  std::cout << "  one run above the onset: correlation " << one.correlation(0, 1) << "\n";
  ASSERT_EQ(one.confounded.size(), 1u) << one.correlation;
  EXPECT_EQ(one.confounded.front(),
            (std::pair<std::string, std::string>{"recall", "recall_threshold"}));
  // The fit.
  s.global_algorithm = "none";
  s.max_evaluations = 400;
  s.relative_tolerance = 1e-12;
  s.parameters[6].value = 0.45;
  s.parameters[6].has_start = true;
  s.parameters[theta].value = 0.3;
  s.parameters[theta].has_start = true;
  FitOptions o;
  o.identifiability = false;
  const FitResult f = fit_model(s, both, {}, o);
  ASSERT_NE(f.status, FitStatus::failed) << f.message;
  EXPECT_NEAR(f.parameters[theta], 0.5, 1e-4);
  EXPECT_NEAR(f.parameters[6], truth[6], 1e-4);
  EXPECT_TRUE(f.model.recall_threshold.on());
}
