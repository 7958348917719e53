find_package(nlohmann_json 3 REQUIRED)
shakedown_add_library(pipeline
  SOURCES compare_job.cpp console.cpp converge_job.cpp dem_limits_job.cpp dem_run_job.cpp
          demo_settings.cpp demo.cpp fit_job.cpp model_jobs.cpp model_side.cpp option_values.cpp
          report_folder.cpp sweep_job.cpp sweep_request.cpp
  PUBLIC shakedown::calibration shakedown::dem shakedown::common
  PRIVATE tomlplusplus::tomlplusplus fmt::fmt nlohmann_json::nlohmann_json
  PRECOMPILE <string> <vector> <fmt/format.h> <toml++/toml.h>)
# A program finds its examples from where it is (demo_settings.cpp): in the folder it was
# built in, the source tree's examples/ it was built from (wherever the build folder is);
# installed, <prefix>/<bindir>/shakedown → <prefix>/<datadir>/shakedown/examples.
include(GNUInstallDirs)
file(RELATIVE_PATH shakedown_examples_from_bin "/prefix/${CMAKE_INSTALL_BINDIR}"
     "/prefix/${CMAKE_INSTALL_DATADIR}/shakedown/examples")
set_source_files_properties(demo_settings.cpp PROPERTIES COMPILE_DEFINITIONS
  "SHAKEDOWN_EXAMPLES_FROM_BIN=\"${shakedown_examples_from_bin}\";SHAKEDOWN_BUILD_BIN=\"${CMAKE_RUNTIME_OUTPUT_DIRECTORY}\";SHAKEDOWN_BUILD_EXAMPLES=\"${PROJECT_SOURCE_DIR}/examples\"")
# The sweep over MPI ranks: its own target, so that the pipeline (and the Python module)
# links no MPI.
if(SHAKEDOWN_WITH_MPI)
  add_library(shakedown_pipeline_mpi sweep_job_mpi.cpp)
  add_library(shakedown::pipeline_mpi ALIAS shakedown_pipeline_mpi)
  target_link_libraries(shakedown_pipeline_mpi PUBLIC shakedown::pipeline
                        PRIVATE shakedown::dem_mpi fmt::fmt)
endif()
# The report of a finished DEM sweep folder (`dem report`, `dem sweep --report`).
target_sources(shakedown_pipeline PRIVATE sweep_report.cpp)
