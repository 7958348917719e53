#pragma once
/// @file
/// The fitted model's ratcheting rate along the DEM path over a range of amplitudes: the
/// model's curve of the report's regime map (a simulation, so it lives apart from the
/// report's rendering).

#include <string>
#include <vector>

#include "calibration/dem_regimes.hpp"

#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"

namespace shakedown::calibration {

/// The model's mean ratcheting rate at one amplitude, and its regime by the DEM's rules.
struct RatePoint {
  double amplitude = 0.0;  ///< Δσ [1]
  /// Mean dγ/dN over the last third of the cycles [1]; exactly 0 where it is within rounding
  /// of γ (16 ε max |γ_N|), NaN where the run failed.
  double rate = 0.0;
  bool collapsed = false;  ///< the model run ended in collapse (or hit the strain cap)
  /// The model run classified as a DEM run is (classify_dem_run on its /cycles, with the
  /// fraction of surfaces sliding standing for the fraction of sliding contacts): the same
  /// thresholds on the same measures, so the two sides' onsets mean the same thing.
  bool classified = false;
  DemRegime regime = DemRegime::viscous_shakedown;
};

/// The model's onsets by the DEM's rules, from a rate curve: for each onset k (plastic
/// shakedown, ratcheting, incremental collapse) the first grid amplitude whose regime is
/// at least k and the one before it (found = false when no grid point reaches k, or the
/// first does); estimate √(low · high). Points not classified are skipped.
struct RuleOnset {
  Onset onset = Onset::plastic_shakedown;
  std::string name;  ///< to_string(onset)
  double low = 0.0, high = 0.0, estimate = 0.0;
  bool found = false;
};
std::vector<RuleOnset> onsets_by_dem_rules(const std::vector<RatePoint>& curve);

/// Runs `model` along the DEM path (P0, period) for `cycles` cycles at each amplitude and
/// returns its mean ratcheting rate, measured as the DEM classification measures it (mean
/// dγ/dN over the last third of the cycles), and classifies each run by the DEM's rules.
/// Integrator: exact where it applies, else `integration`. A failing run gives rate NaN and
/// no regime (never throws for a numerical failure).
std::vector<RatePoint> model_ratcheting_rates(const plasticity::ModelParameters& model, double p0,
                                              double period, int cycles,
                                              const std::vector<double>& amplitudes,
                                              const plasticity::IntegrationOptions& integration);

/// The curve with points added where its onsets by the DEM's rules lie (onsets_by_dem_rules):
/// each bracket found is bisected at its geometric mean, the model run and classified there,
/// until every bracket spans at most `ratio` (high / low, > 1) or `max_runs` runs were added.
/// A grid fine enough for the regime map is too coarse for the onsets: 40 points over four
/// decades put an onset within ×1.3, wider than a well-refined DEM interval, so the two
/// could not be told apart. Returns the curve sorted by amplitude.
std::vector<RatePoint> refine_rule_onsets(const plasticity::ModelParameters& model, double p0,
                                          double period, int cycles, std::vector<RatePoint> curve,
                                          const plasticity::IntegrationOptions& integration,
                                          double ratio = 1.01, int max_runs = 60);

}  // namespace shakedown::calibration
