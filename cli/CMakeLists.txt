add_executable(shakedown
  main.cpp
  progress.cpp
  output_paths.cpp
  validators.cpp
  dem_commands.cpp
  model_commands.cpp
  calibration_commands.cpp
)
target_link_libraries(shakedown PRIVATE shakedown::dem shakedown::plasticity shakedown::calibration shakedown::pipeline CLI11::CLI11 fmt::fmt)
install(TARGETS shakedown)
shakedown_precompile(shakedown <string> <vector> <CLI/CLI.hpp> <fmt/format.h> <toml++/toml.h>)
