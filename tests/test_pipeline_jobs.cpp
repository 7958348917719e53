// The command line's jobs as library calls: the values of list options parsed once, with
// messages that name the option, the item and what is allowed (pipeline/option_values.hpp);
// the program's console, whose progress is rate-limited except for a run's last line
// (pipeline/console.hpp); and the jobs' checks of their input before any work.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pipeline/console.hpp"
#include "pipeline/converge_job.hpp"
#include "pipeline/dem_limits_job.hpp"
#include "pipeline/model_jobs.hpp"
#include "pipeline/option_values.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
namespace pl = shakedown::pipeline;
using shakedown::calibration::Onset;
using shakedown::testing_support::error_of;

namespace {

/// The message parsing `text` as amplitudes gives ("" if it parses).
std::string amplitudes_error(const std::string& text) {
  return error_of([&] { pl::parse_amplitudes(text); });
}

std::string seeds_error(const std::string& text) {
  return error_of([&] { pl::parse_seeds(text); });
}

}  // namespace

TEST(OptionValues, AmplitudesAreNumbersFromZeroToAHundredInTheOrderGiven) {
  EXPECT_EQ(pl::parse_amplitudes("0.1,1e-4,100,0"), (std::vector<double>{0.1, 1e-4, 100.0, 0.0}));
  // Each bad item is named as typed: an empty one (a stray comma), text, out of range, not
  // finite, a number with trailing text.
  for (const std::string item : {"", "abc", "200", "-0.1", "nan", "inf", "0.1x"})
    EXPECT_EQ(amplitudes_error("0.05," + item),
              "--amplitudes: '" + item +
                  "' is not a number in 0 … 100 (comma-separated list, e.g. 1e-4,0.01,0.1)")
        << item;
  EXPECT_NE(amplitudes_error("0.1,,0.2").find("'' is not a number"), std::string::npos);
}

TEST(OptionValues, NumbersNameTheOptionTheRangeAndTheExample) {
  EXPECT_EQ(pl::parse_numbers("0.05,0.025", "--time-step-factors", 1e-6, 0.2, "0.05,0.025"),
            (std::vector<double>{0.05, 0.025}));
  EXPECT_EQ(
      error_of([] { pl::parse_numbers("0.05,0.3", "--time-step-factors", 1e-6, 0.2, "0.05"); }),
      "--time-step-factors: '0.3' is not a number in 1e-06 … 0.2 (comma-separated list, "
      "e.g. 0.05)");
}

TEST(OptionValues, SeedsAreWholeNumbersAndUpwardRangesEachGivenOnce) {
  EXPECT_EQ(pl::parse_seeds("2-4,10,0"), (std::vector<std::uint64_t>{2, 3, 4, 10, 0}));
  EXPECT_EQ(pl::parse_seeds("7"), (std::vector<std::uint64_t>{7}));
  // A range that ends at the largest seed is counted, not run past it.
  EXPECT_EQ(pl::parse_seeds("9223372036854775806-9223372036854775807"),
            (std::vector<std::uint64_t>{pl::kMaxSeed - 1, pl::kMaxSeed}));
  EXPECT_EQ(pl::parse_seeds("1-10000").size(), 10000u);
  const std::string range =
      " is not a whole number in 0 … 9223372036854775807 (grains.seed's "
      "range; e.g. --seeds 1-8)";
  for (const std::string item : {"", "-1", "x", "1.5", "+3", "9223372036854775808"})
    EXPECT_EQ(seeds_error(item), "--seeds: '" + item + "'" + range) << item;
  EXPECT_EQ(seeds_error("1-3,2"), "--seeds: seed 2 is given twice");
  EXPECT_EQ(seeds_error("5-3"),
            "--seeds: range '5-3' must go upwards and hold at most 10000 seeds");
  EXPECT_EQ(seeds_error("1-10001"),
            "--seeds: range '1-10001' must go upwards and hold at most 10000 seeds");
}

TEST(OptionValues, OnsetsAreNamedWithUnderscoresAndKeptOnceInTheOrderGiven) {
  EXPECT_EQ(pl::parse_onsets("incremental_collapse,ratcheting,incremental_collapse"),
            (std::vector<Onset>{Onset::incremental_collapse, Onset::ratcheting}));
  EXPECT_EQ(pl::parse_onsets("plastic_shakedown"), (std::vector<Onset>{Onset::plastic_shakedown}));
  EXPECT_EQ(error_of([] { pl::parse_onsets("ratcheting,narrow"); }),
            "--refine-onsets: 'narrow' is not an onset: give some of plastic_shakedown, "
            "ratcheting, incremental_collapse, comma-separated");
}

TEST(OptionValues, NumbersGivenAsNumbersAreCheckedAsTheirTextIs) {
  EXPECT_EQ(error_of([] { pl::check_seeds({1, 2}, "seeds"); }), "");
  EXPECT_EQ(error_of([] { pl::check_seeds({1, 2, 1}, "seeds"); }), "seeds: seed 1 is given twice");
  EXPECT_EQ(error_of([] { pl::check_seeds({pl::kMaxSeed + 1}, "seeds"); }),
            "seeds: seed 9223372036854775808 is not in 0 … 9223372036854775807 (grains.seed's "
            "range)");
  EXPECT_EQ(error_of([] { pl::check_amplitudes({0.0, 0.1, 100.0}, "amplitudes"); }), "");
  EXPECT_NE(error_of([] {
              pl::check_amplitudes({0.1, 200.0}, "amplitudes");
            }).find("amplitudes: 200 is not a number in 0 … 100"),
            std::string::npos);
}

// The program's console under ctest, whose stderr is not a terminal: plain lines, progress
// at most once per interval (here never within the test), but a line shown `now` always.
TEST(StderrConsole, SaysWithItsPrefixAndShowsOnlyProgressThatIsDueOrNow) {
  std::atomic<bool> interrupt{false};
  ::testing::internal::CaptureStderr();
  const pl::Console console = pl::stderr_console("dem", 1e9, /*quiet=*/false, &interrupt);
  console.tell("preparing");
  console.update("cycle 1/3");
  console.update("cycle 3/3", /*now=*/true);
  console.done();
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "shakedown dem: preparing\ncycle 3/3\n");
  EXPECT_FALSE(console.interrupted());
  interrupt = true;
  EXPECT_TRUE(console.interrupted());

  ::testing::internal::CaptureStderr();
  const pl::Console quiet = pl::stderr_console("fit", 0.0, /*quiet=*/true, nullptr);
  quiet.update("evaluation 1", /*now=*/true);
  quiet.tell("wrote it");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "shakedown fit: wrote it\n");
  EXPECT_FALSE(quiet.interrupted());
}

// A finished run beside the part an earlier attempt left (publish_run's *.incomplete.h5) is
// one run; the part alone stands for its run.
TEST(DemLimitsJob, RunFilesOfAFolderAreItsRunsInNameOrderWithoutCheckpoints) {
  const fs::path dir = shakedown::testing_support::make_scratch_folder("pipeline_jobs_runs");
  fs::create_directories(dir / "seed_2");
  fs::create_directories(dir / "seed_1");
  for (const char* name :
       {"seed_2/dem_amp_0.1.h5", "seed_1/dem_amp_0.2.h5", "seed_1/dem_amp_0.1.h5",
        "seed_1/dem_amp_0.3.checkpoint.h5", "seed_1/packing.h5", "notes.txt",
        "seed_1/dem_amp_0.2.incomplete.h5", "seed_2/dem_amp_0.4.incomplete.h5"})
    std::ofstream(dir / name) << "x";
  EXPECT_EQ(pl::dem_run_files({(dir / "seed_1/packing.h5").string(), dir.string()}, "dem limits"),
            (std::vector<std::string>{
                (dir / "seed_1/packing.h5").string(), (dir / "seed_1/dem_amp_0.1.h5").string(),
                (dir / "seed_1/dem_amp_0.2.h5").string(), (dir / "seed_2/dem_amp_0.1.h5").string(),
                (dir / "seed_2/dem_amp_0.4.incomplete.h5").string()}));
  fs::create_directories(dir / "empty");
  EXPECT_EQ(error_of([&] { pl::dem_run_files({(dir / "empty").string()}, "dem limits"); }),
            "dem limits: " + (dir / "empty").string() + " holds no run file (dem_amp_*.h5)");
}

TEST(ConvergeJob, AZeroAmplitudeIsRefusedBeforeAnyFolderIsMade) {
  const fs::path dir = shakedown::testing_support::make_scratch_folder("pipeline_jobs_converge");
  shakedown::dem::Scene scene;
  pl::ConvergeJob job;
  job.amplitude = 0.0;
  job.folder = (dir / "converge").string();
  EXPECT_EQ(error_of([&] { pl::run_converge(scene, job, {}); }),
            "--amplitude 0 is out of range: allowed > 0 … 100 (a zero load has no loop to "
            "converge)");
  EXPECT_FALSE(fs::exists(job.folder));
}

TEST(ModelJob, TheDefaultPathIsTheDemLoadingInTheModelsUnits) {
  const auto model = shakedown::plasticity::load_model(std::string(SHAKEDOWN_SOURCE_DIR) +
                                                       "/examples/model_10_surfaces.toml");
  pl::ModelJob job;
  job.p0 = 2e-3;
  job.amplitude = 0.3;
  job.period = 50.0;
  const auto path = pl::model_job_path(job, model);
  EXPECT_EQ(path.cycles, 100);  // the default without --cycles
  EXPECT_DOUBLE_EQ(path.p0, 2e-3);
  EXPECT_DOUBLE_EQ(path.amplitude, 0.3);
  EXPECT_DOUBLE_EQ(path.period, 50.0);
  EXPECT_EQ(path.stress_unit, model.stress_unit);
  EXPECT_EQ(path.time_unit, model.time_unit);
  job.cycles = 7;
  EXPECT_EQ(pl::model_job_path(job, model).cycles, 7);
}
