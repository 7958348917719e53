// The calibration report writer: a ReportInput built by hand (two runs with closed-form
// loops, a fit, limits from both sides, an algorithm comparison) is written and read back.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>

#include "calibration/report.hpp"
#include "calibration/report_data.hpp"
#include "plasticity/model.hpp"

namespace fs = std::filesystem;
using namespace shakedown;
using namespace shakedown::calibration;

namespace {

constexpr double kP0 = 6e-4, kPeriod = 1000.0;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A history of `cycles` elliptic loops q(t) = P0 Δσ/4 (1 − cos), γ = q/G + drift·t/T.
Table loop_history(double amplitude, int cycles, double modulus, double drift) {
  Table t("history");
  t.add_column("t", "t_s", "time");
  t.add_column("q", "k_n", "deviatoric stress");
  t.add_column("gamma", "1", "shear strain");
  t.add_column("eps_v", "1", "volumetric strain");
  const int per = 20;
  for (int i = 0; i <= cycles * per; ++i) {
    const double time = kPeriod * i / per;
    const double q = kP0 * amplitude / 4.0 * (1.0 - std::cos(2.0 * M_PI * time / kPeriod));
    t.append_row({time, q, q / modulus + drift * time / kPeriod, 0.0});
  }
  return t;
}

Table cycle_table(int cycles, double rate, double lambda) {
  Table t("cycles");
  t.add_column("cycle", "1", "N");
  t.add_column("gamma", "1", "gamma_N");
  t.add_column("dgamma_dN", "1", "rate");
  t.add_column("Lambda", "1", "Lambda_N");
  for (int n = 1; n <= cycles; ++n) t.append_row({double(n), rate * n, rate, lambda});
  return t;
}

DemRun dem_run(const std::string& file, double amplitude, int cycles, double rate) {
  DemRun r;
  r.file = file;
  r.p0 = kP0;
  r.amplitude = amplitude;
  r.period = kPeriod;
  r.cycles = cycles;
  r.stress_unit = "k_n";
  r.time_unit = "t_s";
  r.complete = true;
  r.status = "complete";
  r.samples_per_cycle = 20;
  r.cycle_table = cycle_table(cycles, rate, 0.3);
  r.history = loop_history(amplitude, cycles, 0.04, rate);
  return r;
}

ReportInput hand_made_input() {
  ReportInput in;
  in.title = "test report";
  in.command = "shakedown fit test.toml";
  in.model = plasticity::load_model(std::string(SHAKEDOWN_SOURCE_DIR) +
                                    "/examples/model_10_surfaces.toml");
  in.runs = {dem_run("/runs/dem_amp_0.01.h5", 0.01, 6, 1e-6),
             dem_run("/runs/dem_amp_0.1.h5", 0.1, 6, 1e-4)};

  FitSpec spec;
  for (const std::string& name : parameter_names()) {
    ParameterSpec p;
    p.name = name;
    p.fitted = name == "shear_modulus" || name == "radius_max";
    p.lower = name == "radius_max" ? 1e-4 : 1e-3;
    p.upper = 1.0;
    p.log_scale = true;
    spec.parameters.push_back(p);
  }
  in.spec = spec;

  FitResult fit;
  fit.status = FitStatus::converged;
  fit.parameters = {0.0412, 0.08, 1e-6, 3.1e-4, 0.08, 4e-3, 1.0, 0.0, 1.0};
  fit.model = in.model;
  fit.misfit = 0.0123;
  fit.validation_misfit = 0.0456;
  fit.evaluations = 321;
  fit.infeasible = 7;
  fit.seconds = 4.5;
  fit.global_algorithm = "GN_CRS2_LM";
  fit.local_algorithm = "LN_BOBYQA";
  for (int k = 1; k <= 30; ++k)
    fit.progress.push_back(
        {k, 0.1 * k, 1.0 / k + 0.01, 1.0 / k + 0.01, k < 20 ? "global" : "local"});
  fit.identifiability.names = {"shear_modulus", "radius_max"};
  fit.identifiability.value = {0.0412, 3.1e-4};
  fit.identifiability.std_error = {0.0021, 2.5e-5};
  fit.identifiability.correlation = Eigen::MatrixXd{{1.0, -0.75}, {-0.75, 1.0}};
  fit.identifiability.covariance = Eigen::MatrixXd::Identity(2, 2) * 1e-4;
  fit.identifiability.singular_values = {3.0, 0.5};
  fit.identifiability.undetermined = {"radius_max"};
  fit.identifiability.residuals = 60;
  for (std::size_t i = 0; i < in.runs.size(); ++i) {
    RunComparison c;
    c.file = in.runs[i].file;
    c.amplitude = in.runs[i].amplitude;
    c.fitted = i == 0;
    c.misfit = i == 0 ? 0.0123 : 0.0456;
    c.misfit_by_measure = {0.01, 0.02, 0.03, 0.04, 0.0, 0.05};
    c.model.history = loop_history(c.amplitude, 6, 0.05, 0.0);
    c.model.cycles = cycle_table(6, 2e-6, 0.25);
    c.model.cycles_done = 6;
    c.compared_cycles = 5;  // cycles 2 … 6
    (i == 0 ? fit.fitting : fit.validation).push_back(c);
  }
  in.fit = fit;

  DemLimits dl;
  DemClassification a;
  a.file = in.runs[0].file;
  a.amplitude = 0.01;
  a.regime = DemRegime::plastic_shakedown;
  a.reason = "contacts slide, the rate decays";
  a.rate = 1e-6;
  a.lambda = 0.3;
  DemClassification b = a;
  b.file = in.runs[1].file;
  b.amplitude = 0.1;
  b.regime = DemRegime::ratcheting;
  b.rate = 1e-4;
  dl.runs = {a, b};
  dl.limits = {{Onset::plastic_shakedown, "plastic shakedown", 0.0, 0.01, false},
               {Onset::ratcheting, "ratcheting", 0.01, 0.1, true},
               {Onset::incremental_collapse, "incremental collapse", 0.1,
                std::numeric_limits<double>::infinity(), false}};
  // The onsets from the two runs, each a sample of its own: too few to fit, so bounds.
  dl.limits[0].estimate = estimate_onset({{0.01, true}, {0.1, true}});    // < 0.01
  dl.limits[1].estimate = estimate_onset({{0.01, false}, {0.1, true}});   // between 0.01, 0.1
  dl.limits[2].estimate = estimate_onset({{0.01, false}, {0.1, false}});  // > 0.1
  in.dem_limits = dl;

  ModelLimits ml;
  ml.best.shakedown.name = "shakedown";
  ml.best.shakedown.location = plasticity::LimitLocation::inside;
  ml.best.shakedown.low = 0.0039;
  ml.best.shakedown.high = 0.0041;
  ml.best.shakedown.estimate = 0.004;
  ml.best.collapse.name = "collapse";
  ml.best.collapse.location = plasticity::LimitLocation::above_range;
  ml.best.collapse.low = 10.0;
  ml.best.collapse.high = 10.0;
  ml.best.collapse.estimate = 10.0;
  ml.best.ratcheting.name = "ratcheting";
  ml.best.ratcheting.location = plasticity::LimitLocation::inside;
  ml.best.ratcheting.low = 0.031;
  ml.best.ratcheting.high = 0.032;
  ml.best.ratcheting.estimate = 0.0315;
  ml.best.melan_shakedown.name = "melan shakedown";
  ml.best.melan_shakedown.location = plasticity::LimitLocation::inside;
  ml.best.melan_shakedown.estimate = 0.0067;
  ml.samples = 10;
  ml.names = {"ratcheting"};
  ml.percentiles = {{0.028, 0.0316, 0.035}};
  ml.found_fraction = {1.0};
  in.model_limits = ml;
  in.model_rates = {{0.005, 1e-7, false}, {0.05, 1e-5, false}, {0.2, 3e-4, false}};

  AlgorithmComparison alg;
  alg.global_algorithm = "none";
  alg.local_algorithm = "LN_SBPLX";
  alg.misfit = 0.0222;
  alg.evaluations = 100;
  alg.seconds = 1.5;
  alg.status = FitStatus::max_evaluations;
  alg.progress = fit.progress;
  in.algorithms = {alg};
  in.timings = {{"DEM sweep", 12.5}, {"fit", 4.5}};
  return in;
}

bool gnuplot_available() {
  return std::system("gnuplot --version > /dev/null 2>&1") == 0;
}

}  // namespace

TEST(Report, WritesEveryFileWithTheNumbersPutIn) {
  const fs::path dir = fs::path(SHAKEDOWN_BINARY_DIR) / "test_report_out";
  fs::remove_all(dir);
  const ReportInput in = hand_made_input();
  const ReportFiles files = write_report(dir.string(), in);
  for (const char* name : {"report.md", "report.html", "report.json", "model.toml"})
    EXPECT_TRUE(fs::exists(dir / name)) << name;

  const nlohmann::json j = nlohmann::json::parse(slurp(dir / "report.json"));
  EXPECT_EQ(j["status"], "complete");
  EXPECT_EQ(j["fit"]["status"], "converged");
  EXPECT_DOUBLE_EQ(j["fit"]["misfit"].get<double>(), 0.0123);
  EXPECT_DOUBLE_EQ(j["fit"]["validation_misfit"].get<double>(), 0.0456);
  EXPECT_EQ(j["fit"]["evaluations"], 321);
  EXPECT_EQ(j["fit"]["ensemble_centre"], "mean");  // the fit file's [misfit] centre
  EXPECT_EQ(j["fit"]["parameters"][0]["name"], "shear_modulus");
  EXPECT_DOUBLE_EQ(j["fit"]["parameters"][0]["value"].get<double>(), 0.0412);
  EXPECT_DOUBLE_EQ(j["fit"]["parameters"][0]["std_error"].get<double>(), 0.0021);
  EXPECT_EQ(j["fit"]["parameters"][1]["fitted"], false);
  EXPECT_DOUBLE_EQ(j["fit"]["correlation"][0][1].get<double>(), -0.75);
  EXPECT_EQ(j["fit"]["undetermined"][0], "radius_max");
  EXPECT_EQ(j["fit"]["progress"].size(), 30u);
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["role"], "fitting");
  EXPECT_EQ(j["runs"][1]["role"], "validation");
  EXPECT_DOUBLE_EQ(j["runs"][1]["misfit"].get<double>(), 0.0456);
  EXPECT_DOUBLE_EQ(j["runs"][0]["misfit_by_measure"]["loop_dissipation"].get<double>(), 0.04);
  EXPECT_EQ(j["dem_limits"]["classifications"][1]["regime"], to_string(DemRegime::ratcheting));
  EXPECT_DOUBLE_EQ(j["dem_limits"]["limits"][1]["high"].get<double>(), 0.1);
  EXPECT_TRUE(j["dem_limits"]["limits"][2]["high"].is_null());  // +inf: no run at or above
  EXPECT_EQ(j["dem_limits"]["limits"][1]["estimate"]["placement"], "between");
  EXPECT_EQ(j["answer"]["onsets"][1]["dem"]["estimate"]["text"], "between 0.01 and 0.1");
  EXPECT_TRUE(j["answer"]["onsets"][1]["dem"]["estimate"]["median"].is_null());
  EXPECT_EQ(j["dem_limits"]["classifications"][1]["burst_cycles"], 0);
  EXPECT_DOUBLE_EQ(j["model_limits"]["best"]["ratcheting"]["estimate"].get<double>(), 0.0315);
  EXPECT_DOUBLE_EQ(j["model_limits"]["percentiles"]["ratcheting"]["p84"].get<double>(), 0.035);
  EXPECT_DOUBLE_EQ(j["model_limits"]["best"]["melan_shakedown"]["estimate"].get<double>(), 0.0067);
  EXPECT_DOUBLE_EQ(j["algorithms"][0]["misfit"].get<double>(), 0.0222);
  EXPECT_DOUBLE_EQ(j["timings"]["DEM sweep"].get<double>(), 12.5);

  const std::string md = slurp(dir / "report.md");
  EXPECT_NE(md.find("| parameter | unit | value | std error |"), std::string::npos);
  EXPECT_NE(md.find("| shear_modulus | stress | 0.0412 | 0.0021 |"), std::string::npos);
  EXPECT_NE(md.find("| run | Δσ | role | cycles | compared | misfit |"), std::string::npos);
  // The answer first: the onsets from both sides, whether they agree, the regime map.
  const std::size_t answer = md.find("## The answer"), runs_at = md.find("## DEM runs");
  ASSERT_NE(answer, std::string::npos);
  EXPECT_EQ(md.find("## "), answer);
  EXPECT_LT(answer, runs_at);
  // The DEM's estimate first, the verdicts' bracket and its samples last.
  const std::size_t row = md.find("| ratcheting | between 0.01 and 0.1 (1/2) | — | — |");
  EXPECT_GT(row, answer);
  EXPECT_LT(row, runs_at);
  // Model 0.0315 lies between the DEM's 0.01 and 0.1: consistent with that range, not an
  // agreement with an interval; on the grid it is inside the bracket (0.01, 0.1].
  EXPECT_NE(md.find("| 0.0315 (0.028 … 0.035) | consistent with the range (bracket: inside); "
                    "16–84 % range overlaps | (0.01, 0.1] | — / — |"),
            std::string::npos);
  EXPECT_EQ(j["question"].get<std::string>().find("Under repeated loading"), 0u);
  const nlohmann::json& ratcheting = j["answer"]["onsets"][1];
  EXPECT_EQ(ratcheting["name"], "ratcheting");
  EXPECT_EQ(ratcheting["comparison"]["agreement"], "within bound");
  EXPECT_EQ(ratcheting["comparison"]["agrees"], true);
  EXPECT_EQ(ratcheting["comparison"]["grid_offset"], 0);
  EXPECT_DOUBLE_EQ(ratcheting["comparison"]["model_low"].get<double>(), 0.0315);
  EXPECT_DOUBLE_EQ(ratcheting["model"]["p84"].get<double>(), 0.035);
  // Shakedown 0.004 under the DEM's < 0.01; collapse above the model's searched range,
  // (10, ∞), inside the DEM's > 0.1.
  EXPECT_EQ(j["answer"]["onsets"][0]["comparison"]["agreement"], "within bound");
  EXPECT_EQ(j["answer"]["onsets"][2]["comparison"]["agreement"], "within bound");
  EXPECT_TRUE(j["answer"]["onsets"][2]["comparison"]["model_high"].is_null());  // ∞
  EXPECT_EQ(j["answer"]["agreement"], "AGREE");
  EXPECT_EQ(j["answer"]["onsets_compared"], 3);
  EXPECT_EQ(j["answer"]["onsets_within_bound"], 3);
  EXPECT_EQ(j["answer"]["onsets_inside"], 0);
  EXPECT_EQ(j["answer"]["verdict"].get<std::string>().rfind(
                "AGREE on all 3 onsets: the model's own limits are consistent with the DEM's "
                "bounds for plastic shakedown, ratcheting and incremental collapse",
                0),
            0u)
      << j["answer"]["verdict"];
  EXPECT_NE(md.find("fitted, undetermined"), std::string::npos);

  const std::string html = slurp(dir / "report.html");
  EXPECT_NE(html.find("<table>"), std::string::npos);
  EXPECT_EQ(html.find("<?xml"), std::string::npos);  // prologs stripped when inlining
  EXPECT_EQ(html.find("<img"), std::string::npos);   // self-contained
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot missing: no plots to inline";
  EXPECT_TRUE(files.warnings.empty()) << files.warnings.front();
  // Regime map, fit progress, algorithms, and per amplitude: loops, gamma_N, Lambda_N.
  EXPECT_EQ(files.plots.size(), 3u + 2u * 3u);
  EXPECT_LT(md.find("](regime_map.svg)"), runs_at);
  for (const char* plot : {"regime_map.svg", "misfit_vs_time.svg", "misfit_algorithms.svg",
                           "loops_amp_0.01.svg", "gamma_N_amp_0.1.svg", "Lambda_N_amp_0.1.svg"}) {
    EXPECT_TRUE(fs::exists(dir / plot)) << plot;
    EXPECT_NE(md.find(std::string("](") + plot + ")"), std::string::npos) << plot;
  }
  std::size_t svgs = 0;
  for (std::size_t at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1))
    ++svgs;
  EXPECT_EQ(svgs, files.plots.size());
}

TEST(Report, MarksAnInterruptedRunAndSummarises) {
  ReportInput in = hand_made_input();
  in.interrupted = true;
  const nlohmann::json j = nlohmann::json::parse(report_json(in));
  EXPECT_EQ(j["status"], "interrupted");
  const std::string s = terminal_summary(in);
  EXPECT_NE(s.find("INTERRUPTED"), std::string::npos);
  EXPECT_NE(s.find("shear_modulus"), std::string::npos);
  EXPECT_NE(s.find("± 0.0021"), std::string::npos);
  EXPECT_NE(s.find("(fixed)"), std::string::npos);
}

// The summary names what each run's misfit is: a single run's scaled misfit, an ensemble's
// noise-scaled χ², or none for a run that closes no cycle to compare (it collapsed first).
TEST(Report, TheSummarySaysChiSquaredForAnEnsembleAndNothingWhereNothingIsCompared) {
  ReportInput in = hand_made_input();
  std::string s = terminal_summary(in);
  EXPECT_NE(s.find("fitting    misfit 0.0123 "), std::string::npos) << s;
  EXPECT_NE(s.find("validation misfit 0.0456 "), std::string::npos) << s;
  in.fit->validation[0].ensemble_size = 3;
  s = terminal_summary(in);
  EXPECT_NE(s.find("validation χ² 0.0456 "), std::string::npos) << s;
  in.fit->validation[0].compared_cycles = 0;
  s = terminal_summary(in);
  EXPECT_NE(s.find("validation misfit — (no cycle compared) "), std::string::npos) << s;
  EXPECT_EQ(s.find("validation misfit 0"), std::string::npos) << s;
}

// An ensemble's misfit is one number: the misfit table gives it once, on a row that lists
// the ensemble's samples; a run that compares nothing shows — and 0 cycles compared.
TEST(Report, TheMisfitTableShowsEachEnsembleOnce) {
  ReportInput in = hand_made_input();
  DemRun second = in.runs[0];
  second.file = "/runs/seed_2/dem_amp_0.01.h5";
  in.runs[0].file = "/runs/seed_1/dem_amp_0.01.h5";
  in.runs[0].sample_seed = 1;
  second.sample_seed = 2;
  in.runs.insert(in.runs.begin() + 1, second);
  RunComparison& first = in.fit->fitting[0];
  first.file = in.runs[0].file;
  first.ensemble_size = 2;
  RunComparison other = first;
  other.file = second.file;
  in.fit->fitting.push_back(other);
  in.fit->validation[0].compared_cycles = 0;
  in.dem_limits->runs[0].file = in.runs[0].file;
  const fs::path dir = fs::path(SHAKEDOWN_BINARY_DIR) / "test_report_misfit_rows";
  fs::remove_all(dir);
  (void)write_report(dir.string(), in);
  const std::string md = slurp(dir / "report.md");
  const std::size_t table = md.find("## Misfit per run and measure");
  ASSERT_NE(table, std::string::npos);
  const std::string section = md.substr(table, md.find("\n## ", table + 1) - table);
  EXPECT_NE(section.find("| dem_amp_0.01.h5, seeds 1, 2 | 0.01 | fitting | 6 | 5 | 0.0123 |"),
            std::string::npos)
      << section;
  EXPECT_EQ(section.find("seed_1/dem_amp_0.01.h5"), std::string::npos) << section;
  EXPECT_EQ(section.find("seed_2/dem_amp_0.01.h5"), std::string::npos) << section;
  EXPECT_NE(section.find("| dem_amp_0.1.h5 | 0.1 | validation | 6 | 0 | — | — | — |"),
            std::string::npos)
      << section;
  // The DEM runs table still lists every sample.
  EXPECT_NE(md.find("| seed_2/dem_amp_0.01.h5 | 0.01 | fitting |"), std::string::npos);
}

// Each run's regime evidence in words gets a line of its own under its row: in HTML a row
// spanning the table, in Markdown a list after it; the table keeps the numbers.
TEST(Report, TheRegimeEvidenceIsALineUnderItsRow) {
  const ReportInput in = hand_made_input();
  const fs::path dir = fs::path(SHAKEDOWN_BINARY_DIR) / "test_report_regime_reasons";
  fs::remove_all(dir);
  (void)write_report(dir.string(), in);
  const std::string md = slurp(dir / "report.md");
  const std::size_t at = md.find("## DEM regimes per run");
  ASSERT_NE(at, std::string::npos);
  EXPECT_NE(md.find("| bursts | decay | cycles |\n", at), std::string::npos);  // no "why"
  EXPECT_NE(md.find("- dem_amp_0.1.h5 — contacts slide, the rate decays\n", at), std::string::npos)
      << md.substr(at, 2000);
  const std::string html = slurp(dir / "report.html");
  EXPECT_NE(html.find("<tr class=\"note\"><td colspan=\"11\"><div>contacts slide, the rate "
                      "decays</div></td></tr>"),
            std::string::npos);
}

TEST(Report, CompareWithoutFitHasNoFitSection) {
  ReportInput in = hand_made_input();
  in.comparisons = in.fit->fitting;
  in.fit.reset();
  in.spec.reset();
  in.algorithms.clear();
  in.model_limits.reset();
  in.model_rates.clear();
  const nlohmann::json j = nlohmann::json::parse(report_json(in));
  EXPECT_FALSE(j.contains("fit"));
  EXPECT_EQ(j["runs"][0]["role"], "fitting");
  EXPECT_EQ(j["runs"][1]["role"], "—");  // no comparison given for it
}

// The rate curve measures what the DEM classification measures. A Mróz model (no recall)
// closes its loops from cycle 2 under stress cycles, so its mean rate over the last third
// is 0 to rounding below collapse, which the curve reports as exactly 0 (no rate); with
// recall (the 10-surface example) it ratchets.
TEST(Report, ModelRatchetingRates) {
  plasticity::ModelParameters model = plasticity::load_model(std::string(SHAKEDOWN_SOURCE_DIR) +
                                                             "/examples/model_10_surfaces.toml");
  const auto with_recall =
      model_ratcheting_rates(model, kP0, kPeriod, 30, {0.1}, plasticity::IntegrationOptions{});
  ASSERT_EQ(with_recall.size(), 1u);
  EXPECT_GT(with_recall[0].rate, 0.0);
  for (auto& s : model.surfaces) s.recall = 0.0;
  // R_10 = 3e-4 = P0/2, so collapse needs q_max = P0 Δσ/2 ≥ R_10: Δσ ≥ 1.
  const auto mroz =
      model_ratcheting_rates(model, kP0, kPeriod, 30, {0.1, 2.0}, plasticity::IntegrationOptions{});
  ASSERT_EQ(mroz.size(), 2u);
  EXPECT_EQ(mroz[0].rate, 0.0);
  EXPECT_FALSE(mroz[0].collapsed);
  EXPECT_TRUE(mroz[1].collapsed);
  // By the DEM's rules: surfaces slide and the loops close → plastic shakedown; the run that
  // collapses → incremental collapse.
  ASSERT_TRUE(mroz[0].classified && mroz[1].classified);
  EXPECT_EQ(mroz[0].regime, DemRegime::plastic_shakedown);
  EXPECT_EQ(mroz[1].regime, DemRegime::incremental_collapse);
  // Far below the first surface (R_1 of the example) nothing slides: the DEM's "viscous".
  const auto elastic =
      model_ratcheting_rates(model, kP0, kPeriod, 30, {1e-7}, plasticity::IntegrationOptions{});
  EXPECT_EQ(elastic[0].regime, DemRegime::viscous_shakedown);
  // The onsets by the DEM's rules narrowed where they lie: the Mróz model collapses from
  // Δσ = 1 exactly; a coarse curve brackets it in (0.5, 2], the refined one within ×1.01
  // around 1, with the coarse points kept and the curve sorted.
  const std::vector<RatePoint> refined =
      refine_rule_onsets(model, kP0, kPeriod, 30,
                         model_ratcheting_rates(model, kP0, kPeriod, 30, {0.1, 0.5, 2.0, 4.0},
                                                plasticity::IntegrationOptions{}),
                         plasticity::IntegrationOptions{}, 1.01);
  EXPECT_TRUE(std::is_sorted(
      refined.begin(), refined.end(),
      [](const RatePoint& a, const RatePoint& b) { return a.amplitude < b.amplitude; }));
  ASSERT_GT(refined.size(), 4u);
  EXPECT_LE(refined.size(), 4u + 60u);
  for (double a : {0.1, 0.5, 2.0, 4.0})
    EXPECT_TRUE(std::any_of(refined.begin(), refined.end(), [&](const RatePoint& p) {
      return p.amplitude == a;
    })) << a;
  const std::vector<RuleOnset> onsets = onsets_by_dem_rules(refined);
  const RuleOnset& collapse = onsets[2];
  ASSERT_TRUE(collapse.found);
  EXPECT_LE(collapse.high / collapse.low, 1.01);
  EXPECT_LT(collapse.low, 1.0 + 1e-9);
  EXPECT_GT(collapse.high, 1.0 - 1e-9);
}

namespace {

/// A model's rate curve classified by the DEM's rules: plastic shakedown in (0.001, 0.004],
/// ratcheting in (0.02, 0.05], collapse in (0.2, 0.5].
std::vector<RatePoint> stepped_rate_curve() {
  std::vector<RatePoint> curve;
  const std::pair<double, DemRegime> points[] = {
      {0.001, DemRegime::viscous_shakedown}, {0.004, DemRegime::plastic_shakedown},
      {0.02, DemRegime::plastic_shakedown},  {0.05, DemRegime::ratcheting},
      {0.2, DemRegime::ratcheting},          {0.5, DemRegime::incremental_collapse}};
  for (const auto& [a, regime] : points) {
    RatePoint p;
    p.amplitude = a;
    p.rate = 1e-6;
    p.classified = true;
    p.regime = regime;
    curve.push_back(p);
  }
  return curve;
}

}  // namespace

// The onsets of a rate curve by the DEM's rules, and the verdict that compares them.
TEST(ReportData, TheVerdictComparesTheModelByTheDemsRules) {
  std::vector<RatePoint> curve = stepped_rate_curve();
  const std::vector<RuleOnset> onsets = onsets_by_dem_rules(curve);
  ASSERT_EQ(onsets.size(), 3u);
  EXPECT_TRUE(onsets[0].found);
  EXPECT_EQ(onsets[0].low, 0.001);
  EXPECT_EQ(onsets[0].high, 0.004);
  EXPECT_DOUBLE_EQ(onsets[0].estimate, std::sqrt(0.001 * 0.004));
  EXPECT_EQ(onsets[1].low, 0.02);
  EXPECT_EQ(onsets[1].high, 0.05);
  EXPECT_EQ(onsets[2].low, 0.2);
  EXPECT_EQ(onsets[2].high, 0.5);
  // The hand-made DEM: plastic < 0.01, ratcheting between 0.01 and 0.1, collapse > 0.1 (its
  // verdicts' brackets (0, 0.01], (0.01, 0.1], (0.1, ∞]). By the rules the model's plastic
  // onset lies in (0.001, 0.004], under 0.01, its ratcheting onset in (0.02, 0.05], between
  // 0.01 and 0.1, and its collapse onset above 0.1: each bracket of the rate curve's grid is
  // compared whole (not its midpoint), each consistent with its bound, and inside its bracket.
  ReportInput in = hand_made_input();
  in.model_rates = curve;
  const ReportData d = report_data(in);
  EXPECT_TRUE(d.verdict_by_rules);
  for (const OnsetView& o : d.onsets) {
    EXPECT_EQ(o.by_rules.outcome, OnsetAgreement::within_bound) << o.name;
    EXPECT_EQ(o.by_rules.grid_offset, 0) << o.name;
  }
  EXPECT_DOUBLE_EQ(d.onsets[1].by_rules.low, 0.02);
  EXPECT_DOUBLE_EQ(d.onsets[1].by_rules.high, 0.05);
  EXPECT_EQ(d.verdict.rfind("AGREE on all 3 onsets: the model's onsets judged by the DEM's rules "
                            "are consistent with the DEM's bounds",
                            0),
            0u)
      << d.verdict;
  // A model that ratchets from 0.004 on (onset in (0.001, 0.004]) against a DEM whose runs never
  // ratchet, > 0.1 (the verdicts' bracket (0.1, ∞]): below the bound, and two intervals
  // down on the grid.
  in.model_rates[1].regime = DemRegime::ratcheting;
  in.dem_limits->limits[1].low = 0.1;
  in.dem_limits->limits[1].high = std::numeric_limits<double>::infinity();
  in.dem_limits->limits[1].estimate = estimate_onset({{0.01, false}, {0.1, false}});
  const ReportData e = report_data(in);
  EXPECT_EQ(e.onsets[1].by_rules.outcome, OnsetAgreement::beyond_bound);
  EXPECT_EQ(e.onsets[1].by_rules.text, "DISAGREES: below the bound");
  EXPECT_EQ(e.onsets[1].by_rules.grid_offset, -2);
  EXPECT_EQ(e.agreement, "DO NOT AGREE");
  EXPECT_EQ(e.verdict.rfind("DO NOT AGREE: 1 of 3 onsets lies outside the DEM's range: ratcheting "
                            "(model (0.001, 0.004], below the bound: DEM > 0.1).",
                            0),
            0u)
      << e.verdict;
}

namespace {

/// A DEM onset placed at `median` with its 90 % interval, from `samples` samples whose runs
/// (4 per sample) are half beyond it.
OnsetEstimate estimated_onset(double median, double low, double high, int samples) {
  OnsetEstimate e;
  e.placement = OnsetPlacement::estimated;
  e.median = median;
  e.low = low;
  e.high = high;
  e.runs = 4 * samples;
  e.beyond = 2 * samples;
  e.samples = samples;
  e.level = 0.9;
  return e;
}

/// The hand-made input with the DEM's ratcheting onset estimated, Δσ₅₀ = 0.05 with the 90 %
/// interval 0.03 … 0.08, and the verdicts on the grid 0.001, 0.01, 0.1, 1 (ratcheting's
/// bracket (0.01, 0.1]).
ReportInput with_ratcheting_interval() {
  ReportInput in = hand_made_input();
  DemLimits& dl = *in.dem_limits;
  for (double a : {0.001, 0.01, 0.1, 1.0}) {
    AmplitudeVerdict v;
    v.amplitude = a;
    v.samples = v.agreeing = 1;
    dl.amplitudes.push_back(v);
  }
  dl.limits[1].estimate = estimated_onset(0.05, 0.03, 0.08, 6);
  return in;
}

/// The model's own ratcheting onset at `estimate` (a number: its search found it).
ReportData with_model_ratcheting_at(ReportInput in, double estimate) {
  in.model_limits->best.ratcheting.estimate = estimate;
  return report_data(in);
}

}  // namespace

// The agreement rule (calibration/report_data.hpp): a model's onset inside the DEM's 90 %
// interval agrees, whatever the grid says; the interval's ends count as inside.
TEST(ReportData, AnOnsetInsideTheDemsIntervalAgrees) {
  const ReportInput in = with_ratcheting_interval();
  for (double estimate : {0.05, 0.03, 0.08}) {
    const ReportData d = with_model_ratcheting_at(in, estimate);
    const OnsetView& o = d.onsets[1];
    ASSERT_EQ(o.name, "ratcheting");
    EXPECT_EQ(o.own.outcome, OnsetAgreement::inside) << estimate;
    EXPECT_EQ(o.own.text, "agrees: inside the 90 % interval") << estimate;
    EXPECT_EQ(o.own.grid_offset, 0) << estimate;  // all in the bracket (0.01, 0.1]
  }
  const ReportData d = with_model_ratcheting_at(in, 0.05);
  EXPECT_EQ(d.counts.inside, 1);
  EXPECT_EQ(d.counts.within_bound, 2);  // the other two onsets are the DEM's bounds
  EXPECT_EQ(d.agreement, "AGREE");
  EXPECT_EQ(d.verdict,
            "AGREE on all 3 onsets: the model's own limits lie inside the DEM's 90 % interval "
            "for ratcheting and are consistent with the DEM's bounds for plastic shakedown and "
            "incremental collapse.");
  // The 16–84 % range (0.028 … 0.035) meets 0.03 … 0.08.
  EXPECT_TRUE(d.onsets[1].range_overlaps);
}

// Outside the 90 % interval the onset disagrees, even where the old grid rule (inside the
// bracket or the next interval) would have called it agreement; the grid stays beside it.
TEST(ReportData, AnOnsetOutsideTheDemsIntervalDisagrees) {
  const ReportInput in = with_ratcheting_interval();
  const std::tuple<double, const char*, int> cases[] = {
      {0.09, "DISAGREES: above the 90 % interval", 0},
      {0.02, "DISAGREES: below the 90 % interval", 0},
      {0.005, "DISAGREES: below the 90 % interval", -1},
      {5.0, "DISAGREES: above the 90 % interval", 2}};
  for (const auto& [estimate, text, grid] : cases) {
    const ReportData d = with_model_ratcheting_at(in, estimate);
    const OnsetView& o = d.onsets[1];
    EXPECT_EQ(o.own.outcome, OnsetAgreement::outside) << estimate;
    EXPECT_EQ(o.own.text, text) << estimate;
    EXPECT_EQ(o.own.grid_offset, grid) << estimate;
    EXPECT_FALSE(o.own.agrees());
    EXPECT_EQ(d.agreement, "DO NOT AGREE") << estimate;
  }
  const ReportData d = with_model_ratcheting_at(in, 0.09);
  EXPECT_EQ(d.onsets[1].own.grid_text, "inside");
  EXPECT_EQ(d.verdict.rfind("DO NOT AGREE: 1 of 3 onsets lies outside the DEM's range: ratcheting "
                            "(model 0.09, above the 90 % interval: DEM 0.05 (90 %: 0.03 … 0.08)). "
                            "For the others, the model's own limits are consistent with the "
                            "DEM's bounds for plastic shakedown and incremental collapse",
                            0),
            0u)
      << d.verdict;
  EXPECT_EQ(d.counts.disagreeing, 1);
  const nlohmann::json j = nlohmann::json::parse(report_json(in));
  EXPECT_EQ(j["answer"]["agreement"], "AGREE");  // the input's own model: 0.0315, inside
  EXPECT_EQ(j["answer"]["onsets"][1]["comparison"]["agreement"], "inside");
}

// The model's onset by the DEM's rules is a bracket of its rate curve's grid, compared whole.
TEST(ReportData, ARateCurveBracketAcrossAnEndOfTheDemsIntervalIsNotDecided) {
  std::vector<RatePoint> curve = stepped_rate_curve();
  // Against the DEM's 90 % interval 0.03 … 0.08 the curve's bracket (0.02, 0.05] straddles
  // its lower end: the grid cannot tell inside from outside, so it is not decided (its
  // midpoint 0.032 alone would have been called inside); (0.05, 0.2] straddles the upper.
  ReportInput interval = with_ratcheting_interval();
  interval.model_rates = curve;
  const ReportData straddling = report_data(interval);
  EXPECT_EQ(straddling.onsets[1].by_rules.outcome, OnsetAgreement::undecided);
  EXPECT_EQ(straddling.onsets[1].by_rules.text,
            "not decided: the model's onset, (0.02, 0.05], reaches into the 90 % interval");
  interval.model_rates[3].regime = DemRegime::plastic_shakedown;  // ratcheting from 0.2 on
  EXPECT_EQ(report_data(interval).onsets[1].by_rules.outcome, OnsetAgreement::undecided);
}

// Against a bound or "between" the DEM has no interval to agree with: the model's onset is
// consistent with it or lies outside it, and a model's own bound (its search found no change
// in its range) is compared as the half-line it is.
TEST(ReportData, AgainstABoundTheModelIsConsistentWithItOrOutside) {
  ReportInput in = hand_made_input();  // DEM: < 0.01, between 0.01 and 0.1, > 0.1
  plasticity::ShakedownLimits& best = in.model_limits->best;
  ReportData d = report_data(in);
  EXPECT_EQ(d.onsets[0].own.text, "consistent with the bound");  // 0.004 < 0.01
  EXPECT_EQ(d.onsets[1].own.text, "consistent with the range");  // 0.01 < 0.0315 < 0.1
  EXPECT_EQ(d.onsets[2].own.text, "consistent with the bound");  // (10, ∞) in (0.1, ∞)
  EXPECT_EQ(model_onset_text(d.onsets[2].own), "> 10");
  // Outside each: shakedown 0.02 > 0.01, ratcheting 0.2 > 0.1, collapse 0.05 < 0.1.
  best.shakedown.estimate = 0.02;
  best.ratcheting.estimate = 0.2;
  best.collapse.location = plasticity::LimitLocation::inside;
  best.collapse.estimate = 0.05;
  d = report_data(in);
  EXPECT_EQ(d.onsets[0].own.text, "DISAGREES: above the bound");
  EXPECT_EQ(d.onsets[1].own.text, "DISAGREES: above the range");
  EXPECT_EQ(d.onsets[2].own.text, "DISAGREES: below the bound");
  for (const OnsetView& o : d.onsets) EXPECT_EQ(o.own.outcome, OnsetAgreement::beyond_bound);
  EXPECT_EQ(d.counts.disagreeing, 3);
  EXPECT_EQ(d.verdict.rfind("DO NOT AGREE: 3 of 3 onsets", 0), 0u) << d.verdict;
  // The model's shakedown already past at its smallest amplitude, < 1e-8: under the DEM's
  // < 0.01. Its collapse above its range, > 10, against the DEM's interval 0.03 … 0.08 of
  // another onset would be outside; a bound that reaches into the interval is not decided.
  best.shakedown.location = plasticity::LimitLocation::below_range;
  best.shakedown.low = 0.0;
  best.shakedown.high = 1e-8;
  d = report_data(in);
  EXPECT_EQ(d.onsets[0].own.outcome, OnsetAgreement::within_bound);
  EXPECT_EQ(model_onset_text(d.onsets[0].own), "< 1e-08");
  ReportInput interval = with_ratcheting_interval();
  plasticity::LimitBracket& ratcheting = interval.model_limits->best.ratcheting;
  ratcheting.location = plasticity::LimitLocation::above_range;
  ratcheting.low = 10.0;
  EXPECT_EQ(report_data(interval).onsets[1].own.text, "DISAGREES: above the 90 % interval");
  ratcheting.low = 0.05;
  const ReportData straddling = report_data(interval);
  EXPECT_EQ(straddling.onsets[1].own.outcome, OnsetAgreement::undecided);
  EXPECT_EQ(straddling.onsets[1].own.text,
            "not decided: the model's onset, > 0.05, reaches into the 90 % interval");
}

// Where the DEM's runs do not place an onset (a flat or reversed fit) nothing can agree or
// disagree with it: not decided, and the headline UNDECIDED unless another onset disagrees.
TEST(ReportData, AnOnsetTheDemCannotPlaceIsNotDecided) {
  ReportInput in = hand_made_input();
  OnsetEstimate& e = in.dem_limits->limits[1].estimate;
  e.placement = OnsetPlacement::unplaced;
  e.low = 0.01;
  e.high = 0.1;
  ReportData d = report_data(in);
  EXPECT_EQ(d.onsets[1].own.outcome, OnsetAgreement::undecided);
  EXPECT_EQ(d.onsets[1].own.text, "not decided: the DEM's runs do not place this onset");
  EXPECT_FALSE(d.onsets[1].own.agrees());
  EXPECT_FALSE(d.onsets[1].own.disagrees());
  EXPECT_FALSE(d.onsets[1].range_overlaps);
  EXPECT_EQ(d.counts.undecided, 1);
  EXPECT_EQ(d.agreement, "UNDECIDED");
  EXPECT_EQ(d.verdict,
            "UNDECIDED: 1 of 3 onsets not decided: ratcheting (the DEM's runs do not place this "
            "onset). For the others, the model's own limits are consistent with the DEM's bounds "
            "for plastic shakedown and incremental collapse. None lies outside.");
  const nlohmann::json j = nlohmann::json::parse(report_json(in));
  EXPECT_EQ(j["answer"]["agreement"], "UNDECIDED");
  EXPECT_EQ(j["answer"]["onsets_undecided"], 1);
  EXPECT_TRUE(j["answer"]["onsets"][1]["comparison"]["agrees"].is_null());
  // A disagreement elsewhere decides the headline; the undecided onset is still named.
  in.model_limits->best.shakedown.estimate = 0.02;
  d = report_data(in);
  EXPECT_EQ(d.agreement, "DO NOT AGREE");
  EXPECT_NE(d.verdict.find("Not decided: ratcheting (the DEM's runs do not place this onset)."),
            std::string::npos)
      << d.verdict;
}

TEST(ReportData, AnEnsembleTellsItsRunsApartAndFlagsParametersOnABound) {
  ReportInput in = hand_made_input();
  DemRun second = in.runs[0];
  second.file = "seed_2/dem_amp_0.01.h5";
  in.runs[0].sample_seed = 1;
  second.sample_seed = 2;
  in.runs.insert(in.runs.begin() + 1, second);
  // The fit found shear_modulus on its upper bound (FitResult::at_bound).
  in.fit->parameters[0] = 1.0;
  in.fit->at_bound = {{"shear_modulus", true, 0.0}};
  const ReportData d = report_data(in);
  EXPECT_TRUE(d.ensemble);
  ASSERT_EQ(d.runs.size(), 3u);
  EXPECT_EQ(d.runs[0].label, "Δσ = 0.01, seed 1");
  EXPECT_EQ(d.runs[1].label, "Δσ = 0.01, seed 2");
  EXPECT_EQ(d.runs[2].label, "Δσ = 0.1");
  EXPECT_NE(d.runs[0].tag, d.runs[1].tag);
  EXPECT_EQ(d.parameters[0].at_bound, "upper");
  EXPECT_TRUE(d.parameters[1].at_bound.empty());  // fixed
  bool named = false;
  for (const std::string& c : d.caveats)
    named = named || c.find("shear_modulus (upper bound)") != std::string::npos;
  EXPECT_TRUE(named);

  // The samples' own onsets: where they differ, a caveat gives them and whether the model's
  // onset lies within their spread; where they agree, none.
  const double inf = std::numeric_limits<double>::infinity();
  in.dem_limits->limits[0].per_sample = {{1, 0.0, 0.01}, {2, 0.0, 0.01}};
  in.dem_limits->limits[1].per_sample = {{1, 0.01, 0.1}, {2, 0.1, inf}};
  std::string own;
  for (const std::string& c : report_data(in).caveats) {
    EXPECT_EQ(c.find("onset of plastic shakedown"), std::string::npos) << c;
    if (c.find("do not share one onset of ratcheting") != std::string::npos) own = c;
  }
  EXPECT_NE(own.find("(0.01, 0.1] (seed 1), (0.1, ∞] (seed 2)"), std::string::npos) << own;
  // The model's (0.031, 0.032] meets seed 1's (0.01, 0.1] only; in a gap between the
  // samples' intervals it meets none.
  EXPECT_NE(own.find("(0.031, 0.032], meets the interval of seed 1."), std::string::npos) << own;
  EXPECT_NE(own.find("only to (0.01, ∞]"), std::string::npos) << own;
  in.dem_limits->limits[1].per_sample = {{1, 0.01, 0.02}, {2, 0.1, 0.2}};
  own.clear();
  for (const std::string& c : report_data(in).caveats)
    if (c.find("do not share one onset of ratcheting") != std::string::npos) own = c;
  EXPECT_NE(own.find("meets no sample's interval"), std::string::npos) << own;

  // The validation misfit beside its noise floor, and the samples that would bring the floor
  // under the goal (it falls as 1/n): 2 samples × 0.12 / 0.05 → 5.
  in.fit->validation_relative_misfit = 0.3;
  in.fit->validation_relative_noise_floor = 0.12;
  in.fit->validation[0].ensemble_size = 2;
  auto validation_caveat = [&] {
    for (const std::string& c : report_data(in).caveats)
      if (c.rfind("Validation misfit", 0) == 0) return c;
    return std::string();
  };
  std::string v = validation_caveat();
  EXPECT_NE(
      v.find("would score about 0.12 on these samples, so the goal is below what 2 samples per "
             "amplitude can show (about 5 would bring the floor under it)"),
      std::string::npos)
      << v;
  in.fit->validation_relative_noise_floor = 0.01;  // under the goal: the floor alone
  v = validation_caveat();
  EXPECT_NE(v.find("would score about 0.01 on these samples."), std::string::npos) << v;
  EXPECT_EQ(v.find("goal is below"), std::string::npos) << v;

  // A validation run that compares no cycle (it collapsed first) is named as left out of the
  // validation misfit, with its amplitude and the runs there; none is named while all compare.
  auto left_out = [&] {
    for (const std::string& c : report_data(in).caveats)
      if (c.rfind("The validation misfit leaves out", 0) == 0) return c;
    return std::string();
  };
  EXPECT_EQ(left_out(), "");
  RunComparison collapsed = in.fit->validation[0];
  collapsed.compared_cycles = 0;
  in.fit->validation.push_back(collapsed);
  const auto at_amplitude =
      std::count_if(in.fit->validation.begin(), in.fit->validation.end(),
                    [&](const RunComparison& c) { return c.amplitude == collapsed.amplitude; });
  const std::string gap = left_out();
  EXPECT_NE(
      gap.find(fmt::format("leaves out 1 validation run(s): 1 of {} at amplitude {} close "
                           "no cycle from cycle {} on",
                           at_amplitude, report_number(collapsed.amplitude), in.spec->first_cycle)),
      std::string::npos)
      << gap;
  in.fit->validation.pop_back();
}

// The report in a real browser: headless Chromium renders report.html and the first screen
// of the screenshot is not blank; the report answers first (scripts/check_report.py).
TEST(Report, OpensInABrowserWithTheAnswerFirst) {
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot missing: no plots";
  const fs::path dir = fs::path(SHAKEDOWN_BINARY_DIR) / "test_report_browser";
  fs::remove_all(dir);
  (void)write_report(dir.string(), hand_made_input());
  const fs::path png = dir.string() + ".png";
  fs::remove(png);
  const std::string cmd = "/usr/bin/python3 " + std::string(SHAKEDOWN_SOURCE_DIR) +
                          "/scripts/check_report.py --screenshot " + png.string() + " " +
                          dir.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  EXPECT_TRUE(fs::is_regular_file(png));
}

// The regime map shows the DEM's onset estimates beside the brackets: in a lane per onset at
// the top, an estimate as its 90 % interval shaded with Δσ₅₀ a line, a bound as a half-band
// from the bound to the frame's edge with an arrow pointing away from it, "between" as a
// band; the data keep the plot's lower part. The model's onsets cross the lanes, so that
// whether each lies inside the DEM's interval shows.
TEST(Report, TheRegimeMapShowsTheDemOnsetEstimatesAsBands) {
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot missing: no plots";
  ReportInput in = hand_made_input();
  const OnsetEstimate estimated = estimated_onset(0.005, 0.003, 0.008, 3);
  in.dem_limits->limits[0].estimate = estimated;
  OnsetEstimate above = estimated;
  above.placement = OnsetPlacement::above;
  above.median = NAN;
  above.low = 0.1;
  above.high = std::numeric_limits<double>::infinity();
  in.dem_limits->limits[2].estimate = above;
  const fs::path dir = fs::path(SHAKEDOWN_BINARY_DIR) / "test_report_onset_bands";
  fs::remove_all(dir);
  const ReportFiles files = write_report(dir.string(), in);
  ASSERT_TRUE(files.warnings.empty()) << files.warnings.front();
  const std::string gp = slurp(dir / "regime_map.svg.gp");
  const std::string svg = slurp(dir / "regime_map.svg");
  // Plastic shakedown, in the lowest lane (graph 0.78 … 0.835): the interval and Δσ₅₀.
  EXPECT_NE(gp.find("rect from first 0.003, graph 0.78 to first 0.008, graph 0.835"),
            std::string::npos)
      << gp;
  EXPECT_NE(gp.find("from first 0.005, graph 0.78 to first 0.005, graph 0.835 nohead"),
            std::string::npos);
  // Ratcheting, "between 0.01 and 0.1" (the hand-made runs separate), in the next lane.
  EXPECT_NE(gp.find("rect from first 0.01, graph 0.85 to first 0.1, graph 0.905"),
            std::string::npos);
  // Incremental collapse, "> 0.1": a half-band to the right edge and an arrow with a head.
  EXPECT_NE(gp.find("rect from first 0.1, graph 0.92 to graph 1, graph 0.975"), std::string::npos);
  EXPECT_NE(gp.find("from first 0.1, graph 0.9475 to first"), std::string::npos);
  EXPECT_NE(gp.find("graph 0.9475 head filled"), std::string::npos);
  // The y range leaves the top quarter to the lanes: the model's rates (1e-7 … 3e-4) end
  // below 3/4 of the log height.
  const std::size_t range = gp.find("set yrange [");
  ASSERT_NE(range, std::string::npos);
  double lo = 0, hi = 0;
  ASSERT_EQ(std::sscanf(gp.c_str() + range, "set yrange [%lf:%lf]", &lo, &hi), 2);
  EXPECT_LT(std::log(3e-4 / lo) / std::log(hi / lo), 0.77);
  EXPECT_GT(std::log(1e-7 / lo) / std::log(hi / lo), 0.0);
  // The model's onsets (its own search here: no rate curve) cross their lanes dashed in the
  // onset's colour: plastic shakedown 0.004 inside 0.003 … 0.008, ratcheting 0.0315 between
  // 0.01 and 0.1; collapse, above the model's range, is a bound and not drawn.
  EXPECT_NE(gp.find("from first 0.004, graph 0.772 to first 0.004, graph 0.843 nohead lc rgb "
                    "\"#2e8b3e\" lw 2 dt 2"),
            std::string::npos)
      << gp;
  EXPECT_NE(gp.find("from first 0.0315, graph 0.842 to first 0.0315, graph 0.913 nohead lc rgb "
                    "\"#d08a00\" lw 2 dt 2"),
            std::string::npos);
  EXPECT_EQ(gp.find("graph 0.912 to first"), std::string::npos);  // no collapse marker
  for (const char* key : {"DEM Δσ₅₀ of plastic shakedown: 0.005 (90 %: 0.003 … 0.008)",
                          "DEM Δσ₅₀ of ratcheting: between 0.01 and 0.1",
                          "DEM Δσ₅₀ of incremental collapse: > 0.1 (a lower bound)"})
    EXPECT_NE(svg.find(key), std::string::npos) << key;
}

// By the DEM's rules the model's onset is its rate curve's bracket: it crosses its lane at
// the bracket's geometric middle, labelled with the bracket.
TEST(Report, TheRegimeMapMarksTheModelsOnsetsByTheDemsRules) {
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot missing: no plots";
  ReportInput in = hand_made_input();
  in.model_rates = stepped_rate_curve();
  const fs::path dir = fs::path(SHAKEDOWN_BINARY_DIR) / "test_report_rule_markers";
  fs::remove_all(dir);
  const ReportFiles files = write_report(dir.string(), in);
  ASSERT_TRUE(files.warnings.empty()) << files.warnings.front();
  const std::string gp = slurp(dir / "regime_map.svg.gp");
  const std::string svg = slurp(dir / "regime_map.svg");
  // Ratcheting in (0.02, 0.05]: at √(0.02 · 0.05) = 0.03162, in the ratcheting lane's colour.
  EXPECT_NE(gp.find("from first 0.0316227766, graph 0.842 to first 0.0316227766, graph 0.913 "
                    "nohead lc rgb \"#d08a00\" lw 2 dt 2"),
            std::string::npos)
      << gp;
  EXPECT_NE(svg.find("model onset of ratcheting (DEM's rules): Δσ in (0.02, 0.05]"),
            std::string::npos);
}

// With validation runs the answer judges their misfit against its noise, in one sentence in
// the first section and in report.json's answer.validation, and scripts/check_report.py
// finds T, D and the decision in both. One block of 30 independent points of 4 samples, every
// residual 0.3 against a floor of 0.01: V = 0.09, F = 0.01, T = 9, far above F(30, 90)'s 95 %
// point; D = 0.08 with Var D = [4 f (eᵀe − f K) + 2 f² K n/(n − 1)] / K², SE = 0.01075, so
// D − 1.645 SE = 0.0623 > 0.05: FAIL.
TEST(Report, TheAnswerJudgesTheValidationMisfitAgainstItsNoise) {
  ReportInput in = hand_made_input();
  std::vector<ComparedPoint> points;
  for (int i = 0; i < 30; ++i) {
    ComparedPoint p;
    p.relative_residual = 0.3;
    p.floor = 0.01;
    p.samples = 4;
    // Neighbours' deviations orthogonal: no correlation along the block.
    p.deviations = i % 2 == 0 ? std::vector<double>{1, -1, 0, 0} : std::vector<double>{0, 0, 1, -1};
    points.push_back(p);
  }
  in.fit->validation_verdict = judge_validation(points);
  const ValidationVerdict& v = in.fit->validation_verdict;
  ASSERT_EQ(v.decision, ValidationDecision::fail);
  EXPECT_NEAR(v.std_error, std::sqrt(4 * 0.01 * (30 * 0.09 - 0.3) + 2e-4 * 30 * 4 / 3.0) / 30,
              1e-15);
  const ReportData d = report_data(in);
  for (const std::string& part :
       {std::string("Validation against its noise: T = V/F = 9 (V = 0.09, F = 0.01), ABOVE the "
                    "95 % critical value "),
        fmt::format("{:.3g} of F(ν1 = 30, ν2 = 90)", f_quantile(30, 90, 0.95)),
        std::string("so the misfit is more than noise; its systematic part D = V − F = 0.08 ± "
                    "0.011 against the goal 0.05: FAIL.")})
    EXPECT_NE(d.validation.find(part), std::string::npos) << part << "\n" << d.validation;
  EXPECT_NE(terminal_summary(in).find(d.validation), std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(report_json(in))["answer"]["validation"];
  EXPECT_EQ(j["decision"], "fail");
  EXPECT_EQ(j["noise_test"], "reject");
  EXPECT_DOUBLE_EQ(j["T"].get<double>(), 9.0);
  EXPECT_NEAR(j["D"].get<double>(), 0.08, 1e-15);
  EXPECT_EQ(j["text"], d.validation);
  // The caveat on the misfit no longer holds the total against the goal.
  for (const std::string& c : d.caveats) {
    if (c.rfind("Validation misfit", 0) == 0) {
      EXPECT_NE(c.find("applies to its systematic part"), std::string::npos) << c;
    }
  }
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot missing: no plots for check_report.py";
  const fs::path dir = fs::path(SHAKEDOWN_BINARY_DIR) / "test_report_validation";
  fs::remove_all(dir);
  (void)write_report(dir.string(), in);
  const std::string md = slurp(dir / "report.md");
  EXPECT_LT(md.find("FAIL."), md.find("## DEM runs"));  // in the first section
  const std::string cmd = "/usr/bin/python3 " + std::string(SHAKEDOWN_SOURCE_DIR) +
                          "/scripts/check_report.py " + dir.string() + " > /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}
