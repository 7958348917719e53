// The main job as a library call (pipeline/demo.hpp): its settings are checked before any
// work with messages naming the file and the key, and a tiny ensemble demo (two samples ×
// two amplitudes × a few cycles of the 100-disk quasi-static scene) runs end to end into a
// report folder that holds what it promises.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/error.hpp"
#include "common/output.hpp"
#include "pipeline/demo.hpp"
#include "pipeline/demo_settings.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
namespace pl = shakedown::pipeline;

namespace {

using shakedown::testing_support::error_of;

const std::string kScene = std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/quick_quasistatic.toml";

/// A demo settings file in a fresh folder: the [demo] table given, then a small fit file.
std::string settings_file(const std::string& name, const std::string& demo) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("pipeline_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path path = dir / "demo.toml";
  std::ofstream(path) << "[demo]\nscene = \"" << kScene << "\"\n"
                      << demo << R"(
[fit]
surfaces = 3
)" << shakedown::testing_support::kTinyFitParameters
                      << R"([misfit]
first_cycle = 2
[optimizer]
global = "none"
max_evaluations = 30
)";
  return path.string();
}

/// An earlier complete demo report in `out`, holding earlier.txt.
void earlier_demo_report(const fs::path& out) {
  shakedown::io::StagedFolder earlier(out.string(), "demo");
  std::ofstream(fs::path(earlier.staging()) / "earlier.txt") << "earlier";
  earlier.commit();
}

}  // namespace

TEST(DemoSettings, BadSettingsNameTheFileAndTheKey) {
  struct Case {
    const char* demo;
    const char* wanted;
  } cases[] = {
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\ncolour = 1\n",
       "demo.toml:5:1: unknown key demo.colour"},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.2]\n", "fit_amplitudes holds 0.2"},
      {"amplitudes = [0.1, 0.1]\nfit_amplitudes = [0.1]\n", "amplitudes holds 0.1 twice"},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\nseeds = [1, 1]\n", "seeds holds 1 twice"},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\nseeds = [-3]\n",
       "demo.toml:5:10: demo.seeds[0] = -3 is out of range: allowed 0 … "},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\nseeds = [1.5]\n",
       "demo.toml:5:10: demo.seeds[0] must be an integer, found a floating-point number (1.5)"},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\ncycles = 2\n",
       "demo.toml:5:10: demo.cycles = 2 is out of range: allowed 3 … 1000000"},
      {"amplitudes = [-1]\nfit_amplitudes = [0.1]\n",
       "demo.toml:3:15: demo.amplitudes[0] = -1 is out of range: allowed 0 … 100"},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\nseeds = [1]\nrefine = 1\n",
       "demo.refine = 1 is out of range: allowed 0 (none) or > 1 … 100"},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\nrefine = 1.5\n", "so it needs demo.seeds"},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\nrefine_runs = 9\n",
       "demo.refine_runs needs demo.refine > 1"},
      {"amplitudes = [0.1]\nfit_amplitudes = [0.1]\nseeds = [1]\nrefine = 2\n"
       "refine_onsets = [\"ratchet\"]\n",
       "holds \"ratchet\": allowed plastic_shakedown, ratcheting, incremental_collapse"},
  };
  for (const Case& c : cases) {
    const std::string path = settings_file("bad", c.demo);
    const std::string message = error_of([&] { (void)pl::read_demo_settings(path, false); });
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(c.wanted), std::string::npos) << c.demo << " → " << message;
  }
  // The reference table's errors name the key and then why.
  for (const auto& [given, why] :
       {std::pair<std::string, std::string>{"none.csv", "none.csv does not exist"},
        {"demo.toml", "demo.toml:1: no column \"onset\""}}) {
    const std::string path =
        settings_file("bad", "amplitudes = [0.1]\nfit_amplitudes = [0.1]\nreference_limits = \"" +
                                 given + "\"\n");
    const std::string message = error_of([&] { (void)pl::read_demo_settings(path, false); });
    EXPECT_NE(message.find("demo.reference_limits = \"" + given + "\": "), std::string::npos)
        << message;
    EXPECT_NE(message.find(why), std::string::npos) << message;
  }
  const pl::DemoSettings s = pl::read_demo_settings(
      settings_file("good", "amplitudes = [0.1, 0.01]\nfit_amplitudes = [0.1]\nseeds = [4, 2]\n"),
      false);
  EXPECT_EQ(s.seeds, (std::vector<std::uint64_t>{4, 2}));
  EXPECT_EQ(s.cycles, 100);
}

TEST(Demo, ATinyEnsembleRunsEndToEndIntoAReportFolder) {
  const std::string path =
      settings_file("tiny",
                    "seeds = [1, 2]\namplitudes = [0.01, 0.1]\nfit_amplitudes = [0.1]\ncycles = 4\n"
                    "limit_samples = 0\njobs = 2\nreference_limits = \"reference.csv\"\n");
  // A larger sweep's limits, as `dem sweep` writes them: ratcheting 0.2 (0.15 … 0.3).
  std::ofstream(fs::path(path).parent_path() / "reference.csv")
      << "onset [-],placement [-],median [1],low [1],high [1],spread_ln [1],runs [1],beyond [1],"
         "samples [1],level [1]\n"
         "ratcheting,estimated,0.2,0.15,0.3,0.3,40,20,8,0.9\n";
  const fs::path out = fs::path(path).parent_path() / "report";
  // An earlier report under the final name is replaced only once the new one is complete.
  earlier_demo_report(out);
  std::vector<std::string> said;
  pl::Console console;
  console.say = [&](const std::string& line) { said.push_back(line); };
  pl::DemoOptions options;
  options.output = out.string();
  const pl::DemoOutcome done = pl::run_demo(pl::read_demo_settings(path, false), options, console);
  EXPECT_FALSE(done.interrupted);
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  EXPECT_FALSE(fs::exists(out / "earlier.txt"));
  for (const char* f : {"report.html", "report.md", "report.json", "model.toml", "fit.toml",
                        "dem/seed_1/packing.h5", "dem/seed_2/packing.h5",
                        "dem/seed_1/dem_amp_0.1.h5", "dem/seed_2/dem_amp_0.01.h5"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  // Four runs; both samples of Δσ = 0.1 fitted, the others validate; each amplitude's
  // verdict is over its two samples.
  ASSERT_EQ(done.report.runs.size(), 4u);
  ASSERT_TRUE(done.report.fit.has_value());
  EXPECT_EQ(done.report.spec->fit_runs.size(), 2u);
  EXPECT_EQ(done.report.spec->validation_runs.size(), 2u);
  ASSERT_TRUE(done.report.dem_limits.has_value());
  ASSERT_EQ(done.report.dem_limits->amplitudes.size(), 2u);
  for (const auto& v : done.report.dem_limits->amplitudes) EXPECT_EQ(v.samples, 2);
  // The report names the runs relative to its folder, where they are now (not in the
  // staging folder).
  EXPECT_EQ(done.folder, out.string());
  for (const auto& r : done.report.runs) {
    EXPECT_TRUE(fs::path(r.file).is_relative()) << r.file;
    EXPECT_TRUE(fs::is_regular_file(out / r.file)) << r.file;
  }
  EXPECT_FALSE(said.empty());
  // The answer compares the DEM's onsets with the reference's.
  ASSERT_TRUE(done.report.reference.has_value());
  EXPECT_EQ(done.report.reference->runs, 40);
  std::ifstream md(out / "report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Against a larger sweep (reference.csv: 40 runs of 8 samples)"),
            std::string::npos);
  EXPECT_NE(text.find("0.2 (90 %: 0.15 … 0.3)"), std::string::npos);
}

TEST(Demo, ARefinedSweepValidatesTheFitOnTheAmplitudesItAdds) {
  const std::string path =
      settings_file("refined",
                    "seeds = [1, 2]\namplitudes = [0.01, 0.1]\nfit_amplitudes = [0.1]\ncycles = 4\n"
                    "limit_samples = 0\njobs = 2\nrefine = 1.5\nrefine_runs = 6\n");
  const fs::path out = fs::path(path).parent_path() / "refined_report";
  pl::Console console;
  pl::DemoOptions options;
  options.output = out.string();
  const pl::DemoOutcome done = pl::run_demo(pl::read_demo_settings(path, false), options, console);
  // The first pass's 4 runs and one round of 2 (one new amplitude on both samples): the
  // budget of 6 then stops it. Only Δσ = 0.1 is fitted.
  ASSERT_EQ(done.report.runs.size(), 6u);
  EXPECT_EQ(done.report.spec->fit_runs.size(), 2u);
  EXPECT_EQ(done.report.spec->validation_runs.size(), 4u);
  for (const char* f :
       {"dem/sweep_design.csv", "dem/sweep_refinement.json", "dem/sweep_limits.csv"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  // No lock of the sweep is left in the report folder.
  for (const auto& entry : fs::recursive_directory_iterator(out))
    EXPECT_NE(entry.path().extension(), ".lock") << entry.path();
  EXPECT_TRUE(
      std::any_of(done.report.notes.begin(), done.report.notes.end(), [](const std::string& n) {
        return n.find("refined in 1 round(s) to 6 runs") != std::string::npos;
      }));
}

TEST(Demo, AnInterruptBeforeTheSweepKeepsTheEarlierFolderAndThePartial) {
  const std::string path = settings_file(
      "interrupted", "seeds = [1]\namplitudes = [0.1]\nfit_amplitudes = [0.1]\ncycles = 3\n");
  const fs::path out = fs::path(path).parent_path() / "report";
  earlier_demo_report(out);
  std::atomic<bool> stop{true};
  pl::Console console;
  console.interrupt = &stop;
  pl::DemoOptions options;
  options.output = out.string();
  const std::string message =
      error_of([&] { (void)pl::run_demo(pl::read_demo_settings(path, false), options, console); });
  EXPECT_NE(message.find("interrupted"), std::string::npos) << message;
  EXPECT_TRUE(fs::is_regular_file(out / "earlier.txt"));
  EXPECT_TRUE(fs::is_directory(out.string() + ".partial"));
}

// Ctrl-C during the fit ends the demo with a report marked interrupted: it never replaces a
// complete earlier report (it did, with its DEM runs), but goes beside it to
// <folder>.incomplete, which the outcome names.
TEST(Demo, AnInterruptedDemoNeverReplacesACompleteReport) {
  const std::string path =
      settings_file("interrupted_fit",
                    "seeds = [1]\namplitudes = [0.1]\nfit_amplitudes = [0.1]\ncycles = 3\n"
                    "limit_samples = 0\n");
  const fs::path out = fs::path(path).parent_path() / "report";
  earlier_demo_report(out);
  std::atomic<bool> stop{false};
  pl::Console console;
  console.interrupt = &stop;
  console.progress = [&](const std::string& line) {
    if (line.starts_with("fit:")) stop = true;
  };
  pl::DemoOptions options;
  options.output = out.string();
  const pl::DemoOutcome done = pl::run_demo(pl::read_demo_settings(path, false), options, console);
  EXPECT_TRUE(done.interrupted);
  EXPECT_EQ(done.folder, out.string() + ".incomplete");
  EXPECT_TRUE(fs::is_regular_file(out / "earlier.txt"));
  EXPECT_FALSE(fs::exists(out / "report.html"));
  EXPECT_TRUE(fs::is_regular_file(fs::path(done.folder) / "report.html"));
  EXPECT_TRUE(fs::is_regular_file(fs::path(done.folder) / "dem/seed_1/dem_amp_0.1.h5"));
}

// -o naming a folder that is not a demo report (here one that holds the user's files) is
// refused before any work, and the folder is left as it was.
TEST(Demo, AFolderThatIsNotADemoReportIsRefusedBeforeAnyWork) {
  const std::string path = settings_file(
      "not_a_report", "seeds = [1]\namplitudes = [0.1]\nfit_amplitudes = [0.1]\ncycles = 3\n");
  const fs::path out = fs::path(path).parent_path();  // holds the settings file itself
  std::vector<std::string> said;
  pl::Console console;
  console.say = [&](const std::string& line) { said.push_back(line); };
  pl::DemoOptions options;
  options.output = out.string();
  const std::string message =
      error_of([&] { (void)pl::run_demo(pl::read_demo_settings(path, false), options, console); });
  EXPECT_NE(message.find("holds the input"), std::string::npos) << message;
  EXPECT_TRUE(fs::is_regular_file(path));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  const fs::path users = out / "mine";
  fs::create_directories(users);
  std::ofstream(users / "notes.txt") << "mine";
  options.output = users.string();
  EXPECT_NE(error_of([&] {
              (void)pl::run_demo(pl::read_demo_settings(path, false), options, console);
            }).find("not a shakedown demo report"),
            std::string::npos);
  EXPECT_TRUE(fs::is_regular_file(users / "notes.txt"));
  EXPECT_FALSE(fs::exists(users.string() + ".partial"));
}
