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
if(SHAKEDOWN_WITH_MPI)
  target_sources(shakedown PRIVATE sweep_mpi_command.cpp)
  target_compile_definitions(shakedown PRIVATE SHAKEDOWN_WITH_MPI=1)
  target_link_libraries(shakedown PRIVATE shakedown::dem_mpi)
endif()
install(TARGETS shakedown)
