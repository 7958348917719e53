find_package(nlohmann_json 3 REQUIRED)
add_library(shakedown_calibration
  dem_run.cpp
  ensemble.cpp
  backbone.cpp
  fit_spec.cpp
  fit_misfit.cpp
  fit_optimizer.cpp
  fit_parameters.cpp
  identifiability.cpp
  profile.cpp
  regimes.cpp
  report.cpp
)
add_library(shakedown::calibration ALIAS shakedown_calibration)
target_include_directories(shakedown_calibration PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shakedown_calibration
  PUBLIC shakedown::plasticity shakedown::common Eigen3::Eigen
  PRIVATE NLopt::nlopt tomlplusplus::tomlplusplus fmt::fmt nlohmann_json::nlohmann_json)
