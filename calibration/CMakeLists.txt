find_package(nlohmann_json 3 REQUIRED)
# Boost.Math's Fisher F quantile (validation_verdict.cpp), header-only: needed to build, not
# by the libraries' users (so kept out of the exported targets).
find_package(Boost 1.74 REQUIRED CONFIG COMPONENTS headers)
shakedown_add_library(calibration
  SOURCES dem_run.cpp ensemble.cpp backbone.cpp fit_spec.cpp fit_misfit.cpp fit_optimizer.cpp
          fit_parameters.cpp parameter_table.cpp identifiability.cpp profile.cpp
          model_rates.cpp arctan_law.cpp dem_regimes.cpp model_limits.cpp onset_estimate.cpp
          refinement.cpp reference_limits.cpp tail_rate.cpp validation_verdict.cpp
          report.cpp report_data.cpp report_document.cpp report_json.cpp report_plots.cpp
          report_sections.cpp
  PUBLIC shakedown::plasticity shakedown::common Eigen3::Eigen
  PRIVATE NLopt::nlopt tomlplusplus::tomlplusplus fmt::fmt nlohmann_json::nlohmann_json
          $<BUILD_INTERFACE:Boost::headers>
  PRECOMPILE <string> <vector> <Eigen/Dense> <fmt/format.h> <nlohmann/json.hpp> <toml++/toml.h>
             <H5Cpp.h>)
# The DEM sweep's own report (sweep_report.hpp) and the power law of its Λ.
target_sources(shakedown_calibration PRIVATE power_law.cpp sweep_report.cpp sweep_report_plots.cpp
                                             sweep_report_json.cpp)
