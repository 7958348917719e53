// Run-level behaviour of the DEM: outputs, small and large loads, failure handling, and
// the command-line program's errors. One small sample (60 disks, the paper's physics) is
// prepared once and shared.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "common/version.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/protocols/sweep.hpp"
#include "dem/scene/scene.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using namespace shakedown;
using namespace shakedown::dem;

namespace {

fs::path scratch() {
  static const fs::path dir = shakedown::testing_support::make_scratch_folder("shakedown_dem_run");
  return dir;
}

Scene small_scene() {
  Scene s;
  s.source = "small.toml";
  s.grains.count = 60;
  s.grains.seed = 3;
  s.loading.cycles = 2;
  s.output.samples_per_cycle = 20;
  validate(s);
  return s;
}

const Packing& small_packing() {
  static const Packing packing = prepare_sample(small_scene());
  return packing;
}

RunResult run_from_packing(const Scene& s) {
  System system = system_from_packing(s, small_packing());
  return run_cyclic_test(system, s);
}

std::string shakedown_binary() {
  return std::string(SHAKEDOWN_BINARY_DIR) + "/shakedown";
}

/// Runs a shell command, returns its exit status and (if `output`) stdout+stderr.
int run_command(const std::string& command, std::string* output = nullptr) {
  return shakedown::testing_support::run_command(command, scratch() / "command.log", output);
}

/// Reads a CSV written by io::write_csv ("name [unit]" headers) back into a Table.
Table read_csv_table(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  Table t("csv");
  std::stringstream header(line);
  for (std::string cell; std::getline(header, cell, ',');)
    t.add_column(cell.substr(0, cell.find(" [")), "", "");
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
    t.append_row(row);
  }
  return t;
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

}  // namespace

TEST(DemRun, OutputFileHasMetaTablesAndTheResolvedScene) {
  Scene s = small_scene();
  const RunResult r = run_from_packing(s);
  ASSERT_TRUE(r.complete) << r.status;
  const std::string path = (scratch() / "run.h5").string();
  write_run(path, s, r);
  EXPECT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".partial"));
  io::H5Reader in(path);
  EXPECT_EQ(in.read_string_attribute("/meta", "units"), "reduced");
  EXPECT_EQ(in.read_int_attribute("/meta", "complete"), 1);
  EXPECT_NE(in.read_string_attribute("/meta", "sign_convention").find("compression positive"),
            std::string::npos);
  // The stored scene reads back to the same scene.
  const Scene back = parse_scene(in.read_text("/meta", "scene"), "stored");
  EXPECT_EQ(to_toml(back).substr(to_toml(back).find('\n', 60)),
            to_toml(s).substr(to_toml(s).find('\n', 60)));
  const Table cycles = in.read_table("/cycles");
  EXPECT_EQ(cycles.rows(), 2u);
  const Table history = in.read_table("/history");
  EXPECT_EQ(history.rows(), 1u + 2u * 20u);  // initial sample + 20 per cycle
  EXPECT_EQ(history.column("gamma").unit, "1");
  EXPECT_EQ(history.column("sigma2").unit, "k_n");
  // The applied σ2 peaks at P0 (1 + Δσ) at mid-cycle (sample 10 of 20).
  EXPECT_NEAR(history.values("sigma2")[10], s.loading.p0 * (1.0 + s.loading.amplitude), 1e-15);
}

TEST(DemRun, H5pyReadsTheRunWithoutOurCode) {
  if (std::system("/usr/bin/python3 -c 'import h5py' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3-h5py not installed";
  Scene s = small_scene();
  s.loading.cycles = 1;
  s.output.snapshot_every_cycles = 1;
  const RunResult r = run_from_packing(s);
  const std::string path = (scratch() / "h5py.h5").string();
  write_run(path, s, r);
  const fs::path script = scratch() / "read.py";
  write_file(script,
             "import h5py, sys\n"
             "f = h5py.File(sys.argv[1], 'r')\n"
             "m = f['/meta']\n"
             "assert m.attrs['units'] == 'reduced', m.attrs['units']\n"
             "assert isinstance(m.attrs['status'], str)\n"
             "assert 'grains' in f['/meta/scene'].asstr()[()]\n"
             "g = f['/cycles/gamma']\n"
             "assert g.attrs['unit'] == '1' and g.shape == (1,)\n"
             "assert f['/history/t'][0] == 0.0\n"
             "s = f['/snapshots/cycle_000001']\n"
             "assert s['x'].shape == (60,) and s['contact_i'].shape == s['contact_fx'].shape\n"
             "assert sorted(s['id'][:]) == list(range(60))\n"
             "print('ok')\n");
  std::string out;
  EXPECT_EQ(run_command("/usr/bin/python3 " + script.string() + " " + path, &out), 0) << out;
}

TEST(DemRun, TinyAmplitudeResponseIsLinearAboveRoundOff) {
  // The response to Δσ is the difference from an unloaded run from the same state (the
  // background creep of the sample is then subtracted exactly). For a linear response the
  // peak difference doubles with Δσ; a 1e-8 load moves the walls by ~1e-10 λ, so if
  // round-off (1e-16 relative on positions ~10 λ, i.e. ~1e-15 λ) swamped the signal the
  // ratio would be off by far more than the 1e-3 allowed here.
  Scene s = small_scene();
  s.loading.cycles = 1;
  auto peak_response = [&](double amplitude) {
    Scene a = s;
    a.loading.amplitude = amplitude;
    Scene zero = s;
    zero.loading.amplitude = 0.0;
    const auto loaded = run_from_packing(a).history.values("gamma");
    const auto unloaded = run_from_packing(zero).history.values("gamma");
    return loaded[10] - unloaded[10];  // mid-cycle, σ2 at its peak
  };
  const double r1 = peak_response(1e-8), r2 = peak_response(2e-8), r100 = peak_response(1e-6);
  ASSERT_GT(r1, 0.0);
  EXPECT_NEAR(r2 / r1, 2.0, 2e-3);
  EXPECT_NEAR(r100 / r1, 100.0, 0.5);  // still linear at 1e-6 (no new sliding)
}

TEST(DemRun, LargeLoadIsReportedAsIncrementalCollapse) {
  // σ2 = 11 P0 far exceeds what μ = 0.1 disks can carry at σ1 = P0: the sample flows.
  Scene s = small_scene();
  s.loading.amplitude = 10.0;
  s.loading.cycles = 20;
  s.loading.collapse_strain = 0.05;
  const RunResult r = run_from_packing(s);
  EXPECT_TRUE(r.collapsed) << r.status;
  EXPECT_FALSE(r.complete);
  EXPECT_NE(r.status.find("incremental collapse"), std::string::npos) << r.status;
  // The cap is checked at every step (checked at a cycle's end only, a flowing sample
  // would go far past it): the run stops within one step of it.
  // One step moves γ by at most its largest rate in the history times dt; 10 % of the cap
  // is far more than that (the sample flows over thousands of steps).
  const auto& gamma = r.history.values("gamma");
  const auto& eps_v = r.history.values("eps_v");
  const double reached = std::max(std::abs(gamma.back()), std::abs(eps_v.back()));
  EXPECT_GT(reached, 0.05);
  EXPECT_LT(reached, 0.055);
  // The unclosed cycle has no row; the closed ones stayed under the cap.
  EXPECT_EQ(r.cycles.rows(), static_cast<std::size_t>(r.cycles_done));
  for (double g : r.cycles.values("gamma")) EXPECT_LE(std::abs(g), 0.05);
}

TEST(DemRun, NumericalFailureStopsTheRunAndKeepsWhatWasMeasured) {
  Scene s = small_scene();
  System system = system_from_packing(s, small_packing());
  system.particles().vx[7] = std::nan("");
  const RunResult r = run_cyclic_test(system, s);
  EXPECT_FALSE(r.complete);
  EXPECT_NE(r.status.find("numerical failure"), std::string::npos);
  EXPECT_NE(r.status.find("not finite"), std::string::npos) << r.status;
  EXPECT_NE(r.status.find("smaller"), std::string::npos) << "a remedy is suggested";
  EXPECT_EQ(r.history.rows(), 1u);  // the initial sample survives
  const std::string path = (scratch() / "failed.h5").string();
  write_run(path, s, r);
  io::H5Reader in(path);
  EXPECT_EQ(in.read_int_attribute("/meta", "complete"), 0);
}

TEST(DemRun, CentreInsideAnotherDiskIsDetected) {
  Scene s = small_scene();
  System system = system_from_packing(s, small_packing());
  Particles& p = system.particles();
  // Put disk 1 almost onto disk 0 (they are neighbours in cell order).
  p.x[1] = p.x[0] + 0.1 * p.radius[0];
  p.y[1] = p.y[0];
  try {
    system.advance(1);
    FAIL() << "no failure detected";
  } catch (const NumericalFailure& e) {
    EXPECT_NE(std::string(e.what()).find("entered disk"), std::string::npos) << e.what();
    EXPECT_GT(e.time(), 0.0);
  }
}

TEST(DemRun, InterruptWritesAnIncompleteResult) {
  Scene s = small_scene();
  System system = system_from_packing(s, small_packing());
  std::atomic<bool> stop{true};
  RunOptions options;
  options.interrupt = &stop;
  const RunResult r = run_cyclic_test(system, s, options);
  EXPECT_FALSE(r.complete);
  EXPECT_NE(r.status.find("interrupted"), std::string::npos);
  EXPECT_EQ(r.history.rows(), 2u);  // initial + the sample at which it stopped
}

TEST(DemRun, StifferContactsRunStablyWithTheDerivedStep) {
  // k_n × 1000 at the same P0, period and damping (SI units, since reduced units fix
  // k_n = 1; k_t/k_n stays 0.33): overlaps ~100× smaller, contact periods √1000× shorter.
  // The derived step follows, preparation and a load cycle run without a blow-up, and the
  // sample is stiffer in proportion.
  Scene soft = small_scene();
  soft.grains.count = 40;
  soft.loading.cycles = 1;
  soft.loading.amplitude = 0.05;
  Scene stiff = soft;
  stiff.source = "stiff.toml";
  stiff.units = UnitSystem::si;
  stiff.contact.k_n = 1000.0;
  stiff.contact.k_t = 330.0;
  validate(stiff);
  double side = 0.0;
  const Particles disks = generate_disks(soft, &side);
  const TimeStepInfo dt_soft = derive_time_step(soft, disks),
                     dt_stiff = derive_time_step(stiff, disks);
  EXPECT_NEAR(dt_soft.shortest_period / dt_stiff.shortest_period, std::sqrt(1000.0), 1e-9);
  const Packing packing = prepare_sample(stiff);
  EXPECT_NEAR(packing.report.stress_xx / stiff.loading.p0, 1.0, stiff.preparation.stress_tolerance);
  System system = system_from_packing(stiff, packing);
  const RunResult r = run_cyclic_test(system, stiff);
  ASSERT_TRUE(r.complete) << r.status;
  // Overlap-area law: A ∝ δ^{3/2}, so a contact's stiffness at a given force scales like
  // k_n^{2/3} and, for the same contact network, resilient strains would be 1000^{2/3} = 100×
  // smaller. The two samples are prepared separately and the stiff one, with ~100× smaller
  // overlaps, is closer to jamming (fewer contacts), which lowers the ratio (measured 31–35
  // here); a linear contact law would give 1000. Asserted within a decade: 10 … 300.
  Scene soft_run = soft;
  System soft_system = system_from_packing(soft_run, prepare_sample(soft_run));
  const RunResult rs = run_cyclic_test(soft_system, soft_run);
  const double ratio =
      rs.cycles.values("resilient_strain")[0] / r.cycles.values("resilient_strain")[0];
  EXPECT_GT(ratio, 10.0);
  EXPECT_LT(ratio, 300.0);
}

TEST(DemRun, SameSceneAndSeedGiveBitIdenticalTables) {
  Scene s = small_scene();
  const RunResult a = run_from_packing(s), b = run_from_packing(s);
  for (const Table* t : {&a.history, &a.cycles}) {
    const Table& u = (t == &a.history) ? b.history : b.cycles;
    ASSERT_EQ(t->columns().size(), u.columns().size());
    for (std::size_t c = 0; c < t->columns().size(); ++c) {
      const auto& x = t->columns()[c].values;
      const auto& y = u.columns()[c].values;
      ASSERT_EQ(x.size(), y.size());
      EXPECT_EQ(std::memcmp(x.data(), y.data(), x.size() * sizeof(double)), 0)
          << t->columns()[c].name;
    }
  }
  // And preparing the sample twice gives the same packing bit for bit.
  const Packing again = prepare_sample(small_scene());
  EXPECT_EQ(again.particles.x, small_packing().particles.x);
  EXPECT_EQ(again.spring_xi, small_packing().spring_xi);
}

TEST(DemRun, SweepRunsEveryAmplitudeFromOneSample) {
  Scene s = small_scene();
  s.loading.cycles = 1;
  const auto runs =
      run_sweep(s, small_packing(), {0.01, 0.1}, (scratch() / "sweep").string(), 2, true);
  ASSERT_EQ(runs.size(), 2u);
  for (const auto& r : runs) {
    EXPECT_TRUE(r.result.complete);
    EXPECT_TRUE(fs::exists(r.output));
  }
  // Each run equals a single run from the same packing.
  Scene single = s;
  single.loading.amplitude = 0.1;
  EXPECT_EQ(runs[1].result.cycles.values("gamma"), run_from_packing(single).cycles.values("gamma"));
  EXPECT_THROW(run_sweep(s, small_packing(), {0.1, 0.1000000001},
                         (scratch() / "sweep_dup").string(), 2, false),
               Error);
  const Table summary = sweep_summary(runs);
  EXPECT_EQ(summary.rows(), 2u);
  EXPECT_GT(summary.values("gamma_final")[1], summary.values("gamma_final")[0]);
}

// A sweep interrupted before its runs start writes nothing for them: no summary row with
// a zero amplitude, and each unstarted run keeps its own amplitude.
TEST(DemRun, InterruptedSweepLeavesUnstartedRunsOutOfTheSummary) {
  Scene s = small_scene();
  s.loading.cycles = 1;
  const std::atomic<bool> stop{true};
  const auto runs = run_sweep(s, small_packing(), {0.01, 0.1},
                              (scratch() / "sweep_stopped").string(), 1, false, {}, &stop);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[1].amplitude, 0.1);
  EXPECT_TRUE(runs[0].output.empty());
  EXPECT_EQ(sweep_summary(runs).rows(), 0u);
}

// A packing file with a disk that is not a disk in the box is bad input, named by file,
// dataset and row (a negative radius must not "complete" a run).
TEST(DemRun, DamagedPackingFilesAreRejectedWithTheRow) {
  const Scene s = small_scene();
  auto rejected = [&](const std::string& name, auto&& damage) {
    Packing bad = small_packing();
    damage(bad);
    const std::string path = (scratch() / name).string();
    save_packing(path, bad, s);
    try {
      (void)load_packing(path, s);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  std::string e = rejected("neg_radius.h5", [](Packing& p) { p.particles.radius[7] = -0.5; });
  EXPECT_NE(e.find("/packing/radius row 7"), std::string::npos) << e;
  e = rejected("nan_x.h5", [](Packing& p) { p.particles.x[3] = NAN; });
  EXPECT_NE(e.find("/packing/x row 3 is not finite"), std::string::npos) << e;
  e = rejected("outside.h5", [](Packing& p) { p.particles.y[5] = 2.0 * p.height; });
  EXPECT_NE(e.find("row 5"), std::string::npos) << e;
  EXPECT_NE(e.find("outside the wall box"), std::string::npos) << e;
}

TEST(DemRun, PackingFileRoundTripGivesTheSameRun) {
  Scene s = small_scene();
  s.loading.cycles = 1;
  const std::string path = (scratch() / "packing.h5").string();
  save_packing(path, small_packing(), s);
  Scene from_file = s;
  from_file.preparation.from_file = path;
  const Packing loaded = make_sample(from_file);
  System a = system_from_packing(s, small_packing()), b = system_from_packing(from_file, loaded);
  EXPECT_EQ(run_cyclic_test(a, s).cycles.values("gamma"),
            run_cyclic_test(b, from_file).cycles.values("gamma"));
  Scene other_p0 = from_file;
  other_p0.loading.p0 = 2 * s.loading.p0;
  EXPECT_THROW(
      {
        try {
          load_packing(path, other_p0);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("loading.p0"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
  Scene wrong = from_file;
  wrong.grains.count = 61;
  EXPECT_THROW(
      {
        try {
          load_packing(path, wrong);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("grains.count"), std::string::npos);
          throw;
        }
      },
      Error);
}

TEST(DemCli, BadSceneGivesOneLineNamingTheKeyAndExitsNonZero) {
  const fs::path scene = scratch() / "bad.toml";
  write_file(scene, "[contact]\nfriction = -0.5\n");
  std::string out;
  EXPECT_EQ(run_command(shakedown_binary() + " dem run " + scene.string(), &out), 2);
  EXPECT_NE(out.find("contact.friction"), std::string::npos) << out;
  EXPECT_NE(out.find("allowed"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;

  write_file(scene, "[contact]\nfricton = 0.5\n");
  EXPECT_EQ(run_command(shakedown_binary() + " dem check " + scene.string(), &out), 2);
  EXPECT_NE(out.find("fricton"), std::string::npos) << out;

  write_file(scene, "units = \"reduced\"\n");
  EXPECT_EQ(run_command(shakedown_binary() + " dem check " + scene.string() +
                            " --set integration.time_step_factor=0.5",
                        &out),
            2);
  EXPECT_NE(out.find("integration.time_step_factor"), std::string::npos) << out;
}

// Errors the argument parser catches are bad input like any other: exit 2, with the
// parser's message (not CLI11's own codes, 105, 106, 109); help and version exit 0.
TEST(DemCli, ArgumentErrorsExitTwoHelpAndVersionZero) {
  std::string out;
  EXPECT_EQ(run_command(shakedown_binary(), &out), 2) << out;               // no subcommand
  EXPECT_EQ(run_command(shakedown_binary() + " dem run", &out), 2) << out;  // no scene
  EXPECT_EQ(run_command(shakedown_binary() + " dem run " + scratch().string(), &out), 2)
      << out;  // a folder, not a scene file
  EXPECT_EQ(run_command(shakedown_binary() + " dem check x.toml --no-such-option", &out), 2) << out;
  EXPECT_EQ(run_command(shakedown_binary() + " --help", &out), 0) << out;
  EXPECT_EQ(run_command(shakedown_binary() + " --version", &out), 0) << out;
  EXPECT_NE(out.find(std::string("shakedown ") + shakedown::kVersion + " ("), std::string::npos)
      << out;
  // A range is printed compactly (1e-06, not CLI11's 0.000001).
  EXPECT_EQ(run_command(shakedown_binary() + " dem converge " + std::string(SHAKEDOWN_SOURCE_DIR) +
                            "/examples/quick_biaxial.toml --amplitude 1 --tolerance 2",
                        &out),
            2)
      << out;
  EXPECT_NE(out.find("--tolerance: 2 is not a number in 1e-06 … 0.999"), std::string::npos) << out;
}

// An output that is an input is refused before any work and the input is left intact
// (`dem run x.toml -o x.toml` must not replace the scene).
TEST(DemCli, OutputOverAnInputIsRefused) {
  const fs::path scene = scratch() / "self.toml";
  const std::string text =
      "[grains]\ncount = 30\n[loading]\ncycles = 1\n[output]\nsamples_per_cycle = 10\n";
  write_file(scene, text);
  std::string log;
  const std::string spelt_otherwise = (scratch() / "." / "self.toml").string();
  EXPECT_EQ(
      run_command(shakedown_binary() + " dem run " + scene.string() + " -q -o " + spelt_otherwise,
                  &log),
      2)
      << log;
  EXPECT_NE(log.find("would destroy the input"), std::string::npos) << log;
  std::stringstream back;
  back << std::ifstream(scene).rdbuf();
  EXPECT_EQ(back.str(), text);
  // The packing a scene loads is an input too.
  const fs::path packing = scratch() / "self_packing.h5";
  ASSERT_EQ(run_command(shakedown_binary() + " dem prepare " + scene.string() + " -q -o " +
                            packing.string(),
                        &log),
            0)
      << log;
  const auto size = fs::file_size(packing);
  EXPECT_EQ(run_command(shakedown_binary() + " dem run " + scene.string() +
                            " --set preparation.from_file=" + packing.string() + " -q -o " +
                            packing.string(),
                        &log),
            2)
      << log;
  EXPECT_NE(log.find("would destroy the input"), std::string::npos) << log;
  EXPECT_EQ(fs::file_size(packing), size);
}

TEST(DemCli, RunWritesOutputAndCsvAndNoPartialFile) {
  const fs::path scene = scratch() / "cli.toml";
  write_file(scene,
             "[grains]\ncount = 30\n[loading]\ncycles = 1\n[output]\nsamples_per_cycle = 10\n");
  const fs::path out = scratch() / "cli_run.h5";
  std::string log;
  ASSERT_EQ(run_command(shakedown_binary() + " dem run " + scene.string() + " -o " + out.string() +
                            " --csv",
                        &log),
            0)
      << log;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  EXPECT_TRUE(fs::exists(scratch() / "cli_run_cycles.csv"));
  EXPECT_NE(log.find("dt = "), std::string::npos) << "the time step is printed";
  std::ifstream csv(scratch() / "cli_run_history.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.substr(0, 15), "t [t_s],sigma1 ");
}

// A write that fails (here a file size limit, as a full disk would) is an error with a
// message and a non-zero status, the .partial is removed and an earlier result under the
// final name is intact (no crash in H5Writer's destructor, no corrupt .partial left).
TEST(DemCli, FailedWriteIsAnErrorAndKeepsTheEarlierResult) {
  const fs::path scene = scratch() / "full_disk.toml";
  write_file(scene,
             "[grains]\ncount = 30\n[loading]\ncycles = 1\n[output]\nsamples_per_cycle = 10\n");
  const fs::path out = scratch() / "full_disk.h5";
  write_file(out, "an earlier result");
  std::string log;
  EXPECT_EQ(run_command("bash -c 'ulimit -f 2; exec " + shakedown_binary() + " dem run " +
                            scene.string() + " -q -o " + out.string() + "'",
                        &log),
            2)
      << log;
  EXPECT_NE(log.find("File too large"), std::string::npos) << log;
  EXPECT_EQ(log.find("H5Dclose"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  std::stringstream back;
  back << std::ifstream(out).rdbuf();
  EXPECT_EQ(back.str(), "an earlier result");
  // The CSV tables too.
  EXPECT_EQ(run_command("bash -c 'ulimit -f 0; exec " + shakedown_binary() + " dem run " +
                            scene.string() + " -q --csv -o " + out.string() + "'",
                        &log),
            2)
      << log;
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  EXPECT_FALSE(fs::exists(scratch() / "full_disk_history.csv.partial"));
}

/// Every file of a folder, by name, with its contents.
std::map<std::string, std::string> folder_contents(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::stringstream text;
    text << std::ifstream(entry.path(), std::ios::binary).rdbuf();
    files[entry.path().filename().string()] = text.str();
  }
  return files;
}

// A report that fails half-way (a file size limit) leaves the earlier report of that folder
// exactly as it was and no staging folder (not report.md, report.html and the SVGs
// truncated under their names).
TEST(DemCli, FailedReportKeepsTheEarlierReport) {
  const fs::path scene = scratch() / "report.toml";
  write_file(scene,
             "[grains]\ncount = 30\n[loading]\ncycles = 2\n[output]\nsamples_per_cycle = 10\n");
  const fs::path run = scratch() / "report_run.h5";
  const fs::path report = scratch() / "report_cmp";
  const std::string model = std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/model_10_surfaces.toml";
  std::string log;
  ASSERT_EQ(run_command(
                shakedown_binary() + " dem run " + scene.string() + " -q -o " + run.string(), &log),
            0)
      << log;
  const std::string compare =
      shakedown_binary() + " compare " + run.string() + " " + model + " -q -o " + report.string();
  ASSERT_EQ(run_command(compare, &log), 0) << log;
  const auto earlier = folder_contents(report);
  ASSERT_TRUE(earlier.count("report.html") == 1 && earlier.count("report.md") == 1);
  EXPECT_FALSE(fs::exists(report.string() + ".partial"));
  EXPECT_EQ(run_command("bash -c 'ulimit -f 1; exec " + compare + "'", &log), 2) << log;
  EXPECT_NE(log.find("File too large"), std::string::npos) << log;
  EXPECT_EQ(folder_contents(report), earlier);
  EXPECT_FALSE(fs::exists(report.string() + ".partial"));
  // A second report replaces the first as a whole.
  fs::remove(report / "report.md");
  ASSERT_EQ(run_command(compare, &log), 0) << log;
  EXPECT_TRUE(fs::exists(report / "report.md"));
  // -o naming a file is refused before any work and the file is left alone.
  write_file(scratch() / "report_file", "x");
  EXPECT_EQ(run_command(shakedown_binary() + " compare " + run.string() + " " + model + " -q -o " +
                            (scratch() / "report_file").string(),
                        &log),
            2)
      << log;
  EXPECT_FALSE(fs::exists(scratch() / "report_file.partial"));
}

// A second program writing an output that a run is writing is refused at once with a
// clear message, exit 2, and touches neither the output nor a .partial (two writers of one
// .partial would both exit 0 with one result lost). The test holds the lock the way a
// running `shakedown` does.
TEST(DemCli, ConcurrentWriterOfAnOutputIsRefused) {
  const fs::path scene = scratch() / "locked.toml";
  write_file(scene,
             "[grains]\ncount = 30\n[loading]\ncycles = 1\n[output]\nsamples_per_cycle = 10\n");
  const fs::path out = scratch() / "locked.h5";
  const fs::path folder = scratch() / "locked_sweep";
  std::string log;
  {
    const io::OutputLock running(out.string());
    const io::OutputLock sweeping(folder.string());
    EXPECT_EQ(
        run_command(shakedown_binary() + " dem run " + scene.string() + " -q -o " + out.string(),
                    &log),
        2)
        << log;
    EXPECT_NE(log.find("locked.h5 is being written by another shakedown"), std::string::npos)
        << log;
    EXPECT_NE(log.find("give another -o"), std::string::npos) << log;
    EXPECT_EQ(log.find("preparing"), std::string::npos) << "refused before any work: " << log;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(out.string() + ".partial"));
    EXPECT_EQ(run_command(shakedown_binary() + " dem sweep " + scene.string() +
                              " --amplitudes 0.1 -q -o " + folder.string(),
                          &log),
              2)
        << log;
    EXPECT_NE(log.find("being written by another shakedown"), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(folder));
  }
  // Two real runs at once on one output: one writes it, the other is refused; never both
  // exit 0 with one result lost.
  const std::string slow = shakedown_binary() + " dem run " + scene.string() +
                           " --set loading.cycles=20 -q -o " + out.string();
  const int both = run_command("(" + slow + " & " + slow + " & wait %1; a=$?; wait %2; b=$?; " +
                                   "echo status $a $b; [ $((a + b)) -eq 2 ])",
                               &log);
  EXPECT_EQ(both, 0) << log;
  EXPECT_NE(log.find("being written by another shakedown"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  EXPECT_FALSE(fs::exists(out.string() + ".lock"));
}

// Messages that say what is wrong (DEM side): a packing with a NaN coordinate is bad input
// (exit 2, no output); a damping the step cannot carry is refused before the preparation
// (where it would blow up, and "more damping" would be the wrong advice); a preparation
// timeout prints its energies readably (not "0.000000, wanted below 0.000000"); -o into a
// missing folder or onto a folder is refused before the run and leaves no .partial (not
// found after the whole run).
TEST(DemCli, MiscMessagesSayWhatIsWrong) {
  const fs::path scene = scratch() / "misc.toml";
  write_file(scene,
             "[grains]\ncount = 30\n[loading]\ncycles = 1\n[output]\nsamples_per_cycle = 10\n");
  std::string log;
  const fs::path packing = scratch() / "misc_packing.h5";
  ASSERT_EQ(run_command(shakedown_binary() + " dem prepare " + scene.string() + " -q -o " +
                            packing.string(),
                        &log),
            0)
      << log;
  Scene s = read_scene(scene.string());
  Packing damaged = load_packing(packing.string(), s);
  damaged.particles.x[4] = NAN;
  save_packing(packing.string(), damaged, s);
  const fs::path out = scratch() / "misc_run.h5";
  EXPECT_EQ(
      run_command(shakedown_binary() + " dem run " + scene.string() +
                      " --set preparation.from_file=" + packing.string() + " -q -o " + out.string(),
                  &log),
      2)
      << log;
  EXPECT_NE(log.find("/packing/x row 4 is not finite"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));

  EXPECT_EQ(run_command(shakedown_binary() + " dem run " + scene.string() +
                            " --set contact.damping_rate=0.3 -q -o " + out.string(),
                        &log),
            2)
      << log;
  EXPECT_NE(log.find("contact.damping_rate (or walls.damping_rate) = 0.3"), std::string::npos)
      << log;
  EXPECT_NE(log.find("above the stable 0.1"), std::string::npos) << log;
  EXPECT_EQ(log.find("blow-up"), std::string::npos) << "refused before the preparation: " << log;
  EXPECT_FALSE(fs::exists(out));

  EXPECT_EQ(run_command(shakedown_binary() + " dem run " + scene.string() +
                            " --set preparation.max_time=100 -q -o " + out.string(),
                        &log),
            2)
      << log;
  EXPECT_EQ(log.find("0.000000"), std::string::npos) << log;
  EXPECT_NE(log.find("wanted below 6e-12"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));

  EXPECT_EQ(run_command(shakedown_binary() + " dem run " + scene.string() + " -q -o " +
                            (scratch() / "no" / "such" / "run.h5").string(),
                        &log),
            2)
      << log;
  EXPECT_NE(log.find("does not exist; create it first"), std::string::npos) << log;
  EXPECT_EQ(log.find("preparing"), std::string::npos) << "refused before any work: " << log;
  const fs::path folder = scratch() / "misc_folder";
  fs::create_directories(folder);
  EXPECT_EQ(
      run_command(shakedown_binary() + " dem run " + scene.string() + " -q -o " + folder.string(),
                  &log),
      2)
      << log;
  EXPECT_NE(log.find("is a folder; give a file name"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(folder.string() + ".partial"));
  if (::geteuid() != 0) {  // root writes into read-only folders
    const fs::path locked = scratch() / "misc_read_only";
    fs::create_directories(locked);
    fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
    EXPECT_EQ(run_command(shakedown_binary() + " dem run " + scene.string() + " -q -o " +
                              (locked / "run.h5").string(),
                          &log),
              2)
        << log;
    EXPECT_NE(log.find("is not writable"), std::string::npos) << log;
    fs::permissions(locked, fs::perms::owner_all);
  }
}

// An ensemble: one sample per seed (different samples, so different strains), every
// amplitude on each, the ensemble table with two samples per amplitude and a spread; and
// bad seed lists are input errors (exit 2) that write nothing.
TEST(DemCli, SweepWithSeedsWritesOneSamplePerSeedAndTheEnsemble) {
  const fs::path scene = scratch() / "seeds.toml";
  write_file(scene,
             "[grains]\ncount = 30\n[loading]\ncycles = 2\n[output]\nsamples_per_cycle = 10\n");
  const fs::path out = scratch() / "seeds_sweep";
  std::string log;
  ASSERT_EQ(run_command(shakedown_binary() + " dem sweep " + scene.string() +
                            " --amplitudes 0.05,0.1 --seeds 4-5 -q -o " + out.string(),
                        &log),
            0)
      << log;
  for (const char* seed : {"seed_4", "seed_5"}) {
    EXPECT_TRUE(fs::exists(out / seed / "packing.h5")) << seed;
    EXPECT_TRUE(fs::exists(out / seed / "dem_amp_0.1.h5")) << seed;
  }
  const Table summary = read_csv_table(out / "sweep_summary.csv");
  ASSERT_EQ(summary.rows(), 4u);
  EXPECT_EQ(summary.values("seed"), (std::vector<double>{4, 4, 5, 5}));
  EXPECT_NE(summary.values("gamma_final")[1], summary.values("gamma_final")[3]);
  const Table ensemble = read_csv_table(out / "sweep_ensemble.csv");
  ASSERT_EQ(ensemble.rows(), 2u);
  EXPECT_EQ(ensemble.values("samples"), (std::vector<double>{2, 2}));
  const double mean = ensemble.values("gamma_final_mean")[1];
  EXPECT_NEAR(mean, 0.5 * (summary.values("gamma_final")[1] + summary.values("gamma_final")[3]),
              1e-15);
  EXPECT_GT(ensemble.values("gamma_final_std")[1], 0.0);
  double regimes = 0;
  for (const char* r :
       {"viscous_shakedown", "plastic_shakedown", "ratcheting", "incremental_collapse"})
    regimes += ensemble.values(r)[1];
  EXPECT_EQ(regimes, 2.0);
  // The onsets over all four runs: one row per onset, each fitted to the 4 runs.
  std::ifstream limits(out / "sweep_limits.csv");
  std::vector<std::string> rows;
  for (std::string line; std::getline(limits, line);) rows.push_back(line);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].rfind("onset [-],bracket_low [1],bracket_high [1],", 0), 0u) << rows[0];
  const char* onsets[] = {"plastic shakedown,", "ratcheting,", "incremental collapse,"};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(rows[k + 1].rfind(onsets[k], 0), 0u) << rows[k + 1];
    std::vector<std::string> fields;
    std::stringstream split(rows[k + 1]);
    for (std::string f; std::getline(split, f, ',');) fields.push_back(f);
    ASSERT_EQ(fields.size(), 19u) << rows[k + 1];
    EXPECT_EQ(fields[7], "4") << rows[k + 1];  // runs
    EXPECT_EQ(fields[9], "2") << rows[k + 1];  // samples: the runs carry their seeds
  }
  for (const char* bad :
       {"5-4", "x", "1,1", "-3", "+2", "99999999999999999999", "9223372036854775808", "1-20000"}) {
    const fs::path none = scratch() / "seeds_bad";
    EXPECT_EQ(run_command(shakedown_binary() + " dem sweep " + scene.string() +
                              " --amplitudes 0.1 --seeds " + bad + " -q -o " + none.string(),
                          &log),
              2)
        << bad << ": " << log;
    EXPECT_NE(log.find("--seeds"), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(none)) << bad;
  }
}

// A calibration that fails after it started writing keeps FOLDER.partial and says so (the
// error itself names only the cause): here the preparation times out. `demo`, the alias,
// does the same.
TEST(DemRunCli, FailedDemoNamesTheFolderItKeeps) {
  const fs::path scene = scratch() / "demo_fail_scene.toml";
  write_file(scene, "[grains]\ncount = 20\n[preparation]\nmax_time = 1\n");
  std::ifstream in(std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/demo.toml");
  std::stringstream settings;
  // The copy names the scene and the reference table by where they are.
  const std::string examples = std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/";
  for (std::string line; std::getline(in, line);)
    settings << (line.starts_with("scene = ") ? "scene = \"" + scene.string() + "\""
                 : line.starts_with("reference_limits = ")
                     ? "reference_limits = \"" + examples + "study_limits.csv\""
                     : line)
             << '\n';
  const fs::path settings_file = scratch() / "demo_fail.toml";
  write_file(settings_file, settings.str());
  for (const std::string command : {"calibrate", "demo"}) {
    const fs::path dir = scratch() / ("demo_fail_" + command);
    std::string log;
    EXPECT_EQ(run_command(shakedown_binary() + " " + command + " -q --settings " +
                              settings_file.string() + " -o " + dir.string(),
                          &log),
              2)
        << command << ": " << log;
    EXPECT_NE(log.find("preparation.max_time"), std::string::npos) << log;
    EXPECT_NE(log.find("kept in " + dir.string() + ".partial"), std::string::npos) << log;
    EXPECT_TRUE(fs::is_directory(dir.string() + ".partial")) << command;
    EXPECT_FALSE(fs::exists(dir)) << command;
  }
}

// Derived sizes that overflow, each key within its own range: loading.period = 1e20 printed
// a negative number of steps per cycle with exit 0 (llround overflowed), and a cycle of
// 1e10 steps ended in bad_alloc (its per-step diagnostics). Refused up front, with the key
// and the range it has here.
TEST(DemDerivedSizes, StepCountsAndTableSizesPastTheLimitsNameTheirKeys) {
  Scene s = small_scene();
  double side = 0.0;
  const Particles disks = generate_disks(s, &side);
  const TimeStepInfo normal = derive_time_step(s, disks);
  EXPECT_LT(s.loading.period / normal.dt, kMaxStepsPerPeriod);
  s.loading.period = 1e20;
  std::string message = testing_support::error_of([&] { (void)derive_time_step(s, disks); });
  EXPECT_NE(message.find("loading.period = 1e+20 needs"), std::string::npos) << message;
  EXPECT_NE(message.find("loading.period must be at most"), std::string::npos) << message;
  EXPECT_NE(testing_support::error_of([&] { (void)preparation_time_step(s, disks); }), "");
  s = small_scene();
  s.integration.time_step_factor = 1e-9;
  message = testing_support::error_of([&] { (void)preparation_time_step(s, disks); });
  EXPECT_NE(message.find("preparation.field_period"), std::string::npos) << message;
  EXPECT_NE(message.find("integration.time_step_factor at least"), std::string::npos) << message;
  s = small_scene();
  s.loading.cycles = 10'000'000;
  message = testing_support::error_of([&] { validate(s); });
  EXPECT_NE(message.find("output.samples_per_cycle = 20 × loading.cycles = 10000000"),
            std::string::npos)
      << message;
  s = small_scene();
  s.output.snapshot_every_cycles = 1;
  s.grains.count = 10'000'000;
  s.loading.cycles = 100;
  message = testing_support::error_of([&] { validate(s); });
  EXPECT_NE(message.find("output.snapshot_every_cycles"), std::string::npos) << message;
}

// The preparation checked interrupts only at its checks, which come by simulated time
// (every 1 % of the field period): with a small time step, Ctrl-C waited for millions of
// steps. Its progress, through which the program stops it, now also comes by wall clock.
TEST(DemCli, CtrlCStopsAPreparationBetweenItsChecks) {
  const fs::path dir = scratch() / "slow_preparation";
  fs::create_directories(dir);
  // 400 disks at 5e-6 of the contact period: 4e5 steps between checks.
  std::ofstream(dir / "scene.toml")
      << "[grains]\ncount = 400\n[integration]\ntime_step_factor = 5e-6\n";
  const pid_t pid = testing_support::spawn_command(shakedown_binary() + " dem prepare " +
                                                       (dir / "scene.toml").string() + " -q -o " +
                                                       (dir / "packing.h5").string(),
                                                   dir / "log");
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const auto sent = std::chrono::steady_clock::now();
  ::kill(pid, SIGINT);
  EXPECT_EQ(testing_support::wait_for(pid), 130);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count();
  EXPECT_LT(waited, 1.5);
  EXPECT_FALSE(fs::exists(dir / "packing.h5"));
}
