// The DEM sweep's own report (`shakedown dem report`, `dem sweep --report`): a small real
// ensemble sweep (40 disks, 30 cycles, two seeds × four amplitudes) gets every figure and the
// onsets of its sweep_limits.csv, number for number, answer first; shards merged get the
// whole sweep's answer; bad input is exit 2 with nothing written; the power law of Λ_F
// recovers a known exponent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "calibration/power_law.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using namespace shakedown;
using namespace shakedown::calibration;
using json = nlohmann::json;

namespace {

fs::path scratch() {
  static const fs::path dir = testing_support::make_scratch_folder("shakedown_sweep_report");
  return dir;
}

std::string shakedown_binary() {
  return (fs::path(SHAKEDOWN_BINARY_DIR) / "shakedown").string();
}

int run_command(const std::string& command, std::string* output = nullptr) {
  return testing_support::run_command(command, scratch() / "command.log", output);
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// 40 disks at a short period (tests/data/sweep_report.toml): runs of a fraction of a second
/// whose regimes still differ with the amplitude and the sample.
fs::path scene_file() {
  return fs::path(SHAKEDOWN_SOURCE_DIR) / "tests" / "data" / "sweep_report.toml";
}

/// The sweep's options after the scene, as tests/CMakeLists.txt gives them to the fixture.
const std::string kSweep = std::string(" ") + SHAKEDOWN_SWEEP_REPORT_ARGS + " ";

/// The ensemble sweep with --report: made by the ctest fixture sweep_report_sweep, or here
/// when the tests run without ctest.
const fs::path& reported_sweep() {
  static const fs::path dir = [] {
    const fs::path out = fs::path(SHAKEDOWN_BINARY_DIR) / "sweep_report_sweep";
    if (fs::exists(out / "report" / "report.json")) return out;
    std::string log;
    EXPECT_EQ(run_command(shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                              "-o " + out.string() + " --resume --report",
                          &log),
              0)
        << log;
    return out;
  }();
  return dir;
}

json read_json(const fs::path& path) {
  return json::parse(slurp(path));
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string item; std::getline(ss, item, sep);) out.push_back(item);
  return out;
}

/// sweep_limits.csv as rows of name → text.
std::vector<std::map<std::string, std::string>> read_limits(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::string h : split(line, ',')) header.push_back(h.substr(0, h.find(' ')));
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line, ',');
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(row);
  }
  return rows;
}

/// A CSV number against report.json's: equal to the bit, or both not finite (the JSON's null).
void expect_same_number(const std::string& csv, const json& value, const std::string& what) {
  const double x = std::strtod(csv.c_str(), nullptr);
  if (!std::isfinite(x)) {
    EXPECT_TRUE(value.is_null()) << what << ": CSV " << csv << ", JSON " << value;
    return;
  }
  ASSERT_TRUE(value.is_number()) << what << ": CSV " << csv << ", JSON " << value;
  EXPECT_EQ(value.get<double>(), x) << what;
}

}  // namespace

TEST(SweepReport, ASweepWithReportHasEveryFigureAndTheOnsetsOfSweepLimits) {
  const fs::path report = reported_sweep() / "report";
  ASSERT_TRUE(fs::is_directory(report));
  EXPECT_NE(slurp(report / ".shakedown-report").find("kind = \"dem sweep\""), std::string::npos);
  const json j = read_json(report / "report.json");
  EXPECT_EQ(j["kind"], "dem sweep report");
  // The answer before the runs (ordered keys), with the three onsets.
  const std::string text = slurp(report / "report.json");
  EXPECT_LT(text.find("\"answer\""), text.find("\"runs\""));
  ASSERT_EQ(j["answer"]["onsets"].size(), 3u);
  ASSERT_EQ(j["runs"].size(), 8u);
  for (const json& r : j["runs"]) EXPECT_TRUE(r["regime"].is_string()) << r["name"];
  EXPECT_TRUE(j["answer"]["ensemble"].get<bool>());
  EXPECT_EQ(j["seeds"], json::array({1, 2}));

  // Every onset as sweep_limits.csv has it: the estimate and the bracket, number for number.
  const auto limits = read_limits(reported_sweep() / "sweep_limits.csv");
  ASSERT_EQ(limits.size(), 3u);
  const std::string md = slurp(report / "report.md");
  for (std::size_t k = 0; k < 3; ++k) {
    const auto& row = limits[k];
    const json& o = j["answer"]["onsets"][k];
    SCOPED_TRACE(row.at("onset"));
    EXPECT_EQ(o["name"], row.at("onset"));
    const json& e = o["estimate"];
    EXPECT_EQ(e["placement"], row.at("placement"));
    EXPECT_EQ(e["text"], row.at("estimate"));
    for (const char* name :
         {"median", "low", "high", "spread_ln", "level", "chi2_quantile", "threshold"})
      expect_same_number(row.at(name), e[name], name);
    for (const char* name : {"runs", "beyond", "samples"})
      EXPECT_EQ(e[name].get<int>(), std::stoi(row.at(name))) << name;
    expect_same_number(row.at("bracket_low"), o["bracket"]["low"], "bracket_low");
    expect_same_number(row.at("bracket_high"), o["bracket"]["high"], "bracket_high");
    for (const char* name : {"samples_low", "agreeing_low", "samples_high", "agreeing_high"})
      EXPECT_EQ(o["bracket"][name].get<int>(), std::stoi(row.at(name))) << name;
    // The answer's table in report.md: the onset, its estimate as the CSV writes it, placed.
    const std::string cells =
        "| " + row.at("onset") + " | " + row.at("estimate") + " | " + row.at("placement") + " |";
    EXPECT_NE(md.find(cells), std::string::npos) << cells;
  }

  // Every figure, drawn and inlined; the arctan figure exactly when a fit is good enough.
  bool arctan = false;
  for (const json& r : j["runs"])
    arctan = arctan || (r["arctan"]["fitted"].get<bool>() && r["arctan"]["rms_relative"] <= 0.1);
  std::vector<std::string> figures;
  for (const json& f : j["figures"]) figures.push_back(f["image"]);
  std::vector<std::string> wanted = {"onsets.svg", "gamma_N.svg", "rate_vs_gamma.svg", "Lambda.svg",
                                     "sliding_fraction.svg"};
  if (arctan) wanted.push_back("arctan.svg");
  EXPECT_EQ(figures, wanted);
  const std::string html = slurp(report / "report.html");
  for (const std::string& f : figures) {
    EXPECT_TRUE(fs::is_regular_file(report / f)) << f;
    EXPECT_TRUE(fs::is_regular_file(report / (f + ".gp"))) << f;
  }
  std::size_t inlined = 0;
  for (std::size_t at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1))
    ++inlined;
  EXPECT_EQ(inlined, figures.size());
  // Answer first: the question, the onsets' table and their figure before any other section.
  const std::size_t answer = html.find("<h2>The answer</h2>"), table = html.find("<table");
  const std::size_t figure = html.find("Regime of every run"), next = html.find("<h2>", answer + 4);
  EXPECT_LT(answer, table);
  EXPECT_LT(table, figure);
  EXPECT_LT(figure, next);
  EXPECT_NE(html.find("Compression positive", answer), std::string::npos);  // the units, next

  // The power law is the least-squares fit to the Λ_F of the runs it names.
  const json& law = j["lambda_power_law"];
  if (law["fitted"].get<bool>()) {
    std::vector<double> x, y;
    for (const json& file : law["files"])
      for (const json& r : j["runs"])
        if (r["file"] == file) {
          x.push_back(r["amplitude"]);
          y.push_back(r["lambda_final"]);
          EXPECT_NE(r["regime"], "viscous shakedown");
          EXPECT_FALSE(r["collapsed"].get<bool>());
        }
    const PowerLawFit fit = fit_power_law(x, y);
    EXPECT_EQ(fit.exponent, law["exponent"].get<double>());
    EXPECT_EQ(fit.points, law["points"].get<int>());
  }
}

// The layout check CI runs on report folders (the answer first, every figure an SVG with
// unit-labelled axes, inlined), and the first screen in headless Chromium is not blank.
TEST(SweepReport, OpensInABrowserWithTheAnswerFirst) {
  const fs::path png = scratch() / "sweep_report.png";
  std::string log;
  EXPECT_EQ(run_command("/usr/bin/python3 " + std::string(SHAKEDOWN_SOURCE_DIR) +
                            "/scripts/check_report.py --screenshot " + png.string() + " " +
                            (reported_sweep() / "report").string(),
                        &log),
            0)
      << log;
  EXPECT_TRUE(fs::is_regular_file(png));
}

TEST(SweepReport, ReportingAgainReplacesOnlyTheEarlierReport) {
  const fs::path sweep = reported_sweep();
  const fs::path out = scratch() / "elsewhere";
  std::string log;
  ASSERT_EQ(run_command(
                shakedown_binary() + " dem report " + sweep.string() + " -o " + out.string(), &log),
            0)
      << log;
  const std::string first = slurp(out / "report.json");
  std::ofstream(out / "stale.txt") << "left by hand in the report folder";
  ASSERT_EQ(run_command(
                shakedown_binary() + " dem report " + sweep.string() + " -o " + out.string(), &log),
            0)
      << log;
  EXPECT_FALSE(fs::exists(out / "stale.txt"));  // a report folder is replaced as a whole
  const json a = json::parse(first), b = read_json(out / "report.json");
  EXPECT_EQ(a["answer"], b["answer"]);
  EXPECT_EQ(b["command"].get<std::string>().find("shakedown dem report"), 0u);
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
}

TEST(SweepReport, BadInputExitsTwoAndWritesNothing) {
  const fs::path base = scratch() / "bad";
  fs::create_directories(base / "empty");
  std::ofstream(base / "a_file.txt") << "not a folder";
  fs::create_directories(base / "garbage");
  std::ofstream(base / "garbage" / "dem_amp_0.1.h5") << "not HDF5";
  fs::create_directories(base / "checkpoint_only" / "seed_1");
  std::ofstream(base / "checkpoint_only" / "seed_1" / "dem_amp_0.1.checkpoint.h5") << "x";
  fs::create_directories(base / "users");
  std::ofstream(base / "users" / "notes.txt") << "a user's file";
  const fs::path sweep = reported_sweep();
  struct Case {
    std::string arguments, named, says;
  } cases[] = {
      {(base / "missing").string(), "missing", "does not exist"},
      {(base / "a_file.txt").string(), "a_file.txt", "not a sweep folder"},
      {(base / "empty").string(), "empty", "no run file"},
      {(base / "garbage").string(), "dem_amp_0.1.h5", ""},
      {(base / "checkpoint_only").string(), "checkpoint_only", "checkpoint"},
      // The report over the sweep itself would replace its runs; a folder of the user's is kept.
      {sweep.string() + " -o " + sweep.string(), "whole", ""},
      {sweep.string() + " -o " + (base / "users").string(), "users", ""},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.arguments);
    auto before = testing_support::tree_of(base);
    const auto sweep_before = testing_support::tree_of(sweep);
    std::string log;
    EXPECT_EQ(run_command(shakedown_binary() + " dem report " + c.arguments, &log), 2) << log;
    EXPECT_NE(log.find(c.named), std::string::npos) << log;
    EXPECT_NE(log.find(c.says), std::string::npos) << log;
    EXPECT_TRUE(testing_support::tree_of(base) == before) << "something was written or removed";
    EXPECT_TRUE(testing_support::tree_of(sweep) == sweep_before) << "the sweep was touched";
  }
}

TEST(SweepReport, ASweepWithABadReportFolderFailsBeforeAnyRun) {
  const fs::path out = scratch() / "taken";
  fs::create_directories(out / "report");
  std::ofstream(out / "report" / "notes.txt") << "a user's file";
  std::string log;
  EXPECT_EQ(run_command(shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                            "-o " + out.string() + " --report",
                        &log),
            2)
      << log;
  EXPECT_NE(log.find((out / "report").string()), std::string::npos) << log;
  EXPECT_EQ(slurp(out / "report" / "notes.txt"), "a user's file");
  EXPECT_FALSE(fs::exists(out / "seed_1"));  // no sample prepared, no run made
}

TEST(SweepReport, MergedShardsGetTheReportOfTheWholeSweep) {
  const fs::path out = scratch() / "shards";
  std::string log;
  for (const char* shard : {"0/2", "1/2"}) {
    ASSERT_EQ(run_command(shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                              "-o " + out.string() + " --shard " + shard + " --report",
                          &log),
              0)
        << log;
    EXPECT_NE(log.find("a shard writes no summary"), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(out / "report"));
  }
  ASSERT_EQ(run_command(shakedown_binary() + " dem sweep " + scene_file().string() + kSweep +
                            "-o " + out.string() + " --merge --report",
                        &log),
            0)
      << log;
  const json merged = read_json(out / "report" / "report.json");
  const json whole = read_json(reported_sweep() / "report" / "report.json");
  EXPECT_EQ(merged["answer"], whole["answer"]);
  EXPECT_EQ(merged["lambda_power_law"]["exponent"], whole["lambda_power_law"]["exponent"]);
  EXPECT_EQ(merged["runs"].size(), whole["runs"].size());
}

#ifdef SHAKEDOWN_MPIEXEC
// Under mpirun every rank checks the report folder before the sweep and rank 0 alone writes
// the report, after the summaries: the whole sweep's answer, once.
TEST(SweepReport, UnderMpiRankZeroWritesTheReport) {
  const fs::path out = scratch() / "mpi";
  std::string log;
  ASSERT_EQ(
      run_command("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
                  "ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0 " SHAKEDOWN_MPIEXEC
                  " -n 2 --oversubscribe --bind-to none " +
                      shakedown_binary() + " dem sweep " + scene_file().string() + kSweep + "-o " +
                      out.string() + " --report",
                  &log),
      0)
      << log;
  const std::string wrote = "wrote the sweep report";
  const std::size_t first = log.find(wrote);
  ASSERT_NE(first, std::string::npos) << log;
  EXPECT_EQ(log.find(wrote, first + 1), std::string::npos) << log;
  EXPECT_EQ(read_json(out / "report" / "report.json")["answer"],
            read_json(reported_sweep() / "report" / "report.json")["answer"]);
}
#endif

TEST(SweepReport, ASingleSampleSweepIsReported) {
  const fs::path out = scratch() / "single";
  std::string log;
  ASSERT_EQ(run_command(shakedown_binary() + " dem sweep " + scene_file().string() +
                            " --amplitudes 0.01,0.3 --set loading.cycles=12 -q -o " + out.string(),
                        &log),
            0)
      << log;
  ASSERT_EQ(run_command(shakedown_binary() + " dem report " + out.string(), &log), 0) << log;
  const json j = read_json(out / "report" / "report.json");
  EXPECT_FALSE(j["answer"]["ensemble"].get<bool>());
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["name"], "dem_amp_0.01.h5");
  EXPECT_EQ(j["runs"][1]["name"], "dem_amp_0.3.h5");
  EXPECT_EQ(j["loading"]["cycles_max"], 12);
}

// ln Λ = ln C + α ln Δσ by least squares: exact data give α to round-off; data with a known
// log-normal scatter give α within three of its standard errors, and that standard error
// close to the one the design predicts, σ / √Σ(ln x − mean)².
TEST(PowerLaw, RecoversAKnownExponentFromSyntheticLambda) {
  std::vector<double> x, y;
  for (double a : {0.02, 0.05, 0.1, 0.2, 0.4, 0.8}) {
    x.push_back(a);
    y.push_back(0.7 * std::pow(a, 0.62));
  }
  x.push_back(-1.0);  // left out: not on a log axis
  y.push_back(1.0);
  PowerLawFit exact = fit_power_law(x, y);
  ASSERT_TRUE(exact.fitted) << exact.note;
  EXPECT_NEAR(exact.exponent, 0.62, 1e-12);
  EXPECT_NEAR(exact.prefactor, 0.7, 1e-12);
  EXPECT_EQ(exact.points, 6);
  EXPECT_LT(exact.std_error, 1e-12);
  EXPECT_DOUBLE_EQ(exact.x_min, 0.02);
  EXPECT_DOUBLE_EQ(exact.x_max, 0.8);

  std::mt19937_64 rng(12345);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<double> nx, ny;
  double mean = 0.0;
  for (int rep = 0; rep < 5; ++rep)
    for (double a : {0.02, 0.05, 0.1, 0.2, 0.4, 0.8}) {
      nx.push_back(a);
      ny.push_back(0.7 * std::pow(a, 0.62) * std::exp(noise(rng)));
      mean += std::log(a) / 30.0;
    }
  double sxx = 0.0;
  for (double a : nx) sxx += (std::log(a) - mean) * (std::log(a) - mean);
  const PowerLawFit noisy = fit_power_law(nx, ny);
  ASSERT_TRUE(noisy.fitted);
  EXPECT_NEAR(noisy.exponent, 0.62, 3.0 * noisy.std_error);
  // The standard error estimates σ/√Sxx from the residuals: within a third of it for 28
  // degrees of freedom (the residual σ's relative spread is 1/√56 ≈ 0.13).
  EXPECT_NEAR(noisy.std_error, 0.1 / std::sqrt(sxx), 0.33 * 0.1 / std::sqrt(sxx));

  const PowerLawFit one = fit_power_law({0.1, 0.1}, {0.3, 0.4});
  EXPECT_FALSE(one.fitted);
  EXPECT_NE(one.note.find("one amplitude"), std::string::npos);
}

// Λ_F's power law takes the runs that slide at and above the onset of plastic shakedown's
// bracket, without collapsed runs and viscous ones, and the viscous plateau below it.
TEST(PowerLaw, LambdaIsFittedOverTheSlidingRunsAboveTheLimit) {
  DemLimits limits;
  const auto run = [](double amplitude, DemRegime regime, double lambda, bool collapsed = false) {
    DemClassification c;
    c.file = "dem_amp_" + std::to_string(amplitude) + ".h5";
    c.amplitude = amplitude;
    c.regime = regime;
    c.lambda = lambda;
    c.collapsed = collapsed;
    return c;
  };
  const double alpha = 0.85, prefactor = 0.4;
  const auto law = [&](double a) { return prefactor * std::pow(a, alpha); };
  limits.runs = {run(1e-4, DemRegime::viscous_shakedown, 0.02),
                 run(1e-3, DemRegime::viscous_shakedown, 0.03),
                 run(0.01, DemRegime::plastic_shakedown, law(0.01)),
                 run(0.01, DemRegime::viscous_shakedown, 0.025),  // above, nothing slides
                 run(0.03, DemRegime::plastic_shakedown, law(0.03)),
                 run(0.1, DemRegime::ratcheting, law(0.1)),
                 run(0.3, DemRegime::incremental_collapse, 5.0, /*collapsed=*/true),
                 run(0.3, DemRegime::incremental_collapse, law(0.3)),
                 run(0.3, DemRegime::ratcheting, NAN)};
  AmplitudeInterval plastic;
  plastic.onset = Onset::plastic_shakedown;
  plastic.low = 1e-3;
  plastic.high = 0.01;
  limits.limits = {plastic};
  const LambdaPowerLaw l = lambda_power_law(limits);
  ASSERT_TRUE(l.fit.fitted) << l.fit.note;
  EXPECT_EQ(l.limit, 0.01);
  EXPECT_EQ(l.runs, (std::vector<std::size_t>{2, 4, 5, 7}));
  EXPECT_NEAR(l.fit.exponent, alpha, 1e-12);
  EXPECT_NEAR(l.fit.prefactor, prefactor, 1e-12);
  EXPECT_EQ(l.viscous_runs, 2);
  EXPECT_NEAR(l.viscous_lambda, 0.025, 1e-15);

  // No amplitude slides: no fit, and the reason.
  limits.limits[0].high = std::numeric_limits<double>::infinity();
  const LambdaPowerLaw none = lambda_power_law(limits);
  EXPECT_FALSE(none.fit.fitted);
  EXPECT_NE(none.fit.note.find("viscous shakedown"), std::string::npos);
}
