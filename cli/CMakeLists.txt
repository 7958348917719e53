add_executable(shakedown
  main.cpp
  console.cpp
  validators.cpp
  dem_commands.cpp
  dem_limits_command.cpp
  model_commands.cpp
  calibration_commands.cpp
  keys_command.cpp
)
target_link_libraries(shakedown PRIVATE shakedown::dem shakedown::plasticity shakedown::calibration shakedown::pipeline CLI11::CLI11 fmt::fmt)
if(SHAKEDOWN_WITH_MPI)
  target_compile_definitions(shakedown PRIVATE SHAKEDOWN_WITH_MPI=1)
  target_link_libraries(shakedown PRIVATE shakedown::pipeline_mpi)
endif()
# `shakedown --version` says how it was built.
set_source_files_properties(main.cpp PROPERTIES COMPILE_DEFINITIONS
                            SHAKEDOWN_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
include(GNUInstallDirs)
install(TARGETS shakedown)
shakedown_precompile(shakedown <string> <vector> <CLI/CLI.hpp> <fmt/format.h> <toml++/toml.h>)
# The examples (settings of `calibrate`, scenes, models, the Slurm and Python examples), where an
# installed shakedown looks for them (pipeline::bundled_examples_folder).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/examples/
        DESTINATION ${CMAKE_INSTALL_DATADIR}/shakedown/examples
        USE_SOURCE_PERMISSIONS
        REGEX "examples/CMakeLists\\.txt$" EXCLUDE)
# `dem report` and `dem sweep --report`.
target_sources(shakedown PRIVATE dem_report_command.cpp)
