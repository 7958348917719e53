// The hostile-input suite (docs/guide.md "What is guaranteed"): the program run as a
// hostile but ordinary user would run it, class by class:
//   - overflowing numbers for every scene, model, path and fit key, generated from the key
//     tables that `shakedown keys` prints (a key added to a table is tried without a change
//     here);
//   - damaged HDF5 inputs: truncated, flipped bytes, NaN and out-of-range columns;
//   - data-loss attempts on every command that writes: -o naming an input, a folder that
//     holds inputs, the user's own folder, the working folder; a write that fails part-way;
//   - signals at random points, and a bit-identity check of the resumed run.
// Each asserts: no exit by a signal the program did not get, exit statuses as
// docs/reference.md "Exit status" gives them, no input changed, no earlier output lost.
//
// Built twice: test_hostile (ctest label `hostile`, in the default suite: a few values and
// trials per class) and test_hostile_long (label `hostile_long`, run by .ci/run:
// every class at full strength, every accepted overflow run through the program).
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "calibration/fit.hpp"
#include "common/hdf5_io.hpp"
#include "common/key_reference.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "tests/test_support.hpp"

#ifndef SHAKEDOWN_HOSTILE_LONG
#define SHAKEDOWN_HOSTILE_LONG 0
#endif

namespace fs = std::filesystem;
using shakedown::testing_support::kTinyFitParameters;
using shakedown::testing_support::spawn_command;
using shakedown::testing_support::tree_of;
using shakedown::testing_support::wait_for;

namespace {

constexpr bool kLong = SHAKEDOWN_HOSTILE_LONG != 0;
const std::string kBinary = std::string(SHAKEDOWN_BINARY_DIR) + "/shakedown";
const fs::path kExamples = fs::path(SHAKEDOWN_SOURCE_DIR) / "examples";

/// What every run of the program is held to: it ended by itself (no signal, no watchdog)
/// with a status of docs/reference.md "Exit status", and a refusal says why.
struct Outcome {
  int status = 0;
  std::string log;
};

fs::path scratch() {
  static const fs::path dir = shakedown::testing_support::make_scratch_folder(
      kLong ? "shakedown_hostile_long" : "shakedown_hostile");
  return dir;
}

/// Runs `arguments` (in `folder`) under a watchdog of `seconds`: a hang is a failure.
Outcome run(const std::string& arguments, const fs::path& folder = scratch(), int seconds = 120,
            const std::string& prefix = "") {
  Outcome o;
  o.status = shakedown::testing_support::run_command(
      fmt::format("cd '{}' && {}timeout -s KILL {} {} {}", folder.string(), prefix, seconds,
                  kBinary, arguments),
      scratch() / "command.log", &o.log);
  return o;
}

/// The statuses of docs/reference.md "Exit status", and what each must say.
void expect_documented(const Outcome& o, const std::string& what) {
  const std::set<int> documented = {0, 1, 2, 3, 130};
  EXPECT_TRUE(documented.count(o.status))
      << what << ": exit " << o.status << (o.status > 128 ? " (a signal or the watchdog)" : "")
      << "\n"
      << o.log;
  if (o.status == 2) {
    EXPECT_NE(o.log.find("error:"), std::string::npos) << what << ": exit 2 says nothing\n"
                                                       << o.log;
  }
  if (o.status == 3) {
    EXPECT_NE(o.log.find("numerical"), std::string::npos) << what << ": exit 3 says nothing\n"
                                                          << o.log;
  }
  EXPECT_EQ(o.log.find("internal error"), std::string::npos) << what << "\n" << o.log;
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

const char* kScene =
    "[grains]\ncount = 30\n[loading]\namplitude = 0.1\ncycles = 2\n[output]\n"
    "samples_per_cycle = 10\n";

/// Inputs made once: a scene, a model, a cyclic path, two DEM runs, a fit file of them.
struct Inputs {
  fs::path dir, scene, model, path, run_a, run_b, fit;
};

const Inputs& inputs() {
  static const Inputs made = [] {
    Inputs in;
    in.dir = scratch() / "inputs";
    fs::create_directories(in.dir);
    in.scene = in.dir / "scene.toml";
    write_file(in.scene, kScene);
    in.model = in.dir / "model.toml";
    fs::copy_file(kExamples / "model_10_surfaces.toml", in.model);
    in.path = in.dir / "path.toml";
    write_file(
        in.path,
        "[path]\nkind = \"cyclic\"\np0 = 6e-4\namplitude = 0.1\nperiod = 1000\ncycles = 3\n");
    in.run_a = in.dir / "run_a.h5";
    in.run_b = in.dir / "run_b.h5";
    EXPECT_EQ(run("dem run scene.toml -q -o run_a.h5", in.dir).status, 0);
    EXPECT_EQ(run("dem run scene.toml --set loading.amplitude=0.3 -q -o run_b.h5", in.dir).status,
              0);
    in.fit = in.dir / "fit.toml";
    write_file(in.fit, R"([fit]
runs = ["run_a.h5"]
validation = ["run_b.h5"]
surfaces = 2
)" + std::string(kTinyFitParameters) +
                           R"([optimizer]
global = "none"
max_evaluations = 3
)");
    return in;
  }();
  return made;
}

// ---------------------------------------------------------------------------------------
// Overflowing numbers, from the key tables

/// The extremes tried on every number key: past any bound, at the edge of the doubles, zero,
/// and signs flipped. Integer keys also get the int64 edges.
std::vector<std::string> extremes(const shakedown::input::KeyDoc& key) {
  std::vector<std::string> v = {"1e308", "-1e308", "1e-308", "0"};
  if (kLong) v.insert(v.end(), {"-1e-308", "1e30", "-1", "4.9e-324", "1.7976931348623157e308"});
  if (key.type == "integer") {
    v.insert(v.end(), {"9223372036854775807", "-9223372036854775808"});
    if (kLong) v.insert(v.end(), {"2147483648", "-2147483649"});
  }
  return v;
}

bool is_number_key(const shakedown::input::KeyDoc& key) {
  return key.type.find("number") != std::string::npos || key.type == "integer";
}

/// A TOML file: `base` with `table.key` set to the number `value` (a scalar, also where an
/// array is allowed).
std::string with_key(const toml::table& base, const shakedown::input::KeyDoc& key,
                     const std::string& value) {
  toml::table t = base;
  toml::table* where = &t;
  std::stringstream dotted(key.table);
  for (std::string part; std::getline(dotted, part, '.');) {
    if (!where->contains(part)) where->insert(part, toml::table{});
    where = (*where)[part].as_table();
    if (!where) return "";  // the key's table is not a table in this file (an array of tables)
  }
  const toml::table parsed = toml::parse("v = " + value);
  where->insert_or_assign(key.key, *parsed.get("v"));
  std::stringstream out;
  out << t;
  return out.str();
}

// Every scene key at every extreme, through `dem check` (the long suite also runs the ones
// it accepts): period = 1e20 printed a negative steps-per-cycle with exit 0, g0 = 1e30
// segfaulted, other keys ended in bad_alloc (exit 70).
TEST(HostileKeys, EverySceneKeyAtItsExtremesIsRefusedOrRuns) {
  const Inputs& in = inputs();
  const fs::path dir = scratch() / "scene_keys";
  fs::create_directories(dir);
  const auto before = tree_of(in.dir);
  int keys = 0;
  for (const auto& key : shakedown::dem::scene_keys()) {
    if (!is_number_key(key)) continue;
    ++keys;
    const std::string name = key.table + "." + key.key;
    for (const std::string& value : extremes(key)) {
      const std::string set = fmt::format("--set {}={}", name, value);
      const Outcome check = run(fmt::format("dem check '{}' {}", in.scene.string(), set), dir, 30);
      expect_documented(check, "dem check " + set);
      EXPECT_TRUE(check.status == 0 || check.status == 2) << set << "\n" << check.log;
      if (check.status == 2) {
        EXPECT_NE(check.log.find("error:"), std::string::npos) << set << "\n" << check.log;
      }
      // An accepted scene's derived step count is a count a run can take (1e20 printed a
      // negative one).
      const std::size_t steps_at = check.log.find(" steps per cycle");
      if (check.status == 0 && steps_at != std::string::npos) {
        const std::size_t from = check.log.rfind(' ', steps_at - 1) + 1;
        const double steps = std::stod(check.log.substr(from, steps_at - from));
        EXPECT_TRUE(steps >= 1.0 && steps <= shakedown::dem::kMaxStepsPerPeriod)
            << set << ": " << steps << " steps per cycle";
      }
      if (!kLong || check.status != 0) continue;
      const Outcome r = run(
          fmt::format("dem run '{}' --set loading.cycles=1 {} -q -o k.h5", in.scene.string(), set),
          dir, 300);
      expect_documented(r, "dem run " + set);
    }
  }
  EXPECT_GT(keys, 20);
  EXPECT_EQ(tree_of(in.dir), before);
}

// Every model key, and every path key, at every extreme through `model run`.
TEST(HostileKeys, EveryModelAndPathKeyAtItsExtremesIsRefusedOrRuns) {
  const Inputs& in = inputs();
  const fs::path dir = scratch() / "model_keys";
  fs::create_directories(dir);
  const auto before = tree_of(in.dir);
  const toml::table model = toml::parse_file(in.model.string());
  int keys = 0;
  for (const auto& key : shakedown::plasticity::model_file_keys()) {
    if (!is_number_key(key)) continue;
    ++keys;
    for (const std::string& value : extremes(key)) {
      const std::string text = with_key(model, key, value);
      if (text.empty()) continue;
      write_file(dir / "m.toml", text);
      const Outcome r = run("model run m.toml --cycles 3 -q -o m.h5", dir, 120);
      expect_documented(r, fmt::format("model {}.{} = {}", key.table, key.key, value));
    }
  }
  const toml::table path = toml::parse_file(in.path.string());
  for (const auto& key : shakedown::plasticity::path_file_keys()) {
    if (!is_number_key(key)) continue;
    ++keys;
    for (const std::string& value : extremes(key)) {
      write_file(dir / "p.toml", with_key(path, key, value));
      const Outcome r =
          run(fmt::format("model run '{}' --path p.toml -q -o p.h5", in.model.string()), dir, 120);
      expect_documented(r, fmt::format("path {}.{} = {}", key.table, key.key, value));
    }
  }
  EXPECT_GT(keys, 15);
  EXPECT_EQ(tree_of(in.dir), before);
}

// Every fit key at every extreme: parsed (the default suite) or run as a fit (the long one).
TEST(HostileKeys, EveryFitKeyAtItsExtremesIsRefusedOrFits) {
  const Inputs& in = inputs();
  const fs::path dir = scratch() / "fit_keys";
  fs::create_directories(dir);
  for (const char* run_file : {"run_a.h5", "run_b.h5"})
    fs::copy_file(in.dir / run_file, dir / run_file, fs::copy_options::overwrite_existing);
  const toml::table fit = toml::parse_file(in.fit.string());
  const auto before = tree_of(dir);
  int keys = 0;
  for (const auto& key : shakedown::calibration::fit_file_keys()) {
    if (!is_number_key(key)) continue;
    ++keys;
    for (const std::string& value : extremes(key)) {
      const std::string text = with_key(fit, key, value);
      if (text.empty()) continue;
      const std::string what = fmt::format("fit {}.{} = {}", key.table, key.key, value);
      write_file(dir / "f.toml", text);
      if (!kLong) {
        // In-process: accepted, or refused with an Error naming the file; nothing else.
        try {
          (void)shakedown::calibration::load_fit_spec((dir / "f.toml").string());
        } catch (const shakedown::Error& e) {
          EXPECT_NE(std::string(e.what()).find("f.toml"), std::string::npos)
              << what << ": " << e.what();
        } catch (const std::exception& e) {
          ADD_FAILURE() << what << ": " << e.what();
        }
        continue;
      }
      const Outcome r = run("fit f.toml --no-limits -q -o f_report", dir, 300);
      expect_documented(r, what);
    }
  }
  fs::remove(dir / "f.toml");
  for (const char* extra : {"f_report", "f_report.incomplete"}) fs::remove_all(dir / extra);
  EXPECT_GT(keys, 20);
  EXPECT_EQ(tree_of(dir), before);
}

// ---------------------------------------------------------------------------------------
// Damaged HDF5 inputs

/// The HDF5 image of a file written by H5Writer (its digest trailer removed), so that a
/// change made with h5py is read unchecked and must be caught by the readers' range checks.
void strip_digest(const fs::path& file) {
  const std::string bytes = read_bytes(file);
  ASSERT_GT(bytes.size(), 24u);
  ASSERT_EQ(bytes.substr(bytes.size() - 24, 8), "SHKD-FNV");
  write_file(file, bytes.substr(0, bytes.size() - 24));
}

/// Sets `dataset[row]` of HDF5 file `file` to `value` with Debian's h5py.
void set_value(const fs::path& file, const std::string& dataset, int row,
               const std::string& value) {
  const std::string script = fmt::format(
      "import h5py\nwith h5py.File('{}', 'r+') as f:\n    d = f['{}']\n    d[{}] = float('{}')\n",
      file.string(), dataset, row, value);
  write_file(scratch() / "edit.py", script);
  ASSERT_EQ(std::system(("/usr/bin/python3 " + (scratch() / "edit.py").string()).c_str()), 0)
      << script;
}

/// The commands that read a DEM run file, with `{}` for it: compare and fit read all of it,
/// model run --path (`with_path`) its /meta and /history.
std::vector<std::string> run_file_readers(const fs::path& dir, bool with_path) {
  const Inputs& in = inputs();
  std::string fit = read_bytes(in.fit);
  fit.replace(fit.find("runs = [\"run_a.h5\"]\nvalidation = [\"run_b.h5\"]"),
              std::string("runs = [\"run_a.h5\"]\nvalidation = [\"run_b.h5\"]").size(),
              "runs = [\"damaged.h5\"]");
  write_file(dir / "fit_damaged.toml", fit);
  std::vector<std::string> readers = {
      fmt::format("compare {{}} '{}' -q -o cmp_report", in.model.string()),
      "fit fit_damaged.toml --no-limits -q -o fit_report"};
  if (with_path)
    readers.push_back(
        fmt::format("model run '{}' --path {{}} -q -o from_run.h5", in.model.string()));
  return readers;
}

/// Runs every reader on `file` (named damaged.h5): each must refuse it (exit 2) with
/// `reason`, write nothing and leave the file as it was.
void expect_refused_by_every_reader(const fs::path& file, const std::string& reason,
                                    const std::string& what, bool with_path = true) {
  const fs::path dir = file.parent_path();
  const std::string bytes = read_bytes(file);
  for (const std::string& reader : run_file_readers(dir, with_path)) {
    const auto before = tree_of(dir);
    const Outcome r = run(fmt::format(fmt::runtime(reader), "'" + file.string() + "'"), dir, 60);
    expect_documented(r, what + ": " + reader);
    EXPECT_EQ(r.status, 2) << what << ": " << reader << "\n" << r.log;
    EXPECT_NE(r.log.find(reason), std::string::npos) << what << ": " << reader << "\n" << r.log;
    EXPECT_EQ(tree_of(dir), before) << what << ": " << reader;
  }
  EXPECT_EQ(read_bytes(file), bytes);
}

// A run file cut short, or with flipped bytes anywhere, is refused as damaged by every
// reader; a flipped byte in a checkpoint is refused by --resume (it resumed to another
// history in 3 of 8 trials).
TEST(HostileHdf5, TruncatedOrFlippedRunFilesAndCheckpointsAreRefused) {
  const Inputs& in = inputs();
  const fs::path dir = scratch() / "damaged";
  fs::create_directories(dir);
  const std::string bytes = read_bytes(in.run_a);
  std::mt19937_64 random(kLong ? 2 : 1);
  const int trials = kLong ? 24 : 4;
  // Within the HDF5 image: a file cut in its digest trailer holds a whole image, read as
  // one without a digest.
  const std::size_t image = bytes.size() - 24;
  for (int k = 0; k < trials; ++k) {
    const fs::path file = dir / "damaged.h5";
    std::string damaged = bytes;
    const bool cut = k % 2 == 0;
    const std::size_t at = random() % image;
    if (cut)
      damaged.resize(at);
    else
      damaged[at] = static_cast<char>(damaged[at] ^ (1 << (random() % 8)));
    write_file(file, damaged);
    expect_refused_by_every_reader(file, cut ? "" : "damaged",
                                   fmt::format("{} at byte {}", cut ? "cut" : "flipped", at));
  }
  // A checkpoint with a flipped byte: --resume refuses it and keeps it.
  write_file(dir / "scene.toml", std::string(kScene) + "checkpoint_every_cycles = 1\n");
  const Outcome killed = run("dem run scene.toml --set loading.cycles=4 -q -o c.h5", dir, 120,
                             "SHAKEDOWN_KILL_AFTER_CYCLE=2 ");
  ASSERT_EQ(killed.status, 128 + SIGKILL) << killed.log;
  const fs::path checkpoint = dir / "c.checkpoint.h5";
  ASSERT_TRUE(fs::exists(checkpoint));
  const std::string saved = read_bytes(checkpoint);
  for (int k = 0; k < (kLong ? 16 : 3); ++k) {
    std::string damaged = saved;
    const std::size_t at = random() % (saved.size() - 24);
    damaged[at] = static_cast<char>(damaged[at] ^ 0x10);
    write_file(checkpoint, damaged);
    const Outcome r = run("dem run scene.toml --set loading.cycles=4 -q --resume -o c.h5", dir);
    expect_documented(r, fmt::format("checkpoint flipped at {}", at));
    EXPECT_EQ(r.status, 2) << at << "\n" << r.log;
    EXPECT_NE(r.log.find("damaged"), std::string::npos) << at << "\n" << r.log;
    EXPECT_EQ(read_bytes(checkpoint), damaged);
    EXPECT_FALSE(fs::exists(dir / "c.h5"));
  }
}

// A NaN or an out-of-range value in a column that compare, fit and the path reader use:
// refused with the column named (a NaN in /cycles/dgamma_dN dropped the measure and the
// misfit fell; sliding_fraction_max = -5 flipped the regime).
TEST(HostileHdf5, NanAndOutOfRangeColumnsAreRefusedColumnByColumn) {
  const Inputs& in = inputs();
  const fs::path dir = scratch() / "columns";
  fs::create_directories(dir);
  struct Edit {
    std::string dataset, value;
  };
  std::vector<Edit> edits = {{"/cycles/dgamma_dN", "nan"},
                             {"/cycles/sliding_fraction_max", "-5"},
                             {"/cycles/sliding_fraction_max", "1.5"},
                             {"/cycles/resilient_strain", "-1e-3"},
                             {"/cycles/gamma", "inf"},
                             {"/history/sigma2", "-1"},
                             {"/history/t", "nan"}};
  if (kLong)
    edits.insert(edits.end(), {{"/cycles/loop_dissipation", "nan"},
                               {"/cycles/Lambda", "inf"},
                               {"/cycles/t_end", "-1"},
                               {"/cycles/cycle", "7"},
                               {"/cycles/eps_v", "-inf"},
                               {"/history/gamma", "nan"},
                               {"/history/sigma1", "0"}});
  for (const Edit& e : edits) {
    const fs::path file = dir / "damaged.h5";
    fs::copy_file(in.run_a, file, fs::copy_options::overwrite_existing);
    strip_digest(file);
    const int row = e.dataset.starts_with("/history") ? 3 : 1;
    set_value(file, e.dataset, row, e.value);
    const std::string column = e.dataset.substr(e.dataset.rfind('/') + 1);
    // model run --path reads /meta and /history only.
    expect_refused_by_every_reader(file, column, e.dataset + " = " + e.value,
                                   e.dataset.starts_with("/history"));
  }
}

// ---------------------------------------------------------------------------------------
// Data-loss attempts on every command that writes

// -o naming an input, a folder that holds inputs, the user's own folder or the working
// folder: refused (exit 2) before any work, and not one byte of the folder changes.
TEST(HostileOutputs, EveryCommandThatWritesRefusesToDestroyAnything) {
  const Inputs& in = inputs();
  const fs::path mine = scratch() / "mine";
  fs::create_directories(mine);
  write_file(mine / "notes.txt", "mine");
  const std::string s = "scene.toml", m = "model.toml", f = "fit.toml", a = "run_a.h5";
  const std::string u = mine.string();
  const std::vector<std::string> commands = {
      "dem run " + s + " -q -o " + s,
      "dem run " + s + " -q --csv -o scene_cycles.h5 --set grains.count=30",
      "dem prepare " + s + " -q -o " + s,
      "dem sweep " + s + " --amplitudes 0.1 -q -o " + s,
      "dem converge " + s + " --amplitude 0.1 -q -o " + s,
      "model run " + m + " -q -o " + m,
      "model run " + m + " --path path.toml -q -o path.toml",
      "model limits " + m + " -q -o " + m,
      "model accuracy " + m + " --quick -o " + m,
      "model accuracy " + m + " --quick -o " + u,
      "model accuracy " + m + " --quick -o .",
      "fit " + f + " --no-limits -q -o .",
      "fit " + f + " --no-limits -q -o " + u,
      "fit " + f + " --no-limits -q -o " + f,
      "compare " + a + " " + m + " -q -o .",
      "compare " + a + " " + m + " -q -o \"$PWD\"",
      "compare " + a + " " + m + " -q -o " + u,
      "compare " + a + " " + m + " -q -o " + a,
      "calibrate --quick -q --settings '" + (kExamples / "demo.toml").string() + "' -o " + u,
      "calibrate --quick -q --settings '" + (kExamples / "demo.toml").string() + "' -o .",
  };
  // A scene named like the run's CSV table (dem run -o X.h5 --csv writes X_cycles.csv).
  write_file(in.dir / "scene_cycles_cycles.csv", kScene);
  const auto before = tree_of(in.dir);
  const auto before_mine = tree_of(mine);
  for (std::string command : commands) {
    if (command.find("scene_cycles.h5") != std::string::npos)
      command = "dem run scene_cycles_cycles.csv -q --csv -o scene_cycles.h5";
    const Outcome r = run(command, in.dir, 60);
    expect_documented(r, command);
    EXPECT_EQ(r.status, 2) << command << "\n" << r.log;
    EXPECT_EQ(tree_of(in.dir), before) << command;
    EXPECT_EQ(tree_of(mine), before_mine) << command;
  }
  fs::remove(in.dir / "scene_cycles_cycles.csv");
}

// A write that fails part-way (`ulimit -f`: the file-size limit a full disk gives) is an
// error naming the file, exit 2, and the complete earlier output of every command that
// writes is left exactly as it was (model accuracy left a truncated SVG and exit 0).
TEST(HostileOutputs, AWriteThatFailsNeverReplacesACompleteEarlierOutput) {
  const Inputs& in = inputs();
  const fs::path dir = scratch() / "full_disk";
  fs::create_directories(dir);
  for (const fs::path& f : {in.scene, in.model, in.fit, in.run_a, in.run_b, in.path})
    fs::copy_file(f, dir / f.filename(), fs::copy_options::overwrite_existing);
  struct Case {
    std::string command, output;
    int limit_kib;
  };
  std::vector<Case> cases = {
      {"dem run scene.toml -q --csv -o out.h5", "out.h5", 40},
      {"model run model.toml -q --csv -o m.h5", "m.h5", 16},
      {"model accuracy model.toml --quick -o acc", "acc", 8},
      {"compare run_a.h5 model.toml -q -o cmp", "cmp", 8},
  };
  if (kLong) cases.push_back({"fit fit.toml --no-limits -q -o fit_report", "fit_report", 8});
  for (const Case& c : cases) {
    const Outcome first = run(c.command, dir, 300);
    ASSERT_EQ(first.status, 0) << c.command << "\n" << first.log;
    const auto complete = tree_of(dir);
    const Outcome failed = run(c.command, dir, 300, fmt::format("ulimit -f {} && ", c.limit_kib));
    expect_documented(failed, c.command + " under ulimit -f");
    EXPECT_EQ(failed.status, 2) << c.command << "\n" << failed.log;
    EXPECT_EQ(tree_of(dir), complete) << c.command;
  }
}

// ---------------------------------------------------------------------------------------
// Signals at random points

/// /cycles and /history of run file `file`, as bytes (the bit-identity check).
std::string tables_of(const fs::path& file) {
  const shakedown::io::H5Reader in(file.string());
  std::string bits;
  for (const char* group : {"/cycles", "/history"}) {
    const shakedown::Table t = in.read_table(group);
    for (const auto& column : t.columns()) {
      const std::vector<double>& v = t.values(column.name);
      bits += column.name;
      bits.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
    }
  }
  return bits;
}

// SIGINT, SIGTERM, SIGHUP or SIGKILL at a random moment of a DEM run, then --resume until
// it finishes: the result is bit-identical to a run never stopped, the status after a
// signal is 130 (SIGKILL: killed), and no signal leaves a file under its final name that
// is not complete.
TEST(HostileSignals, ARunStoppedAtRandomPointsResumesBitIdentically) {
  const fs::path dir = scratch() / "signals";
  fs::create_directories(dir);
  write_file(dir / "scene.toml",
             "[grains]\ncount = 30\n[loading]\namplitude = 0.1\ncycles = 6\n[output]\n"
             "samples_per_cycle = 10\ncheckpoint_every_cycles = 1\n");
  const auto started = std::chrono::steady_clock::now();
  ASSERT_EQ(run("dem run scene.toml -q -o reference.h5", dir).status, 0);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const std::string reference = tables_of(dir / "reference.h5");
  std::mt19937_64 random(kLong ? 20 : 10);
  const int signals[] = {SIGINT, SIGTERM, SIGHUP, SIGKILL};
  for (int trial = 0; trial < (kLong ? 16 : 4); ++trial) {
    for (const char* leftover : {"x.h5", "x.checkpoint.h5", "x.incomplete.h5"})
      fs::remove(dir / leftover);
    const int signal = signals[trial % 4];  // each of the four, at random moments
    const double at = std::uniform_real_distribution<double>(0.0, 1.1 * seconds)(random);
    const std::string what = fmt::format("trial {}: signal {} after {:.3f} s", trial, signal, at);
    const pid_t pid =
        spawn_command(fmt::format("{} dem run '{}' -q -o '{}'", kBinary,
                                  (dir / "scene.toml").string(), (dir / "x.h5").string()),
                      scratch() / "signal.log");
    // Counted from the output's lock, taken after the handlers are set: a signal before
    // main() has set them ends any program by the signal's default action.
    for (int k = 0; k < 5000 && !fs::exists(dir / "x.h5.lock"); ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::this_thread::sleep_for(std::chrono::duration<double>(at));
    ::kill(pid, signal);
    const int status = wait_for(pid);
    EXPECT_TRUE(status == 0 || status == (signal == SIGKILL ? 128 + SIGKILL : 130))
        << what << ": exit " << status << "\n"
        << read_bytes(scratch() / "signal.log");
    for (int again = 0; again < 3 && !(fs::exists(dir / "x.h5") && status == 0); ++again) {
      const Outcome resumed = run("dem run scene.toml -q --resume -o x.h5", dir);
      expect_documented(resumed, what + ": --resume");
      if (resumed.status == 0) break;
    }
    ASSERT_TRUE(fs::exists(dir / "x.h5")) << what;
    EXPECT_EQ(tables_of(dir / "x.h5"), reference) << what;
  }
}

}  // namespace
