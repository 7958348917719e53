#pragma once
/// @file
/// Preparing (or loading) a DEM sample with a progress line, shared by `dem run|prepare|
/// sweep` and `demo`.

#include <string>

#include "cli/progress.hpp"
#include "dem/sample.hpp"
#include "dem/scene.hpp"

namespace shakedown::cli {

/// make_sample with a progress line; prints what is prepared and the packing obtained,
/// prefixed "shakedown <who>:". Ctrl-C during preparation throws Error (nothing written).
dem::Packing prepare_with_progress(const dem::Scene& scene, ProgressPrinter& printer,
                                   const std::string& who);

}  // namespace shakedown::cli
