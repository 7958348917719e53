// The model's parameters (validation, TOML round trip, derived compliances), loading paths
// (channels, breakpoints, path files, DEM run files) and the Recorder's bookkeeping.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "common/cyclic_load.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "plasticity/response.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using namespace shakedown;
using namespace shakedown::plasticity;

namespace {

using shakedown::testing_support::error_of;

fs::path scratch() {
  static const fs::path dir = shakedown::testing_support::make_scratch_folder("shakedown_model");
  return dir;
}

const char* kThreeSurfaces = R"(
[model]
name = "three"
form = "stress"

[elasticity]
shear_modulus = 175.0
bulk_modulus = 300.0

[surfaces]
radius = [1.75, 2.5, 3.0]
modulus = [131.25, 29.166666666666668, 0.0]
)";

std::string with(const std::string& base, const std::string& from, const std::string& to) {
  std::string s = base;
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

}  // namespace

TEST(ModelParameters, ParsesAndRoundTrips) {
  ModelParameters m = parse_model(kThreeSurfaces, "three.toml");
  ASSERT_EQ(m.size(), 3);
  EXPECT_EQ(m.surfaces[1].radius, 2.5);
  EXPECT_EQ(m.surfaces[2].modulus, 0.0);
  EXPECT_EQ(m.surfaces[0].recall, 0.0);  // default
  EXPECT_EQ(m.elasticity.bulk_modulus, 300.0);
  EXPECT_TRUE(m.has_failure_surface());
  EXPECT_TRUE(m.rate_independent());
  m.surfaces[0].recall = 0.125;
  m.viscosity = 1.0 / 3.0;
  m.dilatancy = {0.3, 0.7};
  const ModelParameters back = parse_model(to_toml(m), "round trip");
  ASSERT_EQ(back.size(), 3);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(back.surfaces[k].radius, m.surfaces[k].radius);
    EXPECT_EQ(back.surfaces[k].modulus, m.surfaces[k].modulus);  // 17 digits: exact
    EXPECT_EQ(back.surfaces[k].recall, m.surfaces[k].recall);
  }
  EXPECT_EQ(back.viscosity, m.viscosity);
  EXPECT_EQ(back.dilatancy.rate, 0.3);
  EXPECT_EQ(back.dilatancy.stress_ratio, 0.7);
}

TEST(ModelParameters, ScalarRecallIsBroadcast) {
  const auto m = parse_model(with(kThreeSurfaces, "modulus = [131.25, 29.166666666666668, 0.0]",
                                  "modulus = [131.25, 29.0, 10.0]\nrecall = 2.0"),
                             "x");
  for (const auto& s : m.surfaces) EXPECT_EQ(s.recall, 2.0);
}

TEST(ModelParameters, ErrorsNameTheParameterAndTheRule) {
  auto parse = [](const std::string& text) {
    return error_of([&] { parse_model(text, "m.toml"); });
  };
  EXPECT_NE(parse(with(kThreeSurfaces, "[1.75, 2.5, 3.0]", "[1.75, 1.5, 3.0]"))
                .find("surfaces.radius must increase strictly"),
            std::string::npos);
  EXPECT_NE(parse(with(kThreeSurfaces, "[131.25, 29.166666666666668, 0.0]", "[10, 29, 0]"))
                .find("modulus[1] = 29 is not below modulus[0] = 10"),
            std::string::npos);
  EXPECT_NE(parse(with(kThreeSurfaces, "[131.25, 29.166666666666668, 0.0]", "[10, 0, 0]"))
                .find("only on the outermost surface"),
            std::string::npos);
  EXPECT_NE(parse(with(kThreeSurfaces, "modulus = [131.25, 29.166666666666668, 0.0]",
                       "modulus = [131.25, 29.0, 1.0]\nrecall = [0, -1, 0]"))
                .find("surfaces.recall[1] = -1 must be finite and >= 0"),
            std::string::npos);
  EXPECT_NE(parse(with(kThreeSurfaces, "shear_modulus = 175.0", "shear_modulus = -1"))
                .find("elasticity.shear_modulus = -1 must be finite and > 0"),
            std::string::npos);
  EXPECT_NE(parse(with(kThreeSurfaces, "form = \"stress\"", "form = \"strain\""))
                .find("model.form = \"strain\""),
            std::string::npos);
  EXPECT_NE(parse(with(kThreeSurfaces, "form = \"stress\"", "form = \"stress_ratio\""))
                .find("must be < 1 in the stress_ratio form"),
            std::string::npos);
  EXPECT_NE(parse(with(kThreeSurfaces, "name = \"three\"", "name = \"three\"\nviscosty = 1"))
                .find("unknown key model.viscosty"),
            std::string::npos);
  EXPECT_NE(parse(with(kThreeSurfaces, "[1.75, 2.5, 3.0]", "[1.75, 2.5]")).find("same length"),
            std::string::npos);
  EXPECT_NE(parse(std::string(kThreeSurfaces) + "[extra]\n").find("unknown table [extra]"),
            std::string::npos);
  // The position of a TOML syntax error is given.
  EXPECT_NE(parse("[model\n").find("m.toml:1:"), std::string::npos);
  EXPECT_NE(error_of([] { load_model("/nonexistent/m.toml"); }).find("/nonexistent/m.toml"),
            std::string::npos);
}

TEST(ModelParameters, ElementCompliancesAreTheSeriesForm) {
  // 1/H_k = Σ_{j≤k} c_j (docs/physics.md §3, equivalent series form).
  const auto m = parse_model(kThreeSurfaces, "x");
  const auto c = element_compliances(m);
  EXPECT_DOUBLE_EQ(c[0], 1.0 / 131.25);
  EXPECT_NEAR(c[0] + c[1], 1.0 / 29.166666666666668, 1e-15);
  EXPECT_TRUE(std::isinf(c[2]));
  // Moduli twelve decades apart keep their relative accuracy.
  ModelParameters wide = m;
  wide.surfaces = {{1.0, 1e12, 0.0}, {2.0, 1.0, 0.0}, {3.0, 0.0, 0.0}};
  const auto cw = element_compliances(wide);
  EXPECT_DOUBLE_EQ(cw[0], 1e-12);
  EXPECT_NEAR(cw[1], 1.0 - 1e-12, 1e-16);
}

TEST(ModelParameters, IwanSystemMapsToMroz) {
  // k = [100, 50, 25], ε_y = [0.01, 0.02, 0.04]: G = 175, R = F(ε_y) = 1.75, 2.5, 3.0;
  // tangent moduli 75, 25, 0 ⇒ H = 1/(1/75 − 1/175) = 131.25, 1/(1/25 − 1/175) = 175/6.
  const auto m = mroz_from_iwan({100, 50, 25}, {0.01, 0.02, 0.04});
  EXPECT_DOUBLE_EQ(m.elasticity.shear_modulus, 175.0);
  ASSERT_EQ(m.size(), 3);
  EXPECT_DOUBLE_EQ(m.surfaces[0].radius, 1.75);
  EXPECT_DOUBLE_EQ(m.surfaces[1].radius, 2.5);
  EXPECT_DOUBLE_EQ(m.surfaces[2].radius, 3.0);
  EXPECT_NEAR(m.surfaces[0].modulus, 131.25, 1e-12);
  EXPECT_NEAR(m.surfaces[1].modulus, 175.0 / 6.0, 1e-12);
  EXPECT_EQ(m.surfaces[2].modulus, 0.0);
}

TEST(Path, CyclicBiaxialPathIsTheDemLoading) {
  const double p0 = 6e-4, a = 0.01, t0 = 1000.0;
  const LoadPath path = cyclic_biaxial_path(p0, a, t0, 3);
  for (double t : {0.0, 125.0, 500.0, 730.0, 1000.0, 2250.0}) {
    const double s2 = p0 * (1.0 + 0.5 * a * (1.0 - std::cos(2.0 * M_PI * t / t0)));
    const double q = path.q.value(t), p = path.p.value(t);
    EXPECT_NEAR(p - q, p0, 1e-18);  // σ_1 = P0
    EXPECT_NEAR(p + q, s2, 1e-18);  // σ_2 of docs/physics.md §2.4
    const double h = 1e-3;          // central difference, error O(h²) ~ 1e-13 of the rate
    EXPECT_NEAR(path.q.rate(t), (path.q.value(t + h) - path.q.value(t - h)) / (2 * h), 1e-15);
  }
  const auto b = path.breakpoints();
  ASSERT_EQ(b.size(), 5u);  // half periods inside (0, 3000)
  EXPECT_DOUBLE_EQ(b[0], 500.0);
  EXPECT_DOUBLE_EQ(b[4], 2500.0);
  EXPECT_NE(error_of([] { cyclic_biaxial_path(-1.0, 0.1, 1.0, 1); }).find("p0 = -1"),
            std::string::npos);
}

TEST(Path, TablePathFromCsvAndToml) {
  const fs::path dir = scratch();
  {
    std::ofstream csv(dir / "strain.csv");
    csv << "t [s],p [Pa],gamma [1]\n0,100,0\n1,100,0.01\n2,100,-0.01\n3,100,0.0\n";
  }
  {
    std::ofstream toml(dir / "strain.toml");
    toml << "[path]\nkind = \"table\"\nfile = \"strain.csv\"\np_control = \"stress\"\n"
            "q_control = \"strain\"\nperiod = 3.0\ncycles = 1\n";
  }
  const LoadPath path = load_path((dir / "strain.toml").string());
  EXPECT_EQ(path.q.control, Control::strain);
  EXPECT_DOUBLE_EQ(path.q.value(1.5), 0.0);
  EXPECT_DOUBLE_EQ(path.q.value(0.25), 0.0025);
  EXPECT_DOUBLE_EQ(path.q.rate(1.5), -0.02);
  EXPECT_DOUBLE_EQ(path.q.rate(1.0), -0.02);  // right derivative at a knot
  EXPECT_EQ(path.breakpoints(), (std::vector<double>{1.0, 2.0}));
  {
    std::ofstream csv(dir / "bad.csv");
    csv << "t,p,gamma\n0,100,0\n1,100,x\n";
  }
  const std::string bad =
      "[path]\nkind = \"table\"\nfile = \"bad.csv\"\np_control = \"stress\"\n"
      "q_control = \"strain\"\nperiod = 1.0\ncycles = 1\n";
  EXPECT_NE(error_of([&] { parse_path(bad, "b.toml", dir.string()); }).find("bad.csv:3"),
            std::string::npos);
  // Malformed tables: no data rows, a number with a tail, a trailing empty cell.
  for (const char* rows : {"", "0,100,0\n1,100,0.01x\n", "0,100,0\n1,100,0.01,\n"}) {
    std::ofstream(dir / "bad.csv") << "t,p,gamma\n" << rows;
    EXPECT_NE(error_of([&] { parse_path(bad, "b.toml", dir.string()); }).find("bad.csv"),
              std::string::npos)
        << rows;
  }
  const std::string unknown =
      "[path]\nkind = \"cyclic\"\np0 = 1\namplitude = 0.1\nperiod = 1\n"
      "cycles = 2\nperiods = 3\n";
  EXPECT_NE(error_of([&] { parse_path(unknown, "u.toml", "."); }).find("unknown key path.periods"),
            std::string::npos);
}

TEST(Path, DemRunFileGivesItsAppliedPath) {
  // A file with the layout dem/ writes: /meta attributes, /meta/scene, /history.
  const double p0 = 6e-4, a = 0.05, t0 = 1000.0;
  auto write = [&](const fs::path& file, double perturbation) {
    io::H5Writer out(file.string());
    run_file::DemRunMeta meta;
    meta.stress_unit = "k_n";
    meta.time_unit = "t_s";
    meta.p0 = p0;
    meta.amplitude = a;
    meta.period = t0;
    meta.cycles_requested = 5;
    meta.cycles_done = 2;
    run_file::write_dem_run_meta(out, meta);
    Table h("history");
    h.add_column("t", "t_s", "");
    h.add_column("sigma1", "k_n", "");
    h.add_column("sigma2", "k_n", "");
    for (int i = 0; i <= 40; ++i) {
      const double t = 50.0 * i;
      h.append_row({t, p0,
                    p0 * (1 + 0.5 * a * (1 - std::cos(2 * M_PI * t / t0))) +
                        (i == 17 ? perturbation : 0.0)});
    }
    out.write_table("/history", h);
    out.commit();
  };
  write(scratch() / "dem_ok.h5", 0.0);
  const LoadPath path = path_from_dem_file((scratch() / "dem_ok.h5").string());
  EXPECT_EQ(path.cycles, 2);  // the cycles the file holds, not the scene's request
  EXPECT_DOUBLE_EQ(path.p0, p0);
  EXPECT_DOUBLE_EQ(path.amplitude, a);
  EXPECT_DOUBLE_EQ(path.period, t0);
  // A file of shakedown < 0.2 kept the loading only in /meta/scene: named as such.
  {
    io::H5Writer out((scratch() / "dem_old.h5").string());
    out.write_attributes("/meta", {{"stress_unit", std::string("k_n")},
                                   {"sign_convention", std::string("compression positive")},
                                   {"cycles_done", std::int64_t{2}}});
    out.commit();
  }
  const std::string old =
      error_of([&] { path_from_dem_file((scratch() / "dem_old.h5").string()); });
  EXPECT_NE(old.find("before 0.2"), std::string::npos) << old;
  // A damaged history (NaN) is named, not compared as "no difference".
  write(scratch() / "dem_nan.h5", NAN);  // NaN at row 17
  const std::string nan =
      error_of([&] { path_from_dem_file((scratch() / "dem_nan.h5").string()); });
  EXPECT_NE(nan.find("/history/sigma2 row 17 is not finite"), std::string::npos) << nan;
}

// The model's DEM path is the DEM's load, CyclicLoad, to the last bit: q(t) and p(t) of the
// path's channels against CyclicLoad's over cycles, for a tiny and a large Δσ (the channel's
// halving of the range is exact, and both take the same cosine of the same angle).
TEST(Path, TheDemPathIsTheDemsCyclicLoadBitForBit) {
  for (const double amplitude : {1e-8, 0.3, 0.7}) {
    const double p0 = 6e-4, t0 = 8000.0;
    const LoadPath path = cyclic_biaxial_path(p0, amplitude, t0, 3);
    const shakedown::CyclicLoad load{p0, amplitude, t0, 0.0};
    for (int i = 0; i <= 3000; ++i) {
      const double t = 3.0 * t0 * i / 3000.0 + 0.37 * (i % 7);
      ASSERT_EQ(path.q.value(t), load.q(t)) << "amplitude " << amplitude << ", t = " << t;
      ASSERT_EQ(path.p.value(t), load.p(t)) << "amplitude " << amplitude << ", t = " << t;
    }
  }
}

TEST(Recorder, StopTimesAndCycleMeasures) {
  // A hand-driven elastic material: γ = q/G, ε_v = p/K, exact work integrals.
  const auto m = parse_model(kThreeSurfaces, "x");
  const double p0 = 1.0, a = 2.0, t0 = 10.0, g = 175.0, k = 300.0;
  const LoadPath path = cyclic_biaxial_path(p0, a, t0, 2);
  Recorder rec(m, path, 5);  // odd sample count: the half cycle is its own stop
  const auto& stops = rec.stop_times();
  ASSERT_EQ(stops.size(), 1u + 2u * 6u);
  EXPECT_DOUBLE_EQ(stops[3], 5.0);
  EXPECT_DOUBLE_EQ(stops.back(), 20.0);
  for (double t : stops) {
    State s;
    s.t = t;
    s.p = path.p.value(t);
    s.q = path.q.value(t);
    s.gamma = s.q / g;
    s.eps_v = (s.p - p0) / k;
    s.work_dev = s.q * s.q / (2 * g);
    s.work_total = s.work_dev + (s.p * s.p - p0 * p0) / (2 * k);
    s.backstress.assign(3, 0.0);
    rec.observe(s);
  }
  const Response r = rec.finish(RunStatus::complete, "complete", "hand", State{});
  ASSERT_EQ(r.cycles.rows(), 2u);
  EXPECT_EQ(r.history.rows(), 11u);  // t = 0 and 5 samples per cycle
  const double q_max = 0.5 * p0 * a;
  EXPECT_DOUBLE_EQ(r.cycles.values("resilient_strain")[1], q_max / g);
  EXPECT_DOUBLE_EQ(r.cycles.values("resilient_modulus")[1], g);
  EXPECT_NEAR(r.cycles.values("loop_dissipation")[1], 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(r.cycles.values("loading_work")[0], q_max * q_max / (2 * g));
  EXPECT_EQ(r.history.values("sigma1")[3], p0);
  EXPECT_TRUE(r.history.has_column("alpha_3"));
}

// Inputs from fuzz_model: a unit with a newline must be written escaped to be read back, and
// −0 as "-0.0" ("-0" reads back as the integer 0). Every accepted model must write out as
// TOML that reads back to the same model.
TEST(ModelToml, FuzzedModelsRoundTrip) {
  for (const char* name : {"fuzz_model_newline_in_unit.toml", "fuzz_model_negative_zero.toml"}) {
    SCOPED_TRACE(name);
    const ModelParameters model =
        load_model(std::string(SHAKEDOWN_SOURCE_DIR) + "/tests/data/" + name);
    const std::string text = to_toml(model);
    ModelParameters back;
    ASSERT_NO_THROW(back = parse_model(text, "written.toml")) << text;
    EXPECT_EQ(to_toml(back), text);
  }
}

// The model, path and fit readers take the command line's `--set` overrides through the one
// TOML layer: the value lands where the file's would, and a bad one is named with the override.
TEST(Overrides, ModelAndPathFilesTakeThemAndNameThemInMessages) {
  const ModelParameters m =
      parse_model(kThreeSurfaces, "three.toml",
                  {"elasticity.shear_modulus=200", "model.name=renamed", "surfaces.recall=0"});
  EXPECT_EQ(m.elasticity.shear_modulus, 200.0);
  EXPECT_EQ(m.elasticity.bulk_modulus, 300.0);  // the file's, untouched
  EXPECT_EQ(m.name, "renamed");
  EXPECT_EQ(error_of([] { parse_model(kThreeSurfaces, "three.toml", {"model.form=strain"}); }),
            "three.toml, override \"model.form=strain\": model.form = \"strain\" is not allowed: "
            "allowed values are \"stress\", \"stress_ratio\"");
  EXPECT_NE(error_of([] { parse_model(kThreeSurfaces, "three.toml", {"elasticity.G=1"}); })
                .find("three.toml: override \"elasticity.G=1\": unknown key elasticity.G; "
                      "allowed keys of [elasticity]: shear_modulus"),
            std::string::npos);
  const std::string cyclic =
      "[path]\nkind = \"cyclic\"\np0 = 1\namplitude = 0.1\nperiod = 1\ncycles = 2\n";
  EXPECT_EQ(parse_path(cyclic, "c.toml", ".", {"path.cycles=7", "path.amplitude=0.5"}).cycles, 7);
  EXPECT_EQ(parse_path(cyclic, "c.toml", ".", {"path.amplitude=0.5"}).amplitude, 0.5);
  EXPECT_EQ(error_of([&] { parse_path(cyclic, "c.toml", ".", {"path.cycles=0"}); }),
            "c.toml, override \"path.cycles=0\": path.cycles = 0 is out of range: allowed 1 … "
            "100000000");
}

// A cyclic path file's values are checked where they are read: the message names the file,
// the line and the key with its range (path_file_keys()), not only the value.
TEST(Path, ARangeErrorNamesTheFileTheKeyAndTheRange) {
  const auto cyclic = [](const std::string& p0, const std::string& amplitude,
                         const std::string& period) {
    return fmt::format(
        "[path]\nkind = \"cyclic\"\np0 = {}\namplitude = {}\nperiod = {}\n"
        "cycles = 2\n",
        p0, amplitude, period);
  };
  EXPECT_EQ(error_of([&] { parse_path(cyclic("1", "-1", "1"), "p.toml", "."); }),
            "p.toml:4:13: path.amplitude = -1 is out of range: allowed ≥ 0");
  EXPECT_EQ(error_of([&] { parse_path(cyclic("0", "1", "1"), "p.toml", "."); }),
            "p.toml:3:6: path.p0 = 0 is out of range: allowed > 0");
  EXPECT_EQ(error_of([&] { parse_path(cyclic("1", "1", "-2"), "p.toml", "."); }),
            "p.toml:5:10: path.period = -2 is out of range: allowed > 0");
  // The library's own check, of a period too small to halve, is named by the file too.
  EXPECT_EQ(error_of([&] {
              parse_path(cyclic("1", "1", "1e-310"), "p.toml", ".");
            }).rfind("p.toml: cyclic path: period = ", 0),
            0u);
}

// A model run file reads back to what the run returned (tables, status, statistics) and to
// the model and path it ran; another program's file or a DEM run is refused by name.
TEST(ModelRunFile, ReadsBackWhatTheRunReturned) {
  const ModelParameters m = parse_model(kThreeSurfaces, "three.toml");
  LoadPath path = cyclic_biaxial_path(1.0, 5.0, 1.0, 3);
  IntegrationOptions o;
  o.samples_per_cycle = 20;
  o.collapse_strain = 1e-3;  // γ passes it in cycle 1: a collapse by the strain cap
  const Response r = simulate(m, path, o);
  ASSERT_EQ(r.status, RunStatus::collapse);
  ASSERT_TRUE(r.strain_limit);
  const std::string file = (scratch() / "model_run.h5").string();
  write_response(file, m, path, r);
  const ResponseFile back = read_response(file);
  EXPECT_EQ(back.response.status, RunStatus::collapse);
  EXPECT_TRUE(back.response.strain_limit);
  EXPECT_EQ(back.response.message, r.message);
  EXPECT_EQ(back.response.cycles_done, r.cycles_done);
  EXPECT_EQ(back.response.integrator, r.integrator);
  EXPECT_EQ(back.response.steps, r.steps);
  EXPECT_EQ(back.response.events, r.events);
  EXPECT_EQ(back.cycles_requested, 3);
  EXPECT_EQ(back.period, 1.0);
  EXPECT_EQ(back.amplitude, 5.0);
  EXPECT_EQ(back.path_description, path.description);
  EXPECT_EQ(to_toml(parse_model(back.model_toml, "back")), to_toml(m));
  ASSERT_EQ(back.response.history.columns().size(), r.history.columns().size());
  for (std::size_t c = 0; c < r.history.columns().size(); ++c) {
    EXPECT_EQ(back.response.history.columns()[c].name, r.history.columns()[c].name);
    EXPECT_EQ(back.response.history.columns()[c].unit, r.history.columns()[c].unit);
    EXPECT_EQ(back.response.history.columns()[c].values, r.history.columns()[c].values);
  }
  EXPECT_EQ(back.response.cycles.rows(), r.cycles.rows());

  io::H5Writer other((scratch() / "dem_like.h5").string());
  other.write_attributes("/meta", {{"kind", std::string(run_file::kDemKind)}});
  other.commit();
  EXPECT_EQ(error_of([] { (void)read_response((scratch() / "dem_like.h5").string()); }),
            (scratch() / "dem_like.h5").string() +
                " is not a model run file (/meta kind = \"dem cyclic biaxial test\", not "
                "\"nested-surface model run\"); it is a DEM run file: read it as one");
}
