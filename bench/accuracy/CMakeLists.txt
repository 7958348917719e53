# Error against run time of the DEM time integration (docs/physics.md §2.7): a whole-run driver that
# prints a table and writes CSV. It is a benchmark, not a test: it times, and is never in ctest.
add_executable(dem_accuracy dem_accuracy.cpp)
target_link_libraries(dem_accuracy PRIVATE shakedown::dem CLI11::CLI11 fmt::fmt)

# `cmake --build <build> --target run_dem_accuracy` runs the full study (about 5 minutes on one
# core) in <build>/dem_accuracy_results/; `run_dem_accuracy_quick` is the seconds-long version.
set(_dem_accuracy_results ${PROJECT_BINARY_DIR}/dem_accuracy_results)
file(MAKE_DIRECTORY ${_dem_accuracy_results})
add_custom_target(run_dem_accuracy
  COMMAND $<TARGET_FILE:dem_accuracy> --csv dem_accuracy.csv --cycles-csv dem_accuracy_cycles.csv
  WORKING_DIRECTORY ${_dem_accuracy_results}
  DEPENDS dem_accuracy
  USES_TERMINAL
  COMMENT "DEM integrator accuracy study (full) in ${_dem_accuracy_results}")
add_custom_target(run_dem_accuracy_quick
  COMMAND $<TARGET_FILE:dem_accuracy> --quick --csv dem_accuracy_quick.csv
          --cycles-csv dem_accuracy_quick_cycles.csv
  WORKING_DIRECTORY ${_dem_accuracy_results}
  DEPENDS dem_accuracy
  USES_TERMINAL
  COMMENT "DEM integrator accuracy study (quick) in ${_dem_accuracy_results}")
