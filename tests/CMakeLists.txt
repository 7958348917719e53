# One GoogleTest executable per area; every test is discovered into ctest. Every test links
# the whole library stack, so that all compile with the same flags and share one precompiled
# header (shakedown_test_pch: gtest, Eigen, fmt, toml++, HDF5).
if(SHAKEDOWN_PCH)
  add_library(shakedown_test_pch OBJECT test_pch.cpp)
  target_link_libraries(shakedown_test_pch PRIVATE shakedown::pipeline GTest::gtest_main)
  target_compile_definitions(shakedown_test_pch PRIVATE
    SHAKEDOWN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SHAKEDOWN_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_precompile_headers(shakedown_test_pch PRIVATE <string> <vector> <gtest/gtest.h>
                            <Eigen/Dense> <fmt/format.h> <toml++/toml.h> <H5Cpp.h>)
endif()
function(shakedown_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} shakedown::pipeline GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    SHAKEDOWN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SHAKEDOWN_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(SHAKEDOWN_PCH)
    target_precompile_headers(${name} REUSE_FROM shakedown_test_pch)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

shakedown_add_test(test_common SOURCES test_table.cpp test_hdf5_io.cpp test_plot.cpp LIBS shakedown::common)
shakedown_add_test(test_scene SOURCES test_scene.cpp LIBS shakedown::dem)
shakedown_add_test(test_contact_law SOURCES test_contact_law.cpp LIBS shakedown::dem)
shakedown_add_test(test_dem_physics SOURCES test_dem_physics.cpp LIBS shakedown::dem)
shakedown_add_test(test_dem_run SOURCES test_dem_run.cpp LIBS shakedown::dem)
shakedown_add_test(test_dem_quasi_static SOURCES test_dem_quasi_static.cpp LIBS shakedown::dem)
# test_dem_run runs the shakedown program.
add_dependencies(test_dem_run shakedown)
shakedown_add_test(test_dem_checkpoint SOURCES test_dem_checkpoint.cpp LIBS shakedown::dem)
add_dependencies(test_dem_checkpoint shakedown)
shakedown_add_test(test_plasticity_model SOURCES test_plasticity_model.cpp LIBS shakedown::plasticity)
shakedown_add_test(test_plasticity_exact SOURCES test_plasticity_exact.cpp LIBS shakedown::plasticity)
# test_plasticity_cvode checks the viscoplastic Jacobian on the formulation itself (SUNDIALS types).
shakedown_add_test(test_plasticity_cvode SOURCES test_plasticity_cvode.cpp
                   LIBS shakedown::plasticity SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense)
shakedown_add_test(test_plasticity_terms SOURCES test_plasticity_terms.cpp LIBS shakedown::plasticity)
shakedown_add_test(test_shakedown SOURCES test_shakedown.cpp LIBS shakedown::plasticity)
shakedown_add_test(test_model_cli SOURCES test_model_cli.cpp LIBS shakedown::plasticity)
add_dependencies(test_model_cli shakedown)
shakedown_add_test(test_calibration_fit SOURCES test_calibration_fit.cpp LIBS shakedown::calibration)
# test_calibration_fit runs `shakedown fit` and `shakedown compare --fit`.
add_dependencies(test_calibration_fit shakedown)
shakedown_add_test(test_calibration_regimes SOURCES test_calibration_regimes.cpp LIBS shakedown::calibration)
shakedown_add_test(test_report SOURCES test_report.cpp LIBS shakedown::calibration)
shakedown_add_test(test_pipeline_demo SOURCES test_pipeline_demo.cpp LIBS shakedown::pipeline)
shakedown_add_test(test_toml_input SOURCES test_toml_input.cpp LIBS shakedown::common)
