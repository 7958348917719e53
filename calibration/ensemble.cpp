#include "calibration/ensemble.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "calibration/regimes.hpp"
#include "common/cycle_measures.hpp"

namespace shakedown::calibration {

namespace {

struct Moments {
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  void add(double v) {
    if (!std::isfinite(v)) return;
    sum += v;
    sum2 += v * v;
    ++n;
  }
  [[nodiscard]] double mean() const { return n > 0 ? sum / n : NAN; }
  [[nodiscard]] double spread() const {
    if (n < 2) return NAN;
    const double m = mean();
    return std::sqrt(std::max(0.0, (sum2 - n * m * m) / (n - 1)));
  }
};

}  // namespace

Table ensemble_summary(const std::vector<DemRun>& runs) {
  std::vector<DemClassification> classified;
  for (const DemRun& run : runs)
    if (run.cycles > 0) classified.push_back(classify_dem_run(run));
  DemLimits limits;
  limits.runs = std::move(classified);
  return ensemble_summary(runs, limits);
}

Table ensemble_summary(const std::vector<DemRun>& runs, const DemLimits& limits) {
  std::map<std::string, DemRegime> regime_of;
  for (const DemClassification& c : limits.runs) regime_of.emplace(c.file, c.regime);
  struct Group {
    Moments gamma, rate, lambda, sliding;
    int samples = 0, quasi_static = 0;
    int regimes[4] = {0, 0, 0, 0};
  };
  std::map<double, Group> groups;
  for (const DemRun& run : runs) {
    Group& g = groups[run.amplitude];
    const LateMeasures m = late_measures(run.cycle_table);
    g.gamma.add(m.gamma_final);
    g.rate.add(m.rate_late);
    g.lambda.add(m.lambda_late);
    g.sliding.add(m.sliding_max);
    ++g.samples;
    g.quasi_static += run.quasi_static ? 1 : 0;
    const auto regime = regime_of.find(run.file);
    if (regime != regime_of.end()) ++g.regimes[static_cast<int>(regime->second)];
  }
  Table t("ensemble", "DEM runs of several samples (seeds) per amplitude: mean and spread");
  t.add_column("amplitude", "1", "relative load amplitude Delta sigma");
  t.add_column("samples", "1", "runs (seeds) at this amplitude");
  t.add_column("gamma_final_mean", "1", "mean permanent deviatoric strain after the last cycle");
  t.add_column("gamma_final_std", "1", "its sample standard deviation over the seeds");
  t.add_column("rate_late_mean", "1", "mean of dgamma/dN averaged over the last quarter");
  t.add_column("rate_late_std", "1", "its sample standard deviation");
  t.add_column("Lambda_late_mean", "1", "mean of the median Lambda_N over the last quarter");
  t.add_column("Lambda_late_std", "1", "its sample standard deviation");
  t.add_column("sliding_max_mean", "1", "mean of the largest n_s over all cycles");
  t.add_column("sliding_max_std", "1", "its sample standard deviation");
  t.add_column("quasi_static_runs", "1", "runs that pass the quasi-static criterion");
  t.add_column("viscous_shakedown", "1", "runs classified viscous shakedown");
  t.add_column("plastic_shakedown", "1", "runs classified plastic shakedown");
  t.add_column("ratcheting", "1", "runs classified ratcheting");
  t.add_column("incremental_collapse", "1", "runs classified incremental collapse");
  for (const auto& [amplitude, g] : groups)
    t.append_row({amplitude, static_cast<double>(g.samples), g.gamma.mean(), g.gamma.spread(),
                  g.rate.mean(), g.rate.spread(), g.lambda.mean(), g.lambda.spread(),
                  g.sliding.mean(), g.sliding.spread(), static_cast<double>(g.quasi_static),
                  static_cast<double>(g.regimes[0]), static_cast<double>(g.regimes[1]),
                  static_cast<double>(g.regimes[2]), static_cast<double>(g.regimes[3])});
  return t;
}

std::string limits_csv(const DemLimits& limits) {
  // As io::write_csv writes numbers: 17 digits, the locale ignored, "nan" without a sign.
  const auto number = [](double x) {
    return std::isnan(x) ? std::string("nan") : fmt::format("{:.17g}", x);
  };
  const auto count = [](double share, int samples) {
    return samples > 0 && std::isfinite(share) ? std::lround(share * samples) : 0L;
  };
  std::string csv =
      "onset [-],bracket_low [1],bracket_high [1],samples_low [1],agreeing_low [1],"
      "samples_high [1],agreeing_high [1],runs [1],beyond [1],samples [1],placement [-],"
      "median [1],low [1],high [1],spread_ln [1],level [1],chi2_quantile [1],threshold [1],"
      "estimate [-]\n";
  for (const AmplitudeInterval& iv : limits.limits) {
    OnsetEstimate e = iv.estimate;
    if (e.runs == 0) e.median = e.low = e.high = e.spread = e.level = NAN;  // not computed
    csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", iv.name,
                       number(iv.low), number(iv.high), iv.samples_low,
                       count(iv.confidence_low, iv.samples_low), iv.samples_high,
                       count(iv.confidence_high, iv.samples_high), e.runs, e.beyond, e.samples,
                       to_string(e.placement), number(e.median), number(e.low), number(e.high),
                       number(e.spread), number(e.level), number(e.chi2_quantile),
                       number(e.threshold), e.runs > 0 ? onset_text(e) : std::string("—"));
  }
  return csv;
}

}  // namespace shakedown::calibration
