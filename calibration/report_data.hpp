#pragma once
/// @file
/// The report's one walk over its input: every run matched to its model comparison and
/// DEM classification, the answer (the limits from both sides, their uncertainty, whether
/// they agree), the parameters with their status. The Markdown/HTML document, the JSON and
/// the terminal summary are all rendered from it, so they say the same thing.
///
/// Agreement of an onset: the DEM's estimate over every run (AmplitudeInterval::estimate,
/// onset_estimate.hpp) is Δσ₅₀ with its 90 % interval, a bound, "between a and b", or not
/// placed. The model's onset is a number e (or, where its search found no change in its
/// range, a bound: e > its largest amplitude or < its smallest). It *agrees* when e lies
/// inside the DEM's 90 % interval and *disagrees* when it lies outside. Against a bound or
/// "between" the same test says *consistent with* (or outside) the bound, which is weaker
/// than agreement and counted apart. Where the DEM's runs do not place the onset, or a
/// model's bound reaches into the DEM's range without lying inside it, it is *not decided*
/// (docs/calibration.md §1). The headline is DO NOT AGREE when any onset is outside the
/// DEM's range, else UNDECIDED when any is not decided, else AGREE.
///
/// Secondary, the grid of the sweep: the DEM's verdicts bracket the onset between
/// neighbouring amplitudes, a_{h−1} < onset ≤ a_h (a_0 = 0, a_{m+1} = ∞); e falls in
/// interval i = #{amplitudes < e}, and the offset i − h counts intervals from the DEM's
/// (0: inside, +1: the next one up, −1: the next one down).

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

/// How the model's onset stands against the DEM's estimate of it (see the file comment).
enum class OnsetAgreement {
  not_compared,  ///< a side is missing
  inside,        ///< inside the DEM's 90 % interval: agrees
  outside,       ///< outside the DEM's 90 % interval: disagrees
  within_bound,  ///< inside the DEM's bound or "between" range: consistent with it
  beyond_bound,  ///< outside the DEM's bound or "between" range: disagrees
  undecided,     ///< the DEM's runs do not place the onset, or a model's bound straddles
                 ///< the DEM's range
};
/// "not compared", "inside", "outside", "within bound", "beyond bound", "undecided".
std::string to_string(OnsetAgreement agreement);

/// One estimate of the model's onset against the DEM's.
struct OnsetComparison {
  OnsetAgreement outcome = OnsetAgreement::not_compared;
  /// The model's onset as compared: low = high = its estimate, or a bound (low = 0 below
  /// the model's range, high = ∞ above it) [relative load amplitude, 1].
  double low = 0.0, high = 0.0;
  /// "agrees: inside the 90 % interval", "DISAGREES: below the 90 % interval", "consistent
  /// with the bound", "not decided: the DEM's runs do not place this onset", "—"
  std::string text = "—";
  int grid_offset = INT_MAX;    ///< intervals of the sweep from the verdicts' bracket
                                ///< (INT_MAX: not comparable)
  std::string grid_text = "—";  ///< "inside", "next interval up", "3 intervals down", "—"
  [[nodiscard]] bool compared() const { return outcome != OnsetAgreement::not_compared; }
  /// Inside the DEM's interval or consistent with its bound.
  [[nodiscard]] bool agrees() const {
    return outcome == OnsetAgreement::inside || outcome == OnsetAgreement::within_bound;
  }
  [[nodiscard]] bool disagrees() const {
    return outcome == OnsetAgreement::outside || outcome == OnsetAgreement::beyond_bound;
  }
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
  OnsetComparison own;  ///< the model's own limit search against the DEM
  /// The model's 16–84 % range meets the DEM's interval or bound (false where the DEM does
  /// not place the onset)
  bool range_overlaps = false;
  RuleOnset rule;            ///< the model's onset by the DEM's rules (estimate NaN: no rate curve)
  OnsetComparison by_rules;  ///< it against the DEM
};

/// The onsets compared, by outcome.
struct AgreementCount {
  int compared = 0;      ///< onsets with both sides
  int inside = 0;        ///< inside the DEM's 90 % interval
  int within_bound = 0;  ///< consistent with the DEM's bound or "between" range
  int disagreeing = 0;   ///< outside the DEM's interval or bound
  int undecided = 0;     ///< not decided
  [[nodiscard]] int agreeing() const { return inside + within_bound; }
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
  std::vector<RunComparison> comparisons;  ///< fitting, then validation (or the input's)
  std::vector<RunView> runs;               ///< in the input's order
  std::vector<OnsetView> onsets;           ///< the DEM's onsets, or the model's alone
  std::vector<ParameterView> parameters;   ///< empty without a fit
  bool ensemble = false;                   ///< several samples at some amplitude
  std::string question;                    ///< the question the report answers, with the path
  std::string verdict;                     ///< one sentence: agree or not, and how
  /// The verdict's first words: "AGREE", "DO NOT AGREE", "UNDECIDED"; "" when no onset is
  /// compared.
  std::string agreement;
  AgreementCount counts;          ///< by the verdict's comparison
  AgreementCount own_counts;      ///< by the model's own limit search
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

/// The model's onset as compared: "0.263", "> 10" (above its range), "< 1e-08", "—".
std::string model_onset_text(const OnsetComparison& comparison);

/// "—" for NaN, "∞", or `digits` significant digits.
std::string report_number(double x, int digits = 4);
/// "(low, high]".
std::string interval_text(double low, double high);

}  // namespace shakedown::calibration
