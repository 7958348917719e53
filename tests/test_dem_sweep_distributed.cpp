// A sweep made in slices — shards of a job array run one after the other, then merged
// (`dem sweep --shard i/n`, `--merge`), and MPI ranks handing out runs (`mpirun -n 2 … dem
// sweep`) — gives the same run files (/cycles and /history bit for bit) and the same
// sweep_summary.csv, sweep_ensemble.csv and sweep_limits.csv, byte for byte, as the sweep in one
// process: a run depends only on its scene and its sample, never on who made it. Small samples (40
// disks), 4 cycles, two seeds × two amplitudes. The same for a refined sweep, whose rounds are
// planned from the files of the rounds before them: the same design, every file the same.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <bit>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/hdf5_io.hpp"
#include "common/table.hpp"
#include "dem/io/checkpoint.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using namespace shakedown;

namespace {

fs::path scratch() {
  static const fs::path dir =
      shakedown::testing_support::make_scratch_folder("shakedown_sweep_dist");
  return dir;
}

std::string shakedown_binary() {
  return (fs::path(SHAKEDOWN_BINARY_DIR) / "shakedown").string();
}

/// Runs a shell command; returns its exit status (128 + signal if killed) and output.
int run_command(const std::string& command, std::string* output = nullptr) {
  return shakedown::testing_support::run_command(command, scratch() / "command.log", output);
}

std::string bytes_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::string kSceneText = R"(
[grains]
count = 40
[loading]
amplitude = 0.5
period = 400
cycles = 4
[integration]
skin = 0.01
[output]
samples_per_cycle = 10
checkpoint_every_cycles = 2
)";

fs::path scene_file() {
  const fs::path path = scratch() / "sweep.toml";
  if (!fs::exists(path)) std::ofstream(path) << kSceneText;
  return path;
}

/// The sweep's arguments after the scene: seeds 1 and 2, Δσ 0.5 and 0.2 (runs k = 0 … 3 in
/// seed-major order: (1, 0.5), (1, 0.2), (2, 0.5), (2, 0.2)).
const std::string kSweep = " --seeds 1-2 --amplitudes 0.5,0.2 -q ";
const char* const kRuns[] = {"seed_1/dem_amp_0.5.h5", "seed_1/dem_amp_0.2.h5",
                             "seed_2/dem_amp_0.5.h5", "seed_2/dem_amp_0.2.h5"};

void expect_same_table(const Table& a, const Table& b) {
  ASSERT_EQ(a.columns().size(), b.columns().size());
  ASSERT_EQ(a.rows(), b.rows()) << a.name();
  for (std::size_t c = 0; c < a.columns().size(); ++c) {
    const auto &x = a.columns()[c].values, &y = b.columns()[c].values;
    EXPECT_TRUE(x.size() == y.size() &&
                (x.empty() || std::memcmp(x.data(), y.data(), x.size() * sizeof(double)) == 0))
        << a.name() << "/" << a.columns()[c].name << " differs";
  }
}

void expect_same_sweep(const fs::path& made, const fs::path& whole) {
  for (const char* run : kRuns) {
    SCOPED_TRACE(run);
    ASSERT_TRUE(fs::exists(made / run));
    io::H5Reader a((made / run).string()), b((whole / run).string());
    expect_same_table(a.read_table("/cycles"), b.read_table("/cycles"));
    expect_same_table(a.read_table("/history"), b.read_table("/history"));
    EXPECT_FALSE(fs::exists(dem::checkpoint_path((made / run).string())));
  }
  for (const char* table : {"sweep_summary.csv", "sweep_ensemble.csv", "sweep_limits.csv"}) {
    SCOPED_TRACE(table);
    ASSERT_TRUE(fs::exists(made / table));
    EXPECT_EQ(bytes_of(made / table), bytes_of(whole / table));
  }
  for (const char* seed : {"seed_1", "seed_2"})
    EXPECT_TRUE(fs::exists(made / seed / "packing.h5")) << seed;
}

/// Every run file of a refined sweep (those sweep_design.csv names) and every table: the same
/// as in `whole`.
void expect_same_refined_sweep(const fs::path& made, const fs::path& whole) {
  std::ifstream design(whole / "sweep_design.csv");
  std::string line;
  std::getline(design, line);  // the header
  int runs = 0;
  while (std::getline(design, line)) {
    // run,round,seed,amplitude,file,reason
    std::stringstream fields(line);
    std::string field, file;
    for (int i = 0; i < 5 && std::getline(fields, field, ','); ++i) file = field;
    SCOPED_TRACE(file);
    ASSERT_TRUE(fs::exists(made / file));
    io::H5Reader a((made / file).string()), b((whole / file).string());
    expect_same_table(a.read_table("/cycles"), b.read_table("/cycles"));
    expect_same_table(a.read_table("/history"), b.read_table("/history"));
    ++runs;
  }
  EXPECT_GT(runs, 4) << "the refinement added runs to the 4 of the first pass";
  for (const char* table : {"sweep_summary.csv", "sweep_ensemble.csv", "sweep_limits.csv",
                            "sweep_design.csv", "sweep_refinement.json"}) {
    SCOPED_TRACE(table);
    ASSERT_TRUE(fs::exists(made / table));
    EXPECT_EQ(bytes_of(made / table), bytes_of(whole / table));
  }
}

/// The refinement after the first pass: to a factor 1.5, at most 10 runs in all.
const std::string kRefine = " --refine 1.5 --refine-runs 10 ";

/// The refined sweep in one process at -j 1, made once for every test here.
const fs::path& whole_refined_sweep() {
  static const fs::path whole = [] {
    const fs::path dir = scratch() / "whole_refined";
    std::string log;
    const int status = run_command(shakedown_binary() + " dem sweep " + scene_file().string() +
                                       kSweep + kRefine + "-j 1 -o " + dir.string(),
                                   &log);
    EXPECT_EQ(status, 0) << log;
    EXPECT_NE(log.find("refinement round 1"), std::string::npos) << log;
    return dir;
  }();
  return whole;
}

/// The sweep in one process, made once for every test here.
const fs::path& whole_sweep() {
  static const fs::path whole = [] {
    const fs::path dir = scratch() / "whole";
    std::string log;
    const int status = run_command(shakedown_binary() + " dem sweep " + scene_file().string() +
                                       kSweep + "-j 1 -o " + dir.string(),
                                   &log);
    EXPECT_EQ(status, 0) << log;
    return dir;
  }();
  return whole;
}

}  // namespace

TEST(SweepShards, MergedShardsEqualTheWholeSweep) {
  const fs::path& whole = whole_sweep();
  const fs::path sharded = scratch() / "sharded";
  const std::string sweep = shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                            "-j 1 -o " + sharded.string();
  std::string log;
  // Three shards of four runs: shard 0 holds runs 0 and 3 (both seeds), 1 and 2 one run each.
  for (const char* shard : {"0/3", "2/3"}) {
    ASSERT_EQ(run_command(sweep + " --shard " + shard, &log), 0) << log;
    EXPECT_NE(log.find("--merge"), std::string::npos) << log;
  }
  EXPECT_TRUE(fs::exists(sharded / kRuns[0]));
  EXPECT_FALSE(fs::exists(sharded / kRuns[1]));
  EXPECT_TRUE(fs::exists(sharded / kRuns[2]));
  EXPECT_TRUE(fs::exists(sharded / kRuns[3]));
  EXPECT_FALSE(fs::exists(sharded / "sweep_summary.csv")) << "a shard writes no summary";

  // A merge before every shard is done names the missing run, exit 2, writes nothing.
  EXPECT_EQ(run_command(sweep + " --merge", &log), 2) << log;
  EXPECT_NE(log.find("1 of 4 runs are not finished"), std::string::npos) << log;
  EXPECT_NE(log.find("dem_amp_0.2.h5 (run 1)"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(sharded / "sweep_summary.csv"));

  ASSERT_EQ(run_command(sweep + " --shard 1/3", &log), 0) << log;
  ASSERT_EQ(run_command(sweep + " --merge", &log), 0) << log;
  expect_same_sweep(sharded, whole);
}

TEST(SweepRefined, TwoJobsEqualOne) {
  const fs::path made = scratch() / "refined_j2";
  std::string log;
  ASSERT_EQ(run_command(shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                            kRefine + "-j 2 -o " + made.string(),
                        &log),
            0)
      << log;
  expect_same_refined_sweep(made, whole_refined_sweep());
}

TEST(SweepRefined, ShardsRunAgainWithResumeThenMergedEqualTheWholeSweep) {
  const fs::path sharded = scratch() / "refined_sharded";
  const std::string sweep = shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                            kRefine + "-j 1 -o " + sharded.string();
  std::string log;
  // A shard makes its slice of a round and goes on only once the round is finished: the
  // array is run again with --resume until the merge finds every round finished.
  int passes = 0;
  for (; passes < 6; ++passes) {
    for (const char* shard : {"0/2", "1/2"})
      ASSERT_EQ(run_command(sweep + " --shard " + shard + (passes > 0 ? " --resume" : ""), &log), 0)
          << log;
    if (run_command(sweep + " --merge", &log) == 0) break;
    EXPECT_NE(log.find("are not finished"), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(sharded / "sweep_summary.csv")) << "a failed merge writes nothing";
  }
  EXPECT_GE(passes, 1) << "the refinement's rounds needed the shards again: " << log;
  EXPECT_LT(passes, 6) << log;
  expect_same_refined_sweep(sharded, whole_refined_sweep());
}

TEST(SweepRefined, AKilledRefinedSweepResumesToTheSameDesign) {
  const fs::path made = scratch() / "refined_killed";
  const std::string sweep = shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                            kRefine + "-j 1 -o " + made.string();
  std::string log;
  EXPECT_NE(run_command("SHAKEDOWN_KILL_AFTER_CYCLE=3 " + sweep, &log), 0) << log;
  EXPECT_FALSE(fs::exists(made / "sweep_design.csv"));
  ASSERT_EQ(run_command(sweep + " --resume", &log), 0) << log;
  EXPECT_NE(log.find("resumed after cycle 2"), std::string::npos) << log;
  expect_same_refined_sweep(made, whole_refined_sweep());
}

TEST(SweepRefined, RefinementNeedsAnEnsembleAndItsOptionsNeedRefine) {
  const std::string sweep =
      shakedown_binary() + " dem sweep " + scene_file().string() + " --amplitudes 0.5,0.2 -q ";
  const fs::path out = scratch() / "bad_refine";
  std::string log;
  EXPECT_EQ(run_command(sweep + "--refine 1.5 -o " + out.string(), &log), 2) << log;
  EXPECT_NE(log.find("needs one: give --seeds"), std::string::npos) << log;
  EXPECT_EQ(run_command(sweep + "--seeds 1-2 --refine-runs 9 -o " + out.string(), &log), 2) << log;
  EXPECT_NE(log.find("need --refine RATIO"), std::string::npos) << log;
  EXPECT_EQ(run_command(sweep + "--seeds 1-2 --refine 1 -o " + out.string(), &log), 2) << log;
  EXPECT_NE(log.find("--refine"), std::string::npos) << log;
  EXPECT_EQ(run_command(sweep + "--seeds 1-2 --refine 2 --refine-onsets ratchet -o " + out.string(),
                        &log),
            2)
      << log;
  EXPECT_NE(log.find("'ratchet' is not an onset"), std::string::npos) << log;
  EXPECT_EQ(run_command(sweep + "--seeds 1-2 --refine 2 --refine-runs 3 -o " + out.string(), &log),
            2)
      << log;
  EXPECT_NE(log.find("fewer than the first pass's 4 runs"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out)) << "nothing is written";
}

TEST(SweepRefined, AReplayWithOtherOptionsIsRefusedNamingThem) {
  const fs::path& whole = whole_refined_sweep();
  const std::string sweep = shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                            "-j 1 -o " + whole.string();
  const std::string summary = bytes_of(whole / "sweep_summary.csv");
  std::string log;
  EXPECT_EQ(run_command(sweep + " --merge", &log), 2) << log;
  EXPECT_NE(log.find("this sweep was refined; give its --refine options again"), std::string::npos)
      << log;
  EXPECT_EQ(run_command(sweep + " --refine 1.5 --refine-runs 12 --resume", &log), 2) << log;
  EXPECT_NE(log.find("max_runs = 10"), std::string::npos) << log;
  EXPECT_NE(log.find("max_runs = 12"), std::string::npos) << log;
  EXPECT_EQ(bytes_of(whole / "sweep_summary.csv"), summary) << "nothing is rewritten";
  // With the same options the merge replays the rounds and writes the same tables.
  ASSERT_EQ(run_command(sweep + kRefine + " --merge", &log), 0) << log;
  EXPECT_EQ(bytes_of(whole / "sweep_summary.csv"), summary);
}

TEST(SweepShards, BadShardValuesAreRefused) {
  const std::string sweep = shakedown_binary() + " dem sweep " + scene_file().string() + kSweep;
  for (const char* shard : {"3/3", "-1/2", "1/0", "a/b", "1", "1/2/3", "0/100001", "' '"}) {
    SCOPED_TRACE(shard);
    const fs::path out = scratch() / "bad_shard";
    std::string log;
    EXPECT_EQ(run_command(sweep + "--shard " + shard + " -o " + out.string(), &log), 2) << log;
    EXPECT_NE(log.find("--shard"), std::string::npos) << log;
    EXPECT_NE(log.find("0 <= i < n <= 100000"), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(out)) << "nothing is written";
  }
  std::string log;
  EXPECT_EQ(
      run_command(sweep + "--shard 0/2 --merge -o " + (scratch() / "bad_shard").string(), &log), 2)
      << log;
  EXPECT_NE(log.find("give one of the two"), std::string::npos) << log;
}

#ifdef SHAKEDOWN_MPIEXEC
namespace {
/// `mpirun -n 2` as this machine allows it: as root (containers), with two ranks on fewer
/// cores, and without binding (the test may be confined to some cores, e.g. by taskset).
/// Under AddressSanitizer (preset asan) without leak detection: Open MPI keeps its own
/// allocations at exit (LeakSanitizer counts ~120 kB in ~3000 allocations in libmpi for a
/// program that only initialises and finalises MPI).
std::string mpirun() {
  return "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
         "ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0 " SHAKEDOWN_MPIEXEC
         " -n 2 --oversubscribe --bind-to none ";
}
}  // namespace

TEST(SweepMpi, TwoRanksEqualTheWholeSweep) {
  const fs::path& whole = whole_sweep();
  const fs::path made = scratch() / "mpi";
  std::string log;
  ASSERT_EQ(run_command(mpirun() + shakedown_binary() + " dem sweep " + scene_file().string() +
                            kSweep + "-o " + made.string(),
                        &log),
            0)
      << log;
  EXPECT_NE(log.find("over 2 MPI ranks"), std::string::npos) << log;
  expect_same_sweep(made, whole);
}

TEST(SweepMpi, TwoRanksEqualTheWholeRefinedSweep) {
  const fs::path made = scratch() / "mpi_refined";
  std::string log;
  ASSERT_EQ(run_command(mpirun() + shakedown_binary() + " dem sweep " + scene_file().string() +
                            kSweep + kRefine + "-o " + made.string(),
                        &log),
            0)
      << log;
  EXPECT_NE(log.find("refinement round 1"), std::string::npos) << log;
  expect_same_refined_sweep(made, whole_refined_sweep());
}

TEST(SweepMpi, KilledRanksLeaveFinishedRunsAndResumeFinishesTheSweep) {
  const fs::path& whole = whole_sweep();
  const fs::path made = scratch() / "mpi_killed";
  const std::string sweep =
      shakedown_binary() + " dem sweep " + scene_file().string() + kSweep + "-o " + made.string();
  std::string log;
  // Each rank kills itself after cycle 3 of its first run (a checkpoint of cycle 2 is there):
  // the job dies; no run file is under its final name, the checkpoints are.
  EXPECT_NE(run_command("SHAKEDOWN_KILL_AFTER_CYCLE=3 " + mpirun() + sweep, &log), 0) << log;
  EXPECT_FALSE(fs::exists(made / "sweep_summary.csv"));
  int checkpoints = 0;
  for (const char* run : kRuns) {
    EXPECT_FALSE(fs::exists(made / run)) << run;
    checkpoints += fs::exists(dem::checkpoint_path((made / run).string()));
  }
  EXPECT_EQ(checkpoints, 2) << "the two runs that were under way: " << log;
  // One run finished meanwhile (copied from the whole sweep): resumed, it stays as it is.
  fs::create_directories((made / kRuns[3]).parent_path());
  fs::copy_file(whole / kRuns[3], made / kRuns[3]);
  const std::string finished = bytes_of(made / kRuns[3]);
  ASSERT_EQ(run_command(mpirun() + sweep + " --resume", &log), 0) << log;
  EXPECT_NE(log.find("resumed after cycle 2"), std::string::npos) << log;
  EXPECT_NE(log.find("is a finished run; skipped"), std::string::npos) << log;
  EXPECT_EQ(bytes_of(made / kRuns[3]), finished);
  expect_same_sweep(made, whole);
}
#endif
