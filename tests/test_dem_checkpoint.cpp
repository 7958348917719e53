// Checkpoints and --resume (dem/io/checkpoint.hpp): a run stopped after a checkpoint and
// resumed gives the same /history, /cycles and final state, bit for bit, as a run that
// never stopped; in process (both integrators, two threads) and through the program
// killed with SIGKILL (dem run and dem sweep). Small samples (40 disks), a few cycles, a
// small skin so that the neighbour list is rebuilt many times after the checkpoint.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using namespace shakedown;
using namespace shakedown::dem;
using shakedown::testing_support::same_bits;
using shakedown::testing_support::same_state;

namespace {

fs::path scratch() {
  static const fs::path dir =
      shakedown::testing_support::make_scratch_folder("shakedown_checkpoint");
  return dir;
}

/// A scene whose disks move (Δσ = 0.5) with a small skin: the list is rebuilt often.
Scene moving_scene(IntegratorKind integrator, int threads) {
  Scene s;
  s.source = "checkpoint.toml";
  s.grains.count = 40;
  s.grains.seed = 5;
  s.loading.amplitude = 0.5;
  s.loading.period = 400.0;
  s.loading.cycles = 6;
  s.integration.integrator = integrator;
  s.integration.threads = threads;
  s.integration.skin = 0.01;
  s.output.samples_per_cycle = 10;
  s.output.snapshot_every_cycles = 1;
  validate(s);
  return s;
}

const Packing& packing_of(const Scene& s) {
  static std::map<std::string, Packing> packings;
  const std::string key = to_toml(s);
  auto it = packings.find(key);
  if (it == packings.end()) it = packings.emplace(key, prepare_sample(s)).first;
  return it->second;
}

void expect_same_table(const Table& a, const Table& b) {
  ASSERT_EQ(a.columns().size(), b.columns().size());
  ASSERT_EQ(a.rows(), b.rows()) << a.name();
  for (std::size_t c = 0; c < a.columns().size(); ++c)
    EXPECT_TRUE(same_bits(a.columns()[c].values, b.columns()[c].values))
        << a.name() << "/" << a.columns()[c].name << " differs";
}

struct Stopped {
  RunCheckpoint checkpoint;  ///< as read back from its file
  RunResult result;          ///< of the run that stopped
};

/// Runs `s` with a checkpoint every 2 cycles and stops it in the cycle after the first
/// checkpoint (as a kill would); returns that checkpoint, written and read back.
Stopped stop_after_first_checkpoint(const Scene& s, const std::string& name) {
  const std::string path = (scratch() / (name + ".checkpoint.h5")).string();
  std::atomic<bool> stop{false};
  System system = system_from_packing(s, packing_of(s));
  RunOptions options;
  options.checkpoint_every = 2;
  options.interrupt = &stop;
  options.checkpoint = [&](const RunCheckpoint& c) {
    if (stop) return;
    write_checkpoint(path, s, c);
    stop = true;
  };
  Stopped out;
  out.result = run_cyclic_test(system, s, options);
  out.checkpoint = read_checkpoint(path, s);
  return out;
}

}  // namespace

class ResumeInProcess : public ::testing::TestWithParam<std::tuple<IntegratorKind, int>> {};

TEST_P(ResumeInProcess, GivesTheUninterruptedRunBitForBit) {
  const auto [integrator, threads] = GetParam();
  const Scene s = moving_scene(integrator, threads);
  System whole = system_from_packing(s, packing_of(s));
  const RunResult reference = run_cyclic_test(whole, s);
  ASSERT_TRUE(reference.complete) << reference.status;

  const std::string name = fmt::format("inproc_{}_{}", static_cast<int>(integrator), threads);
  Stopped stopped = stop_after_first_checkpoint(s, name);
  ASSERT_EQ(stopped.result.status, "interrupted at cycle 3");
  ASSERT_EQ(stopped.checkpoint.cycles_done, 2);
  const std::int64_t builds_at_checkpoint = stopped.checkpoint.system.counters.list_builds;

  System resumed(s, stopped.checkpoint.system);
  RunOptions options;
  options.resume = &stopped.checkpoint;
  const RunResult continued = run_cyclic_test(resumed, s, options);
  ASSERT_TRUE(continued.complete) << continued.status;
  EXPECT_EQ(continued.cycles_done, 6);
  expect_same_table(continued.cycles, reference.cycles);
  expect_same_table(continued.history, reference.history);
  ASSERT_EQ(continued.snapshots.size(), reference.snapshots.size());
  for (std::size_t k = 0; k < reference.snapshots.size(); ++k) {
    EXPECT_TRUE(same_bits(continued.snapshots[k].x, reference.snapshots[k].x));
    EXPECT_TRUE(same_bits(continued.snapshots[k].contact_fx, reference.snapshots[k].contact_fx));
  }
  EXPECT_TRUE(same_state(resumed.state(), whole.state()));
  // The part after the checkpoint crossed several neighbour-list rebuilds.
  EXPECT_GE(resumed.counters().list_builds - builds_at_checkpoint, 3);
  EXPECT_EQ(resumed.counters().list_builds, whole.counters().list_builds);
}

/// "verlet_1_threads", "gear5_2_threads", …
std::string integrator_and_threads(
    const ::testing::TestParamInfo<std::tuple<IntegratorKind, int>>& info) {
  const bool gear = std::get<0>(info.param) == IntegratorKind::gear5;
  return fmt::format("{}_{}_threads", gear ? "gear5" : "verlet", std::get<1>(info.param));
}

INSTANTIATE_TEST_SUITE_P(Integrators, ResumeInProcess,
                         ::testing::Values(std::tuple{IntegratorKind::velocity_verlet, 1},
                                           std::tuple{IntegratorKind::gear5, 1},
                                           std::tuple{IntegratorKind::gear5, 2}),
                         integrator_and_threads);

// The comparison above sees a missing piece of state: Gear's trapezoidal spring update
// needs the last tangential velocity of each pair, and without it (what restore_springs
// gives a packing) the resumed run departs from the uninterrupted one.
TEST(ResumeInProcess, WithoutTheLastTangentialVelocitiesTheRunDiffers) {
  const Scene s = moving_scene(IntegratorKind::gear5, 1);
  System whole = system_from_packing(s, packing_of(s));
  const RunResult reference = run_cyclic_test(whole, s);
  Stopped stopped = stop_after_first_checkpoint(s, "no_vt");
  std::fill(stopped.checkpoint.system.pairs.vt_last.begin(),
            stopped.checkpoint.system.pairs.vt_last.end(), 0.0);
  System resumed(s, stopped.checkpoint.system);
  RunOptions options;
  options.resume = &stopped.checkpoint;
  const RunResult continued = run_cyclic_test(resumed, s, options);
  EXPECT_FALSE(same_bits(continued.cycles.values("gamma"), reference.cycles.values("gamma")));
  EXPECT_FALSE(same_state(resumed.state(), whole.state()));
}

TEST(Checkpoint, RefusesAnotherScene) {
  const Scene s = moving_scene(IntegratorKind::velocity_verlet, 1);
  const Stopped stopped = stop_after_first_checkpoint(s, "other_scene");
  const std::string path = (scratch() / "other_scene.checkpoint.h5").string();
  Scene other = s;
  other.loading.amplitude = 0.25;
  try {
    (void)read_checkpoint(path, other);
    ADD_FAILURE() << "a checkpoint of another scene was accepted";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("loading.amplitude = 0.5"), std::string::npos) << what;
    EXPECT_NE(what.find("loading.amplitude = 0.25"), std::string::npos) << what;
  }
  // The checkpoint interval is not part of what must agree.
  Scene every_cycle = s;
  every_cycle.output.checkpoint_every_cycles = 1;
  EXPECT_NO_THROW((void)read_checkpoint(path, every_cycle));
  EXPECT_EQ(checkpoint_path("dir/run.h5"), "dir/run.checkpoint.h5");
}

// A checkpoint whose bytes changed after it was written is refused with the reason, wherever
// the change is: without a digest a flipped byte in a state array resumed silently to another
// history. One without digests is refused too (it cannot be told from a damaged one).
TEST(Checkpoint, ChangedBytesAreRefusedNamingTheDigest) {
  const Scene s = moving_scene(IntegratorKind::velocity_verlet, 1);
  (void)stop_after_first_checkpoint(s, "flipped");
  const std::string path = (scratch() / "flipped.checkpoint.h5").string();
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    bytes = text.str();
  }
  const std::size_t image = bytes.size() - 24;  // the digest trailer (io::H5Writer)
  const std::string copy = (scratch() / "flipped_copy.checkpoint.h5").string();
  for (std::size_t k = 0; k < 8; ++k) {
    std::string damaged = bytes;
    const std::size_t at = (k * 104729 + 977) % image;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x10);
    std::ofstream(copy, std::ios::binary | std::ios::trunc) << damaged;
    try {
      (void)read_checkpoint(copy, s);
      ADD_FAILURE() << "a checkpoint with byte " << at << " flipped was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("the file is damaged"), std::string::npos) << e.what();
    }
  }
  std::ofstream(copy, std::ios::binary | std::ios::trunc) << bytes.substr(0, image);
  try {
    (void)read_checkpoint(copy, s);
    ADD_FAILURE() << "a checkpoint without its digest was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("carries no digest"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW((void)read_checkpoint(path, s));
}

// ---- Through the program, killed with SIGKILL --------------------------------------------

namespace {

std::string shakedown_binary() {
  return std::string(SHAKEDOWN_BINARY_DIR) + "/shakedown";
}

/// Runs a shell command; returns its exit status (128 + signal if killed) and output.
int run_command(const std::string& command, std::string* output = nullptr) {
  return shakedown::testing_support::run_command(command, scratch() / "command.log", output);
}

const std::string kSceneText = R"(
[grains]
count = 40
seed = 5
[loading]
amplitude = 0.5
period = 400
cycles = 5
[integration]
skin = 0.01
integrator = "gear5"
[output]
samples_per_cycle = 10
checkpoint_every_cycles = 2
)";

fs::path scene_file() {
  const fs::path path = scratch() / "resume.toml";
  if (!fs::exists(path)) std::ofstream(path) << kSceneText;
  return path;
}

std::string bytes_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void expect_same_run_files(const fs::path& a, const fs::path& b) {
  io::H5Reader ra(a.string()), rb(b.string());
  expect_same_table(ra.read_table("/cycles"), rb.read_table("/cycles"));
  expect_same_table(ra.read_table("/history"), rb.read_table("/history"));
  EXPECT_EQ(ra.read_int_attribute("/meta", "complete"), 1);
  EXPECT_EQ(rb.read_int_attribute("/meta", "complete"), 1);
}

}  // namespace

TEST(ResumeProgram, KilledRunResumesToTheUninterruptedFile) {
  const std::string bin = shakedown_binary(), scene = scene_file().string();
  const fs::path whole = scratch() / "whole.h5", killed = scratch() / "killed.h5";
  std::string log;
  ASSERT_EQ(run_command(bin + " dem run -q " + scene + " -o " + whole.string(), &log), 0) << log;
  EXPECT_FALSE(fs::exists(checkpoint_path(whole.string()))) << "a finished run keeps no checkpoint";

  // Killed after cycle 3: the checkpoint of cycle 2 is there, no file under the final name.
  const int killed_status = run_command(
      "SHAKEDOWN_KILL_AFTER_CYCLE=3 " + bin + " dem run -q " + scene + " -o " + killed.string(),
      &log);
  EXPECT_EQ(killed_status, 128 + SIGKILL) << log;
  ASSERT_TRUE(fs::exists(checkpoint_path(killed.string()))) << log;
  EXPECT_FALSE(fs::exists(killed));

  // A different scene (by --set) is refused, exit 2, nothing written.
  EXPECT_EQ(run_command(bin + " dem run -q " + scene + " --set loading.period=500 --resume -o " +
                            killed.string(),
                        &log),
            2)
      << log;
  EXPECT_NE(log.find("loading.period = 400"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(killed));

  // A different checkpoint interval is fine.
  ASSERT_EQ(
      run_command(
          bin + " dem run " + scene + " --resume --checkpoint-every 1 -o " + killed.string(), &log),
      0)
      << log;
  EXPECT_NE(log.find("resuming"), std::string::npos) << log;
  EXPECT_NE(log.find("after cycle 2 of 5"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(checkpoint_path(killed.string())));
  expect_same_run_files(killed, whole);

  // Resuming a finished run does nothing.
  const std::string before = bytes_of(killed);
  ASSERT_EQ(run_command(bin + " dem run -q " + scene + " --resume -o " + killed.string(), &log), 0)
      << log;
  EXPECT_NE(log.find("nothing to do"), std::string::npos) << log;
  EXPECT_EQ(bytes_of(killed), before);
}

TEST(ResumeProgram, SweepSkipsFinishedRunsAndResumesInterruptedOnes) {
  const std::string bin = shakedown_binary(), scene = scene_file().string();
  const fs::path whole = scratch() / "sweep_whole", killed = scratch() / "sweep_killed";
  const std::string amplitudes = " --amplitudes 0.5,0.3 -j 1 ";
  std::string log;
  ASSERT_EQ(run_command(bin + " dem sweep -q " + scene + amplitudes + "-o " + whole.string(), &log),
            0)
      << log;

  // Killed in the first run after cycle 3: it has a checkpoint (cycle 2), the second run
  // never started.
  EXPECT_EQ(run_command("SHAKEDOWN_KILL_AFTER_CYCLE=3 " + bin + " dem sweep -q " + scene +
                            amplitudes + "-o " + killed.string(),
                        &log),
            128 + SIGKILL)
      << log;
  ASSERT_TRUE(fs::exists(killed / "dem_amp_0.5.checkpoint.h5")) << log;
  EXPECT_FALSE(fs::exists(killed / "dem_amp_0.5.h5"));
  EXPECT_FALSE(fs::exists(killed / "dem_amp_0.3.h5"));
  // The second run finished meanwhile (here: copied from the uninterrupted sweep): the
  // resumed sweep must leave it as it is, continue the first and prepare no sample.
  fs::copy_file(whole / "dem_amp_0.3.h5", killed / "dem_amp_0.3.h5");
  const std::string finished = bytes_of(killed / "dem_amp_0.3.h5");
  ASSERT_EQ(run_command(bin + " dem sweep " + scene + amplitudes + "--resume -o " + killed.string(),
                        &log),
            0)
      << log;
  EXPECT_NE(log.find("dem_amp_0.5.h5 resumed after cycle 2"), std::string::npos) << log;
  EXPECT_NE(log.find("dem_amp_0.3.h5 is a finished run; skipped"), std::string::npos) << log;
  EXPECT_EQ(log.find("preparing"), std::string::npos) << log;
  EXPECT_EQ(bytes_of(killed / "dem_amp_0.3.h5"), finished);
  for (const char* run : {"dem_amp_0.5.h5", "dem_amp_0.3.h5"}) {
    SCOPED_TRACE(run);
    expect_same_run_files(killed / run, whole / run);
    EXPECT_FALSE(fs::exists(checkpoint_path((killed / run).string())));
  }
  EXPECT_EQ(bytes_of(killed / "sweep_summary.csv"), bytes_of(whole / "sweep_summary.csv"));
}
