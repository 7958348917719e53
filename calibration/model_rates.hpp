#pragma once
/// @file
/// The fitted model's ratcheting rate along the DEM path over a range of amplitudes: the
/// model's curve of the report's regime map (a simulation, so it lives apart from the
/// report's rendering).

#include <vector>

#include "plasticity/integrate.hpp"
#include "plasticity/model.hpp"

namespace shakedown::calibration {

/// The model's mean ratcheting rate at one amplitude.
struct RatePoint {
  double amplitude = 0.0;  ///< Δσ [1]
  double rate = 0.0;       ///< mean dγ/dN over the last third of the cycles [1] (NaN: failed)
  bool collapsed = false;  ///< the model run ended in collapse (or hit the strain cap)
};

/// Runs `model` along the DEM path (P0, period) for `cycles` cycles at each amplitude and
/// returns its mean ratcheting rate, measured as the DEM classification measures it (mean
/// dγ/dN over the last third of the cycles). Integrator: exact where it applies, else
/// `integration`. A failing run gives rate NaN (never throws for a numerical failure).
std::vector<RatePoint> model_ratcheting_rates(const plasticity::ModelParameters& model, double p0,
                                              double period, int cycles,
                                              const std::vector<double>& amplitudes,
                                              const plasticity::IntegrationOptions& integration);

}  // namespace shakedown::calibration
