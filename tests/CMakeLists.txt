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
  cmake_parse_arguments(T "" "TIMEOUT;PREFIX;FIXTURES" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} shakedown::pipeline GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    SHAKEDOWN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SHAKEDOWN_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(SHAKEDOWN_PCH)
    target_precompile_headers(${name} REUSE_FROM shakedown_test_pch)
  endif()
  if(T_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${T_PREFIX}"
                         PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}")
  elseif(T_FIXTURES)
    # Every test of the executable needs the fixture (a test that makes their input once).
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                         PROPERTIES TIMEOUT ${T_TIMEOUT} FIXTURES_REQUIRED ${T_FIXTURES})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${T_TIMEOUT})
  endif()
endfunction()

shakedown_add_test(test_common SOURCES test_table.cpp test_hdf5_io.cpp test_plot.cpp LIBS shakedown::common)
shakedown_add_test(test_scene SOURCES test_scene.cpp LIBS shakedown::dem)
shakedown_add_test(test_contact_law SOURCES test_contact_law.cpp LIBS shakedown::dem)
shakedown_add_test(test_dem_physics SOURCES test_dem_physics.cpp LIBS shakedown::dem)
# The pair kernel's vectors never cross a call (dem/kernel/system_step.cpp): a function with a
# simd::Vd in its signature, called between the AVX2 and the SSE2 code, would receive its
# arguments where the other did not put them. None may exist in the DEM library, in any
# build type (nm prints "__vector(" in such a signature).
add_test(NAME dem_no_vector_calls
         COMMAND sh -c "nm -C \"$1\" | grep -F '__vector(' && exit 1; exit 0" sh
                 $<TARGET_FILE:shakedown_dem>)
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
shakedown_add_test(test_plasticity_terms SOURCES test_plasticity_terms.cpp test_plasticity_threshold.cpp
                   test_plasticity_fading_exact.cpp test_plasticity_densification_exact.cpp
                   LIBS shakedown::plasticity)
shakedown_add_test(test_shakedown SOURCES test_shakedown.cpp LIBS shakedown::plasticity)
shakedown_add_test(test_model_cli SOURCES test_model_cli.cpp LIBS shakedown::plasticity)
add_dependencies(test_model_cli shakedown)
shakedown_add_test(test_calibration_fit SOURCES test_calibration_fit.cpp test_calibration_tail_rate.cpp
                   LIBS shakedown::calibration)
# test_calibration_fit runs `shakedown fit` and `shakedown compare --fit`.
add_dependencies(test_calibration_fit shakedown)
# The validation misfit against its noise: the F-test's false rejections and the decision on
# synthetic ensembles with AR(1) noise (a few seconds).
shakedown_add_test(test_validation_verdict SOURCES test_validation_verdict.cpp
                   LIBS shakedown::calibration)
shakedown_add_test(test_calibration_regimes SOURCES test_calibration_regimes.cpp LIBS shakedown::calibration)
shakedown_add_test(test_onset_estimate SOURCES test_onset_estimate.cpp LIBS shakedown::calibration)
shakedown_add_test(test_refinement SOURCES test_refinement.cpp LIBS shakedown::calibration)
shakedown_add_test(test_report SOURCES test_report.cpp LIBS shakedown::calibration)
shakedown_add_test(test_pipeline_demo SOURCES test_pipeline_demo.cpp LIBS shakedown::pipeline)
# The command line's jobs as library calls: option values, the program's console, input checks.
shakedown_add_test(test_pipeline_jobs SOURCES test_pipeline_jobs.cpp LIBS shakedown::pipeline)
# The DEM sweep's own report: runs `shakedown dem sweep --report` and `dem report`. The sweep
# every test reads is made once, by the fixture sweep_report_sweep (afresh: its folder is
# the build's own); the tests make it themselves when run without ctest.
set(shakedown_sweep_report_args --seeds 1-2 --amplitudes 0.01,0.1,0.3,0.6 -j 2 -q)
shakedown_add_test(test_sweep_report SOURCES test_sweep_report.cpp LIBS shakedown::pipeline
                   FIXTURES sweep_report_sweep)
add_dependencies(test_sweep_report shakedown)
list(JOIN shakedown_sweep_report_args " " shakedown_sweep_report_text)
target_compile_definitions(test_sweep_report PRIVATE
                           SHAKEDOWN_SWEEP_REPORT_ARGS="${shakedown_sweep_report_text}")
add_test(NAME sweep_report_sweep
         COMMAND sh -c "dir=$1 program=$2 scene=$3; shift 3; rm -rf \"$dir\" && \"$program\" dem sweep \"$scene\" \"$@\" -o \"$dir\" --report" sh
                 ${PROJECT_BINARY_DIR}/sweep_report_sweep $<TARGET_FILE:shakedown>
                 ${CMAKE_CURRENT_SOURCE_DIR}/data/sweep_report.toml ${shakedown_sweep_report_args})
set_tests_properties(sweep_report_sweep PROPERTIES FIXTURES_SETUP sweep_report_sweep)
if(SHAKEDOWN_WITH_MPI)
  target_compile_definitions(test_sweep_report PRIVATE SHAKEDOWN_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
shakedown_add_test(test_toml_input SOURCES test_toml_input.cpp LIBS shakedown::common)
# Nothing of the user's is ever deleted: runs the shakedown program against its own inputs.
shakedown_add_test(test_user_data SOURCES test_user_data.cpp LIBS shakedown::common)
add_dependencies(test_user_data shakedown)
# The hostile-input suite, twice: a few values and trials of every class in the default
# suite (label hostile), every class at full strength under label hostile_long, which the
# release test preset leaves out and `ctest --preset hostile_long` (.ci/run) runs.
shakedown_add_test(test_hostile SOURCES test_hostile.cpp LABELS hostile)
add_dependencies(test_hostile shakedown)
shakedown_add_test(test_hostile_long SOURCES test_hostile.cpp LABELS hostile_long TIMEOUT 1800
                   PREFIX "Long.")
target_compile_definitions(test_hostile_long PRIVATE SHAKEDOWN_HOSTILE_LONG=1)
add_dependencies(test_hostile_long shakedown)
# Shards of a sweep merged, and the sweep over MPI ranks (mpirun -n 2), against the sweep
# in one process; runs the shakedown program (and mpirun when built with MPI).
shakedown_add_test(test_dem_sweep_distributed SOURCES test_dem_sweep_distributed.cpp
                   LIBS shakedown::dem)
add_dependencies(test_dem_sweep_distributed shakedown)
if(SHAKEDOWN_WITH_MPI)
  target_compile_definitions(test_dem_sweep_distributed PRIVATE
                             SHAKEDOWN_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
# `shakedown --version` names the program, its version and build, and finds the examples
# beside the build tree (an installed one: scripts/check_install.sh).
add_test(NAME cli_version COMMAND shakedown --version)
set_tests_properties(cli_version PROPERTIES PASS_REGULAR_EXPRESSION
  "^shakedown ${PROJECT_VERSION} \\(${CMAKE_BUILD_TYPE} build, [^)]*\\)\nexamples: ${PROJECT_SOURCE_DIR}/examples\n")
# The key tables of docs/reference.md are what the program's key tables print (`shakedown keys
# KIND --markdown`); scripts/update_reference.sh rewrites them after a key changes.
add_test(NAME docs_reference_matches_key_tables
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/update_reference.sh --check $<TARGET_FILE:shakedown>)
# CITATION.cff names the version CMakeLists.txt builds.
add_test(NAME citation_names_the_project_version
         COMMAND grep -qx "version: \"${PROJECT_VERSION}\"" ${PROJECT_SOURCE_DIR}/CITATION.cff)
# CHANGELOG.md's newest entry is the version CMakeLists.txt builds: a release raises both.
add_test(NAME changelog_names_the_project_version
         COMMAND sh -c "grep -m1 '^## ' \"$1\" | grep -qx '## ${PROJECT_VERSION}'" sh
                 ${PROJECT_SOURCE_DIR}/CHANGELOG.md)
# ParaView output (output.paraview): a short run writes VTU/PVD, read back by VTK's Python
# reader (python3-vtk9, scripts/install-deps.sh) and checked against /snapshots (h5py).
add_test(NAME paraview_run
         COMMAND shakedown dem run ${PROJECT_SOURCE_DIR}/examples/quick_biaxial.toml
                 --set output.paraview=true --set output.snapshot_every_cycles=1
                 --set loading.cycles=3 --set grains.count=60
                 -o ${PROJECT_BINARY_DIR}/paraview_run.h5 -q)
set_tests_properties(paraview_run PROPERTIES FIXTURES_SETUP paraview_run)
add_test(NAME paraview_vtk_reads_snapshots
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_paraview.py
                 ${PROJECT_BINARY_DIR}/paraview_run.h5)
set_tests_properties(paraview_vtk_reads_snapshots PROPERTIES FIXTURES_REQUIRED paraview_run)
# The guide's force-chain picture is drawn by docs/force_chains.py from such a folder.
add_test(NAME paraview_force_chains_picture
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/docs/force_chains.py
                 ${PROJECT_BINARY_DIR}/paraview_run_paraview
                 -o ${PROJECT_BINARY_DIR}/paraview_force_chains.png)
set_tests_properties(paraview_force_chains_picture PROPERTIES FIXTURES_REQUIRED paraview_run
                     PASS_REGULAR_EXPRESSION "force_chains: wrote [^ ]+ \\(60 disks, [0-9]+ contacts\\)")
# The Debian package (cpack -G DEB), checked unpacked and never installed: its file list and
# Depends, and the unpacked program's --version and calibrate --quick from an empty folder
# (about 40 s on two cores, most of it the calibration). Label package: left out of the
# release preset's suite; `ctest --preset package` runs it.
add_test(NAME package_deb COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_package.sh ${PROJECT_BINARY_DIR})
set_tests_properties(package_deb PROPERTIES TIMEOUT 900 LABELS package RUN_SERIAL TRUE)
