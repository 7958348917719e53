// Nothing of the user's is ever deleted (README "What is guaranteed"), through the program:
// a report folder replaces only a report of its kind; every name a command writes (its
// files, CSV tables, checkpoint, lock and staging names) is checked against its inputs and
// locked before any work; a command that fails or is interrupted never replaces a complete
// earlier output; a result of several files appears whole or not at all. Each refusal is
// exit 2 with the folder tree exactly as it was.
#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>

#include "common/hdf5_io.hpp"
#include "common/output.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using shakedown::testing_support::kTinyFitParameters;
using shakedown::testing_support::run_command;
using shakedown::testing_support::spawn_command;
using shakedown::testing_support::tree_of;
using shakedown::testing_support::wait_for;

namespace {

const std::string kBinary = std::string(SHAKEDOWN_BINARY_DIR) + "/shakedown";
const std::string kModel = std::string(SHAKEDOWN_SOURCE_DIR) + "/examples/model_10_surfaces.toml";

const char* kScene =
    "[grains]\ncount = 30\n[loading]\namplitude = 0.1\ncycles = 2\n[output]\n"
    "samples_per_cycle = 10\n";

/// The test's folder: `work` holds what the commands read and write, the logs are beside it.
fs::path scratch() {
  static const fs::path dir = shakedown::testing_support::make_scratch_folder("shakedown_user");
  return dir;
}

fs::path work() {
  const fs::path dir = scratch() / "work";
  fs::create_directories(dir);
  return dir;
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

int run(const std::string& arguments, std::string* log = nullptr) {
  return run_command(kBinary + " " + arguments, scratch() / "command.log", log);
}

/// Two DEM runs (Δσ = 0.1 and 0.3, 2 cycles of 30 disks) in `work/runs`, made once, and a
/// fit file beside them that fits one in a few evaluations.
struct Runs {
  fs::path folder, a, b, fit_file;
};

const Runs& runs() {
  static const Runs made = [] {
    Runs r;
    r.folder = work() / "runs";
    fs::create_directories(r.folder);
    write_file(r.folder / "scene.toml", kScene);
    r.a = r.folder / "run_a.h5";
    r.b = r.folder / "run_b.h5";
    std::string log;
    EXPECT_EQ(run("dem run " + (r.folder / "scene.toml").string() + " -q -o " + r.a.string(), &log),
              0)
        << log;
    EXPECT_EQ(run("dem run " + (r.folder / "scene.toml").string() +
                      " --set loading.amplitude=0.3 -q -o " + r.b.string(),
                  &log),
              0)
        << log;
    r.fit_file = r.folder / "fit.toml";
    write_file(r.fit_file, R"([fit]
runs = ["run_a.h5"]
validation = ["run_b.h5"]
surfaces = 2
)" + std::string(kTinyFitParameters) +
                               R"([optimizer]
global = "none"
max_evaluations = 4
)");
    return r;
  }();
  return made;
}

/// Waits (at most 60 s) until `path` exists.
bool appears(const fs::path& path) {
  for (int k = 0; k < 600; ++k) {
    if (fs::exists(path)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

}  // namespace

// `fit -o RUNS_DIR` deleted the DEM runs it fitted and `compare -o "$PWD"` the working
// folder's files (inputs and unrelated ones): a report folder now replaces only an empty
// folder or a report of its own kind, and a folder that holds an input is refused too.
TEST(UserData, ReportFoldersReplaceOnlyAReportOfTheirKind) {
  const Runs& r = runs();
  const fs::path mine = work() / "mine";
  fs::create_directories(mine);
  write_file(mine / "notes.txt", "mine");
  const auto before = tree_of(work());
  std::string log;
  EXPECT_EQ(run("fit " + r.fit_file.string() + " --no-limits -q -o " + r.folder.string(), &log), 2)
      << log;
  EXPECT_NE(log.find("holds the input"), std::string::npos) << log;
  const std::string compare = "compare " + r.a.string() + " " + kModel + " -q -o ";
  EXPECT_EQ(run_command("cd " + r.folder.string() + " && " + kBinary + " " + compare + "\"$PWD\"",
                        scratch() / "command.log", &log),
            2)
      << log;
  for (const std::string& command :
       {compare + mine.string(), compare + mine.string() + "/",
        "fit " + r.fit_file.string() + " --no-limits -q -o " + mine.string(),
        "model accuracy " + kModel + " --quick -o " + mine.string(),
        "calibrate --quick -q -o " + mine.string()}) {
    EXPECT_EQ(run(command, &log), 2) << command << ": " << log;
    EXPECT_NE(log.find("not a shakedown"), std::string::npos) << command << ": " << log;
  }
  EXPECT_EQ(tree_of(work()), before);
  // A report of another kind is not replaced either; a report of its kind and an empty
  // folder are.
  const fs::path report = work() / "cmp";
  ASSERT_EQ(run(compare + report.string(), &log), 0) << log;
  EXPECT_EQ(run("fit " + r.fit_file.string() + " --no-limits -q -o " + report.string(), &log), 2)
      << log;
  EXPECT_NE(log.find("not a shakedown fit report"), std::string::npos) << log;
  EXPECT_EQ(run(compare + report.string(), &log), 0) << log;
  fs::create_directories(work() / "empty");
  EXPECT_EQ(run(compare + (work() / "empty").string(), &log), 0) << log;
  EXPECT_TRUE(fs::exists(work() / "empty" / "report.html"));
}

// `model limits m.toml -o m.toml` overwrote the model with a CSV; `dem run X_cycles.csv -o X.h5
// --csv` the scene, `dem run q.checkpoint.h5 -o q.h5` deleted it when the run ended, and a
// --path table named like the output's _history.csv was overwritten. Every name is checked.
TEST(UserData, EveryOutputNameIsCheckedAgainstTheInputs) {
  const fs::path dir = work() / "names";
  fs::create_directories(dir);
  fs::copy_file(kModel, dir / "m.toml", fs::copy_options::overwrite_existing);
  write_file(dir / "X_cycles.csv", kScene);
  write_file(dir / "q.checkpoint.h5", kScene);
  write_file(dir / "s.h5.lock", kScene);
  write_file(dir / "out_history.csv", "t,p,q\n0,6e-4,0\n1000,6e-4,1e-5\n2000,6e-4,0\n");
  write_file(dir / "p.toml",
             "[path]\nkind = \"table\"\nfile = \"out_history.csv\"\np_control = \"stress\"\n"
             "q_control = \"stress\"\nperiod = 2000\ncycles = 1\n");
  const auto before = tree_of(dir);
  const auto d = [&](const char* name) { return (dir / name).string(); };
  std::string log;
  for (const std::string& command :
       {"model limits " + d("m.toml") + " -q -o " + d("m.toml"),
        "model limits " + d("m.toml") + " -q -o " + dir.string() + "/./m.toml",
        "dem run " + d("X_cycles.csv") + " -q --csv -o " + d("X.h5"),
        "dem run " + d("q.checkpoint.h5") + " -q -o " + d("q.h5"),
        "dem run " + d("q.checkpoint.h5") + " -q -o " + d("q"),
        "dem run " + d("s.h5.lock") + " -q -o " + d("s.h5"),
        "dem prepare " + d("q.checkpoint.h5") + " -q -o " + d("q.checkpoint.h5"),
        "model run " + d("m.toml") + " --path " + d("p.toml") + " -q --csv -o " + d("out.h5"),
        "model run " + d("m.toml") + " --path " + d("p.toml") + " -q -o " + d("out_history.csv")}) {
    EXPECT_EQ(run(command, &log), 2) << command << ": " << log;
    EXPECT_NE(log.find("would destroy the input"), std::string::npos) << command << ": " << log;
  }
  for (const std::string& command : {"dem run " + d("X_cycles.csv") + " -q -o " + d("a.partial"),
                                     "dem run " + d("X_cycles.csv") + " -q -o " + d("a.lock")}) {
    EXPECT_EQ(run(command, &log), 2) << command << ": " << log;
    EXPECT_NE(log.find("temporary files"), std::string::npos) << command << ": " << log;
  }
  EXPECT_EQ(tree_of(dir), before);
}

// `dem prepare -o pw.checkpoint.h5` while `dem run -o pw.h5` ran deleted the packing, and two
// writers of one checkpoint (-o q.h5 and -o q) raced on one .partial: a run locks every name
// it writes, its checkpoint included.
TEST(UserData, NamesARunWritesAreLockedWhileItRuns) {
  const fs::path dir = work() / "locked";
  fs::create_directories(dir);
  write_file(dir / "scene.toml", kScene);
  const std::string scene = (dir / "scene.toml").string();
  const pid_t running =
      spawn_command(kBinary + " dem run " + scene + " --set loading.cycles=100000 -q -o " +
                        (dir / "pw.h5").string(),
                    scratch() / "running.log");
  ASSERT_TRUE(appears(dir / "pw.checkpoint.h5.lock"));
  std::string log;
  EXPECT_EQ(run("dem prepare " + scene + " -q -o " + (dir / "pw.checkpoint.h5").string(), &log), 2)
      << log;
  EXPECT_NE(log.find("pw.checkpoint.h5 is being written by another shakedown"), std::string::npos)
      << log;
  EXPECT_EQ(run("dem run " + scene + " -q -o " + (dir / "pw").string(), &log), 2) << log;
  EXPECT_NE(log.find("being written by another shakedown"), std::string::npos) << log;
  ::kill(running, SIGINT);
  EXPECT_EQ(wait_for(running), 130);
  EXPECT_FALSE(fs::exists(dir / "pw.checkpoint.h5.lock"));
}

// A fit that failed (exit 1) and Ctrl-C on a run replaced a complete earlier output with an
// incomplete one: now the complete one stays and the new one goes beside it
// (<name>.incomplete), named in the message.
TEST(UserData, AFailedOrInterruptedCommandKeepsTheCompleteOutput) {
  const Runs& r = runs();
  const fs::path report = work() / "fit_report";
  std::string log;
  ASSERT_EQ(run("fit " + r.fit_file.string() + " --no-limits -q -o " + report.string(), &log), 0)
      << log;
  const auto complete = tree_of(report);
  // infeasible_misfit above every misfit: no feasible point, so the fit fails.
  std::ifstream in(r.fit_file);
  std::stringstream text;
  text << in.rdbuf() << "[misfit]\ninfeasible_misfit = 1e-300\n";
  const fs::path failing = r.folder / "failing_fit.toml";
  write_file(failing, text.str());
  EXPECT_EQ(run("fit " + failing.string() + " --no-limits -q -o " + report.string(), &log), 1)
      << log;
  EXPECT_NE(log.find("the complete earlier report in " + report.string() + " is kept"),
            std::string::npos)
      << log;
  EXPECT_EQ(tree_of(report), complete);
  EXPECT_TRUE(fs::exists(report.string() + ".incomplete/report.html"));
  fs::remove(failing);

  const fs::path dir = work() / "interrupted";
  fs::create_directories(dir);
  write_file(dir / "scene.toml", kScene);
  const std::string scene = (dir / "scene.toml").string();
  const fs::path out = dir / "x.h5";
  ASSERT_EQ(run("dem run " + scene + " -q -o " + out.string(), &log), 0) << log;
  const auto finished = tree_of(dir);
  const pid_t running =
      spawn_command(kBinary + " dem run " + scene + " --set loading.cycles=100000 -q -o " +
                        out.string() + " --checkpoint-every 1",
                    scratch() / "running.log");
  ASSERT_TRUE(appears(dir / "x.checkpoint.h5"));
  ::kill(running, SIGINT);
  EXPECT_EQ(wait_for(running), 130);
  shakedown::io::H5Reader kept(out.string());
  EXPECT_EQ(kept.read_int_attribute("/meta", "complete"), 1);
  shakedown::io::H5Reader stopped((dir / "x.incomplete.h5").string());
  EXPECT_EQ(stopped.read_int_attribute("/meta", "complete"), 0);
  auto now = tree_of(dir);
  now.erase("x.incomplete.h5");
  now.erase("x.checkpoint.h5");  // kept for --resume
  EXPECT_EQ(now, finished);
}

// `--csv` failing after the .h5 was written exited 2 with the .h5 in place, where exit 2
// writes nothing: a run file and its tables are published together. The limit lets the run
// file (0.37 MB) through and stops the history table (0.83 MB of text): bash counts KiB.
TEST(UserData, AFailedCsvTableWritesNothing) {
  const fs::path dir = work() / "csv";
  fs::create_directories(dir);
  write_file(dir / "scene.toml",
             "[grains]\ncount = 30\n[loading]\ncycles = 1\n[output]\nsamples_per_cycle = 2000\n");
  const fs::path out = dir / "big.h5";
  std::string log;
  EXPECT_EQ(run_command("bash -c 'ulimit -f 500; exec " + kBinary + " dem run " +
                            (dir / "scene.toml").string() + " -q --csv -o " + out.string() + "'",
                        scratch() / "command.log", &log),
            2)
      << log;
  EXPECT_NE(log.find("big_history.csv"), std::string::npos) << log;
  EXPECT_EQ(tree_of(dir),
            (std::map<std::string, std::string>{{"scene.toml",
                                                 "[grains]\ncount = 30\n[loading]\ncycles = 1\n"
                                                 "[output]\nsamples_per_cycle = 2000\n"}}));
}
