#pragma once
/// @file
/// The settings of `shakedown demo` (examples/demo.toml): a fit file plus a [demo] table
/// (scene, samples, amplitudes, which are fitted, cycles, limit samples, jobs) and a
/// [quick] table that replaces keys of both for `demo --quick`.
///
/// The keys of [demo] are demo_settings_keys() (docs/reference.md "Main-job settings");
/// [quick] takes the same keys, and [quick.<fit table>] tables merged into the fit file's
/// table of that name.
///
/// Everything else is a fit file without fit.runs and fit.validation, which the demo fills
/// in from the runs it makes. Errors name the file, the key and the allowed range.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "calibration/reference_limits.hpp"
#include "calibration/refinement.hpp"
#include "common/key_reference.hpp"

namespace shakedown::pipeline {

struct DemoSettings {
  std::string source;                ///< the settings file
  bool quick = false;                ///< its [quick] table was applied
  std::string scene;                 ///< resolved path
  std::vector<std::uint64_t> seeds;  ///< one sample each; empty: the scene's seed
  std::vector<double> amplitudes, fit_amplitudes;
  int cycles = 100;
  int limit_samples = 20;
  int jobs = 0;
  /// Refine the DEM sweep after its first pass (demo.refine > 0; needs demo.seeds): the
  /// amplitudes it adds validate the fit.
  std::optional<calibration::RefineOptions> refine;
  /// demo.reference_limits: a larger sweep's limits table, read when the settings are (a
  /// table moved or broken is an error before any run), whose onsets the report compares
  /// its own with.
  std::optional<calibration::ReferenceLimits> reference;
  toml::table fit;  ///< the fit file, without the run lists
};

/// The keys of the [demo] table (`shakedown keys settings`); read_demo_settings() allows
/// these keys only.
std::vector<input::KeyDoc> demo_settings_keys();

/// Reads and checks the settings (and with `quick` applies [quick]).
DemoSettings read_demo_settings(const std::string& path, bool quick);

/// The examples (and settings) that come with the running program: in the build folder it
/// was built in, the examples/ of the source tree it was built from (also for a build
/// outside the source tree); else the repository's examples/ beside its build tree, or
/// `<prefix>/share/shakedown/examples` of an installed one (found from /proc/self/exe, so
/// from any working directory); empty if none holds demo.toml.
std::string bundled_examples_folder();

/// Where examples/demo.toml is by default: the working directory's examples/, then
/// bundled_examples_folder(). Throws Error saying where it looked.
std::string default_demo_settings();

/// The fit file the demo hands to the fit: the settings' fit tables with fit.runs and
/// fit.validation set to the files given (relative to the report folder).
std::string demo_fit_file(const DemoSettings& settings, const std::vector<std::string>& fit_files,
                          const std::vector<std::string>& validation_files);

}  // namespace shakedown::pipeline
