add_library(shakedown_pipeline
  console.cpp
  demo_settings.cpp
  demo.cpp
  model_side.cpp
  report_folder.cpp
)
add_library(shakedown::pipeline ALIAS shakedown_pipeline)
target_include_directories(shakedown_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shakedown_pipeline
  PUBLIC shakedown::calibration shakedown::dem shakedown::common
  PRIVATE tomlplusplus::tomlplusplus fmt::fmt)
shakedown_precompile(shakedown_pipeline <string> <vector> <fmt/format.h> <toml++/toml.h>)
