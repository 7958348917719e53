#pragma once
/// @file
/// The report's one walk over its input: every run matched to its model comparison and
/// DEM classification, the answer (the limits from both sides, their uncertainty, whether
/// they agree), the parameters with their status. The Markdown/HTML document, the JSON and
/// the terminal summary are all rendered from it, so they say the same thing.
///
/// Agreement of an onset: the DEM brackets it between neighbouring amplitudes of the sweep,
/// a_{h−1} < onset ≤ a_h (a_0 = 0, a_{m+1} = ∞). The model's estimate e falls in interval
/// i = #{amplitudes < e}; the offset i − h counts intervals from the DEM's (0: inside, +1:
/// the next one up, −1: the next one down). The onset agrees when |offset| ≤ 1 ("inside the
/// DEM's interval or the next one": a sweep resolves an onset only to one interval on either
/// side; docs/calibration.md §1). The 16–84 % range of the model's estimate is also checked for
/// overlap with the DEM's interval.

#include <array>
#include <climits>
#include <string>
#include <vector>

#include "calibration/report.hpp"

namespace shakedown::calibration {

/// One DEM run as the report shows it.
struct RunView {
  const DemRun* run = nullptr;
  const RunComparison* comparison = nullptr;          ///< the model along it (may be null)
  const DemClassification* classification = nullptr;  ///< its regime (may be null)
  std::string role;   ///< "fitting", "validation", "compared" or "—"
  std::string label;  ///< "Δσ = 0.1" or, in an ensemble, "Δσ = 0.1, seed 2"
  std::string tag;    ///< unique file-name part: "amp_0.1" or "amp_0.1_seed_2"
};

/// One onset (plastic shakedown, ratcheting, incremental collapse) from both sides. The
/// model has two estimates: its own limit search (plasticity/limits.hpp: any ratchet,
/// however small, is ratcheting) and its rate curve classified by the DEM's rules
/// (model_rates.hpp: the same thresholds as the DEM's runs get). The verdict compares like
/// with like, so it uses the second when there is a rate curve; both are shown.
struct OnsetView {
  std::string name;  ///< "plastic shakedown", "ratcheting", "incremental collapse"
  Onset onset = Onset::plastic_shakedown;
  const AmplitudeInterval* dem = nullptr;              ///< null without DEM limits
  const plasticity::LimitBracket* model = nullptr;     ///< null without model limits
  const std::array<double, 3>* percentiles = nullptr;  ///< 16/50/84 % (null if not sampled)
  int offset = INT_MAX;         ///< intervals from the DEM's (INT_MAX: not comparable)
  bool agrees = false;          ///< |offset| ≤ 1
  bool range_overlaps = false;  ///< the model's 16–84 % range meets the DEM's interval
  std::string agreement;        ///< "inside", "next interval up", "3 intervals down", "—"
  // By the DEM's rules (rule_offset INT_MAX: no rate curve).
  RuleOnset rule;
  int rule_offset = INT_MAX;
  bool rule_agrees = false;
  std::string rule_agreement = "—";
};

/// One parameter of the fit.
struct ParameterView {
  std::string name;
  double value = 0.0;
  bool fitted = false;
  double std_error = 0.0;  ///< NaN when not fitted or not computed
  double relative = 0.0;   ///< std_error / |value| (NaN if value is 0)
  bool undetermined = false;
  std::string at_bound;  ///< "lower", "upper" or "" (FitResult::at_bound: within
                         ///< kBoundDistance of a bound in the optimiser's unit coordinate)
  const ParameterSpec* spec = nullptr;
};

struct ReportData {
  const ReportInput* input = nullptr;
  std::string status;  ///< "complete", "interrupted", "failed"
  std::string stress_unit, time_unit;
  std::vector<RunComparison> comparisons;        ///< fitting, then validation (or the input's)
  std::vector<RunView> runs;                     ///< in the input's order
  std::vector<OnsetView> onsets;                 ///< the DEM's onsets, or the model's alone
  std::vector<ParameterView> parameters;         ///< empty without a fit
  bool ensemble = false;                         ///< several samples at some amplitude
  std::string question;                          ///< the question the report answers, with the path
  std::string verdict;                           ///< one sentence: agree or not, and how
  int onsets_compared = 0, onsets_agreeing = 0;  ///< by the verdict's comparison
  bool verdict_by_rules = false;  ///< the verdict compares the DEM's rules on both sides
  /// The validation misfit judged against its noise, in one sentence
  /// (validation_verdict_text); empty without validation runs.
  std::string validation;
  /// Sentences on how far the fit can be trusted: validation misfit against 0.05, the
  /// parameters not determined or on a bound, rate-dependent DEM runs.
  std::vector<std::string> caveats;
};

/// Walks `input` once. The result points into `input`, which must outlive it.
ReportData report_data(const ReportInput& input);

/// "—" for NaN, "∞", or `digits` significant digits.
std::string report_number(double x, int digits = 4);
/// "(low, high]".
std::string interval_text(double low, double high);

}  // namespace shakedown::calibration
