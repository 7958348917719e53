// `shakedown model …` as a user runs it: outputs, paths from files, limits, bad input and
// exit codes. The numbers asserted are the closed forms of docs/physics.md §3.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>
#include <vector>

#include "common/hdf5_io.hpp"
#include "plasticity/model.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using namespace shakedown;

namespace {

fs::path scratch() {
  static const fs::path dir =
      shakedown::testing_support::make_scratch_folder("shakedown_model_cli");
  return dir;
}

const std::string kBinary = std::string(SHAKEDOWN_BINARY_DIR) + "/shakedown";
const std::string kExamples = std::string(SHAKEDOWN_SOURCE_DIR) + "/examples";

int run(const std::string& args, std::string* output = nullptr) {
  const fs::path log = scratch() / "command.log";
  const int status = std::system((kBinary + " " + args + " > " + log.string() + " 2>&1").c_str());
  if (output) {
    std::stringstream ss;
    ss << std::ifstream(log).rdbuf();
    *output = ss.str();
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Mróz, 2 surfaces, stress form: R_1 = 1e-5, R_2 = 2e-4 (failure) at P0 = 6e-4 gives the
// elastic limit 2R_1/P0 = 1/30, elastic shakedown up to 4R_1/P0 = 1/15 and collapse at
// 2R_2/P0 = 2/3 (q_max = P0 Δσ / 2).
const char* kMroz = R"([model]
name = "two surfaces"
[elasticity]
shear_modulus = 0.05
[surfaces]
radius = [1e-5, 2e-4]
modulus = [0.01, 0.0]
)";

}  // namespace

TEST(ModelCli, RunWritesTablesWithTheModelAndUnits) {
  const fs::path out = scratch() / "iwan.h5";
  std::string log;
  ASSERT_EQ(run("model run " + kExamples + "/iwan_3_surfaces.toml --path " + kExamples +
                    "/strain_cycles.toml -o " + out.string() + " --csv -q",
                &log),
            0)
      << log;
  io::H5Reader in(out.string());
  EXPECT_EQ(in.read_int_attribute("/meta", "complete"), 1);
  EXPECT_EQ(in.read_string_attribute("/meta", "integrator"), "exact");
  const auto model = plasticity::parse_model(in.read_text("/meta", "model"), "stored");
  EXPECT_EQ(model.size(), 3);
  const Table cycles = in.read_table("/cycles");
  ASSERT_EQ(cycles.rows(), 4u);
  EXPECT_EQ(cycles.column("loop_dissipation").unit, "1");
  // Cycle 1 (amplitude 0.005 < ε_y1 = 0.01) is elastic: no loop.
  EXPECT_NEAR(cycles.values("loop_dissipation")[0], 0.0, 1e-15);
  // Peak of cycle 4 (γ = 0.05): F(0.05) = 3.0 on the backbone, reached after the
  // reversal at −0.03 … the q of the history at t = 3.25 equals the failure radius.
  const Table history = in.read_table("/history");
  const auto& t = history.values("t");
  const auto& q = history.values("q");
  for (std::size_t i = 0; i < t.size(); ++i)
    if (std::abs(t[i] - 3.25) < 1e-12) {
      EXPECT_NEAR(q[i], 3.0, 1e-12);
    }
  EXPECT_TRUE(fs::exists(scratch() / "iwan_cycles.csv"));
  EXPECT_TRUE(fs::exists(scratch() / "iwan_history.csv"));
}

TEST(ModelCli, LimitsOfAMrozModelAreItsClosedForms) {
  const fs::path model = scratch() / "mroz.toml";
  std::ofstream(model) << kMroz;
  std::string log;
  const fs::path csv = scratch() / "limits.csv";
  ASSERT_EQ(run("model limits " + model.string() + " --tolerance 1e-4 -q -o " + csv.string(), &log),
            0)
      << log;
  // Lines: "<name> inside the range <low> <high> <estimate> …"
  auto estimate = [&](const std::string& name) {
    std::istringstream lines(log);
    std::string line;
    while (std::getline(lines, line)) {
      if (line.rfind(name + " ", 0) != 0 || line.find(" inside the range ") == std::string::npos)
        continue;
      std::istringstream w(line.substr(line.find("range") + 5));
      double low = 0, high = 0, est = 0;
      w >> low >> high >> est;
      return est;
    }
    return std::nan("");
  };
  // The bracket is 1e-4 wide (relative), so the estimate is within 1e-4 of the limit.
  EXPECT_NEAR(estimate("elastic"), 1.0 / 30.0, 1e-4 / 30.0) << log;
  EXPECT_NEAR(estimate("shakedown"), 1.0 / 15.0, 1e-4 / 15.0) << log;
  EXPECT_NEAR(estimate("collapse"), 2.0 / 3.0, 1e-4 * 2.0 / 3.0) << log;
  EXPECT_TRUE(fs::exists(csv));
}

std::string with_value(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? text : text.replace(at, from.size(), to);
}

TEST(ModelCli, BadInputNamesFileAndKeyAndWritesNothing) {
  const fs::path model = scratch() / "bad.toml";
  std::string text = kMroz;
  text.replace(text.find("[1e-5, 2e-4]"), 12, "[3e-4, 2e-4]");
  std::ofstream(model) << text;
  const fs::path out = scratch() / "bad.h5";
  std::string log;
  EXPECT_EQ(run("model run " + model.string() + " -o " + out.string(), &log), 2);
  EXPECT_NE(log.find("bad.toml"), std::string::npos) << log;
  EXPECT_NE(log.find("surfaces.radius must increase strictly"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  // An unknown integrator and a path file that does not exist.
  EXPECT_EQ(
      run("model run " + kExamples + "/model_10_surfaces.toml --integrator rk4 -o " + out.string(),
          &log),
      2);
  EXPECT_NE(log.find("not one of exact, cvode-bdf, cvode-adams"), std::string::npos) << log;
  EXPECT_EQ(
      run("model run " + kExamples + "/model_10_surfaces.toml --path /nonexistent.toml", &log), 2);
  EXPECT_NE(log.find("/nonexistent.toml"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
}

// Out-of-range numbers on the command line are bad input whose message gives the range
// compactly (no 309-digit upper bound for `--p0 inf`, 1e-6 rather than 0.000001).
TEST(ModelCli, OptionRangesArePrintedCompactly) {
  const std::string model = kExamples + "/model_10_surfaces.toml";
  const fs::path out = scratch() / "ranges.h5";
  struct Case {
    std::string args, expected;
  };
  for (const Case& c : std::vector<Case>{
           {"run " + model + " --p0 inf", "--p0: inf is not a finite number > 0"},
           {"run " + model + " --p0 -1", "--p0: -1 is not a finite number > 0"},
           {"run " + model + " --period nan", "--period: nan is not a finite number > 0"},
           {"run " + model + " --amplitude 200", "--amplitude: 200 is not a number in 0 … 100"},
           {"limits " + model + " --min inf", "--min: inf is not a finite number > 0"},
           {"limits " + model + " --tolerance 2", "--tolerance: 2 is not a number in 1e-12 … 0.5"},
       }) {
    std::string log;
    EXPECT_EQ(run("model " + c.args + " -q -o " + out.string(), &log), 2) << c.args << ": " << log;
    EXPECT_NE(log.find(c.expected), std::string::npos) << c.args << ": " << log;
    EXPECT_LT(log.size(), 200u) << c.args << ": " << log;
    EXPECT_FALSE(fs::exists(out));
  }
}

// Messages that say what is wrong (model side): a NaN modulus is reported as its value,
// not as "missing"; a binary file given as a path table is named as not text and its bytes
// are not echoed; -o into a missing folder or onto a folder is refused before the run.
TEST(ModelCli, MiscMessagesSayWhatIsWrong) {
  const fs::path model = scratch() / "nan_modulus.toml";
  std::string text = kMroz;
  text.replace(text.find("shear_modulus = 0.05"), 20, "shear_modulus = nan");
  std::ofstream(model) << text;
  std::string log;
  EXPECT_EQ(run("model run " + model.string() + " -q -o " + (scratch() / "nan.h5").string(), &log),
            2);
  EXPECT_NE(log.find("elasticity.shear_modulus = nan must be finite and > 0"), std::string::npos)
      << log;
  EXPECT_EQ(log.find("missing"), std::string::npos) << log;

  const fs::path binary = scratch() / "binary.csv";
  {
    std::ofstream out(binary, std::ios::binary);
    out << "t,p,q\n0,1,\x01\x02\x1b[31m\xff\xfe\n";
  }
  const fs::path path = scratch() / "binary_path.toml";
  std::ofstream(path) << "[path]\nkind = \"table\"\nfile = \"binary.csv\"\np_control = "
                         "\"stress\"\nq_control = \"stress\"\nperiod = 1.0\ncycles = 1\n";
  EXPECT_EQ(run("model run " + kExamples + "/iwan_3_surfaces.toml --path " + path.string() +
                    " -q -o " + (scratch() / "binary.h5").string(),
                &log),
            2)
      << log;
  EXPECT_NE(log.find("binary.csv:2: byte 5 is 0x01: this is not a text CSV file"),
            std::string::npos)
      << log;
  for (const char byte : {'\x01', '\x02', '\x1b', '\xff'})
    EXPECT_EQ(log.find(byte), std::string::npos) << "byte " << int(byte) << " echoed: " << log;

  const std::string mroz = scratch().string() + "/nan_modulus_ok.toml";
  std::ofstream(mroz) << kMroz;
  EXPECT_EQ(run("model run " + mroz + " -q -o " + scratch().string() + "/no/such/run.h5", &log), 2);
  EXPECT_NE(log.find("does not exist; create it first"), std::string::npos) << log;
  EXPECT_EQ(run("model run " + mroz + " -q -o " + scratch().string(), &log), 2);
  EXPECT_NE(log.find("is a folder; give a file name"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(scratch().string() + ".partial"));
}

// The optional terms' keys (docs/plasticity.md): out of range is an input error (exit 2)
// naming the file, the key and the range, and nothing is written; in range, the run writes
// the terms' history columns.
TEST(ModelCli, OptionalTermsAreCheckedAndWritten) {
  const fs::path model = scratch() / "fading.toml";
  std::string log;
  const fs::path out = scratch() / "fading.h5";
  std::string text;
  {
    std::ifstream in(kExamples + "/model_post_compaction.toml");
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(model) << with_value(text, "floor = 0.1", "floor = 1.5");
  EXPECT_EQ(run("model run " + model.string() + " -o " + out.string(), &log), 2);
  EXPECT_NE(log.find("fading.toml: recall_fading.floor = 1.5 must be in [0, 1]"), std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(out));
  std::ofstream(model) << with_value(text, "hardening = 5.0", "hardening = -1");
  EXPECT_EQ(run("model run " + model.string() + " -o " + out.string(), &log), 2);
  EXPECT_NE(log.find("densification.hardening = -1 must be finite and >= 0"), std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(out));
  ASSERT_EQ(run("model run " + kExamples +
                    "/model_post_compaction.toml --cycles 2 --samples 10 -q -o " + out.string(),
                &log),
            0)
      << log;
  io::H5Reader in(out.string());
  // Fading and densification with dilatancy: the exact integrator, chosen by itself.
  EXPECT_EQ(in.read_string_attribute("/meta", "integrator"), "exact");
  // t = 0 and 10 samples a cycle: 21 rows of κ and ε_c, both growing from 0.
  const std::vector<double> kappa = in.read_array("/history", "kappa");
  const std::vector<double> eps_c = in.read_array("/history", "eps_c");
  ASSERT_EQ(kappa.size(), 21u);
  ASSERT_EQ(eps_c.size(), 21u);
  EXPECT_EQ(kappa.front(), 0.0);
  EXPECT_GT(kappa.back(), 0.0);
  EXPECT_GT(eps_c.back(), 0.0);
}

// A tolerance given on the command line is used or refused, never dropped in silence
// (`--rtol -1` and `--rtol nan` must not run with the default), and the run file says
// which tolerances CVODE had.
TEST(ModelCli, ToleranceOptionsAreCheckedAndStored) {
  const fs::path model = scratch() / "tol_model.toml";
  std::ofstream(model) << kMroz;
  for (const char* bad : {"--rtol -1", "--rtol nan", "--rtol 2", "--atol 0", "--atol nan"}) {
    const fs::path out = scratch() / "tol_bad.h5";
    std::string log;
    EXPECT_EQ(run("model run " + model.string() + " --integrator cvode-bdf --cycles 2 " + bad +
                      " -q -o " + out.string(),
                  &log),
              2)
        << bad << ": " << log;
    EXPECT_NE(log.find("tolerance"), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(out)) << bad;
  }
  const fs::path out = scratch() / "tol_ok.h5";
  std::string log;
  ASSERT_EQ(run("model run " + model.string() +
                    " --integrator cvode-bdf --cycles 2 --rtol 1e-6 "
                    "--atol 1e-13 -q -o " +
                    out.string(),
                &log),
            0)
      << log;
  io::H5Reader in(out.string());
  EXPECT_EQ(in.read_double_attribute("/meta", "relative_tolerance"), 1e-6);
  EXPECT_EQ(in.read_double_attribute("/meta", "absolute_tolerance"), 1e-13);
  const fs::path exact = scratch() / "tol_exact.h5";
  ASSERT_EQ(run("model run " + model.string() + " --cycles 2 -q -o " + exact.string(), &log), 0)
      << log;
  EXPECT_TRUE(std::isnan(
      io::H5Reader(exact.string()).read_double_attribute("/meta", "relative_tolerance")));
}

// An output that is an input (the model or the path) is refused before any work
// (`model run M --path run.h5 -o run.h5` must not replace the DEM run).
TEST(ModelCli, OutputOverAnInputIsRefused) {
  const fs::path model = scratch() / "self_model.toml";
  std::ofstream(model) << kMroz;
  std::string log;
  EXPECT_EQ(run("model run " + model.string() + " --cycles 2 -q -o " + model.string(), &log), 2)
      << log;
  EXPECT_NE(log.find("would destroy the input"), std::string::npos) << log;
  std::stringstream back;
  back << std::ifstream(model).rdbuf();
  EXPECT_EQ(back.str(), kMroz);
  const fs::path path = scratch() / "self_path.toml";
  fs::copy_file(kExamples + "/strain_cycles.toml", path, fs::copy_options::overwrite_existing);
  fs::copy_file(kExamples + "/strain_cycles.csv", scratch() / "strain_cycles.csv",
                fs::copy_options::overwrite_existing);
  const auto size = fs::file_size(path);
  EXPECT_EQ(run("model run " + kExamples + "/iwan_3_surfaces.toml --path " + path.string() +
                    " -q -o " + path.string(),
                &log),
            2)
      << log;
  EXPECT_EQ(fs::file_size(path), size);
}

// A failed write (a file size limit) is an error, removes the .partial and keeps the
// earlier result (no crash in H5Writer's destructor).
TEST(ModelCli, FailedWriteIsAnErrorAndKeepsTheEarlierResult) {
  const fs::path model = scratch() / "full_disk_model.toml";
  std::ofstream(model) << kMroz;
  const fs::path out = scratch() / "full_disk_run.h5";
  std::ofstream(out) << "an earlier result";
  std::string log;
  const int status = std::system(("bash -c 'ulimit -f 1; exec " + kBinary + " model run " +
                                  model.string() + " --cycles 3 -q -o " + out.string() + "' > " +
                                  (scratch() / "full_disk.log").string() + " 2>&1")
                                     .c_str());
  log.assign(std::istreambuf_iterator<char>(std::ifstream(scratch() / "full_disk.log").rdbuf()),
             {});
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 2) << log;
  EXPECT_NE(log.find("File too large"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  std::stringstream back;
  back << std::ifstream(out).rdbuf();
  EXPECT_EQ(back.str(), "an earlier result");
}

TEST(ModelCli, CollapseIsAResultNotAnError) {
  const fs::path model = scratch() / "mroz_collapse.toml";
  std::ofstream(model) << kMroz;
  const fs::path out = scratch() / "collapse.h5";
  std::string log;
  // Δσ = 0.7 > 2/3: the stress passes the failure surface in the first rising half.
  ASSERT_EQ(run("model run " + model.string() + " --amplitude 0.7 --cycles 3 -q -o " + out.string(),
                &log),
            0)
      << log;
  io::H5Reader in(out.string());
  EXPECT_EQ(in.read_int_attribute("/meta", "collapsed"), 1);
  EXPECT_EQ(in.read_int_attribute("/meta", "complete"), 0);
  EXPECT_EQ(in.read_int_attribute("/meta", "cycles_done"), 0);
  EXPECT_NE(in.read_string_attribute("/meta", "status").find("failure surface"), std::string::npos)
      << in.read_string_attribute("/meta", "status");
}

// A path file gives its own amplitude, pressure and period: --amplitude, --p0 and --period
// beside --path were silently ignored, and are refused now (exit 2, nothing written).
TEST(ModelCli, OptionsThatAPathFileOverridesAreRefusedBesideIt) {
  const fs::path model = scratch() / "conflict_mroz.toml", path = scratch() / "conflict_path.toml";
  std::ofstream(model) << kMroz;
  std::ofstream(path) << "[path]\nkind = \"cyclic\"\np0 = 6e-4\namplitude = 0.1\nperiod = 1000\n"
                         "cycles = 2\n";
  const fs::path out = scratch() / "conflict.h5";
  for (const char* option : {"--amplitude 0.5", "--p0 1e-3", "--period 10"}) {
    std::string log;
    EXPECT_EQ(run("model run " + model.string() + " --path " + path.string() + " " + option +
                      " -q -o " + out.string(),
                  &log),
              2)
        << option;
    EXPECT_NE(log.find("excludes"), std::string::npos) << option << ": " << log;
    EXPECT_FALSE(fs::exists(out)) << option;
  }
}

// A table path that ends before cycles × period held its last row and reported the missing
// cycles as done ("complete"): it is an error naming the table's end and the cycles it
// holds, from the path file and from --cycles alike.
TEST(ModelCli, ATablePathShorterThanTheCyclesAskedForIsRefused) {
  const fs::path model = scratch() / "short_mroz.toml";
  std::ofstream(model) << kMroz;
  std::ofstream(scratch() / "short.csv") << "t,p,q\n0,6e-4,0\n500,6e-4,3e-5\n1000,6e-4,0\n"
                                            "1500,6e-4,3e-5\n2000,6e-4,0\n";
  const auto path_file = [&](int cycles) {
    const fs::path p = scratch() / ("short_" + std::to_string(cycles) + ".toml");
    std::ofstream(p) << "[path]\nkind = \"table\"\nfile = \"short.csv\"\np_control = \"stress\"\n"
                        "q_control = \"stress\"\nperiod = 1000\ncycles = "
                     << cycles << "\n";
    return p.string();
  };
  const fs::path out = scratch() / "short.h5";
  std::string log;
  EXPECT_EQ(
      run("model run " + model.string() + " --path " + path_file(2) + " -q -o " + out.string(),
          &log),
      0)
      << log;
  fs::remove(out);
  EXPECT_EQ(
      run("model run " + model.string() + " --path " + path_file(3) + " -q -o " + out.string(),
          &log),
      2);
  EXPECT_NE(log.find("ends at t = 2000, before the 3 cycles"), std::string::npos) << log;
  EXPECT_NE(log.find("at most 2 cycles"), std::string::npos) << log;
  EXPECT_EQ(run("model run " + model.string() + " --path " + path_file(2) + " --cycles 5 -q -o " +
                    out.string(),
                &log),
            2);
  EXPECT_NE(log.find("--cycles 5"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
}

// A viscosity whose relaxation time is far below the period (1e-12: 16.6 M steps without
// finishing a cycle) is refused up front with the key and its useful range; a stiff run
// that is allowed stops at Ctrl-C within a rate evaluation, not at the next output time.
TEST(ModelCli, HopelessViscosityIsRefusedAndAStiffRunStopsAtOnce) {
  const auto viscous = [&](const char* viscosity) {
    const fs::path p = scratch() / (std::string("viscous_") + viscosity + ".toml");
    std::ifstream in(kExamples + "/model_10_surfaces.toml");
    std::stringstream text;
    text << in.rdbuf();
    std::string model = text.str();
    model.insert(model.find("[model]\n") + 8, std::string("viscosity = ") + viscosity + "\n");
    std::ofstream(p) << model;
    return p.string();
  };
  std::string log;
  const fs::path out = scratch() / "viscous.h5";
  EXPECT_EQ(
      run("model run " + viscous("1e-12") + " --integrator cvode-bdf -q -o " + out.string(), &log),
      2);
  EXPECT_NE(log.find("model.viscosity = 1e-12"), std::string::npos) << log;
  EXPECT_NE(log.find("or at least 8e-10"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
  // 1e-9: 7.7e5 steps for one cycle, whose end is the only output time.
  const pid_t pid = shakedown::testing_support::spawn_command(
      kBinary + " model run " + viscous("1e-9") +
          " --integrator cvode-bdf --cycles 1 --samples 0 " + "-q -o " + out.string(),
      scratch() / "viscous.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  const auto sent = std::chrono::steady_clock::now();
  ::kill(pid, SIGINT);
  EXPECT_EQ(shakedown::testing_support::wait_for(pid), 130);
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count();
  EXPECT_LT(waited, 1.5);
  EXPECT_EQ(io::H5Reader(out.string()).read_int_attribute("/meta", "complete"), 0);
}

// `--set` overrides a key of the model file, as it does a scene's: the run uses and stores
// the changed model; a bad override is bad input (exit 2) naming the file and the override,
// and nothing is written.
TEST(ModelCli, SetOverridesAModelKey) {
  const fs::path out = scratch() / "set.h5";
  std::string log;
  ASSERT_EQ(run("model run " + kExamples +
                    "/iwan_3_surfaces.toml --set elasticity.shear_modulus=350"
                    " --set model.name=stiffer --amplitude 2 --cycles 2 -o " +
                    out.string() + " -q",
                &log),
            0)
      << log;
  io::H5Reader in(out.string());
  const auto model = plasticity::parse_model(in.read_text("/meta", "model"), "stored");
  EXPECT_EQ(model.elasticity.shear_modulus, 350.0);
  EXPECT_EQ(model.name, "stiffer");
  // Elastic (q_max = 1 < R_1 = 1.75): γ = q / G with the overridden G.
  const Table history = in.read_table("/history");
  for (std::size_t i = 0; i < history.rows(); ++i)
    EXPECT_NEAR(history.values("gamma")[i], history.values("q")[i] / 350.0, 1e-15);
  const fs::path bad = scratch() / "set_bad.h5";
  EXPECT_EQ(run("model run " + kExamples +
                    "/iwan_3_surfaces.toml --set elasticity.shear_moduls=1"
                    " -o " +
                    bad.string(),
                &log),
            2);
  EXPECT_NE(log.find("iwan_3_surfaces.toml: override \"elasticity.shear_moduls=1\": unknown key "
                     "elasticity.shear_moduls"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("(did you mean shear_modulus?)"), std::string::npos) << log;
  EXPECT_EQ(
      run("model limits " + kExamples + "/iwan_3_surfaces.toml --set model.form=strain", &log), 2);
  EXPECT_NE(log.find("override \"model.form=strain\": model.form = \"strain\" is not allowed"),
            std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(bad));
}
