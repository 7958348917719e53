#pragma once
/// @file
/// Shakedown limits from both sides, in one include: the DEM's regimes and limits
/// (dem_regimes.hpp, with the post-compaction law of arctan_law.hpp) and the fitted model's
/// limits with their spread (model_limits.hpp).

#include "calibration/arctan_law.hpp"
#include "calibration/dem_regimes.hpp"
#include "calibration/model_limits.hpp"
