shakedown_add_library(dem
  SOURCES scene/scene.cpp scene/scene_read.cpp scene/scene_validate.cpp scene/scene_toml.cpp
          scene/scene_reference.cpp
          kernel/contact_law.cpp kernel/contact_measures.cpp kernel/system.cpp
          kernel/system_step.cpp
          protocols/sample.cpp protocols/biaxial.cpp protocols/quasi_static.cpp
          protocols/converge.cpp protocols/sweep.cpp
          io/checkpoint.cpp io/run_files.cpp io/paraview.cpp
  PUBLIC shakedown::common tomlplusplus::tomlplusplus fmt::fmt
  PRIVATE OpenMP::OpenMP_CXX
  PRECOMPILE <string> <vector> <fmt/format.h> <toml++/toml.h> <H5Cpp.h>)
# The step's pair loop and block pass (and the lens-area energy and the contacts' stress and
# energy pass, with the same vector lens polynomial) take square roots of sums of squares:
# without errno, sqrt is one instruction with no branch (nothing in the DEM reads errno).
# Their vectors pass between always-inlined functions only, so GCC's note that such arguments
# changed ABI in GCC 4.6 (-Wpsabi) concerns no call that exists (the test dem_no_vector_calls
# checks the library for one).
# (Their flags differ from the library's precompiled header, which it therefore skips.)
set_source_files_properties(kernel/system_step.cpp kernel/contact_law.cpp
                            kernel/contact_measures.cpp
                            PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-Wno-psabi"
                            SKIP_PRECOMPILE_HEADERS ON)
# They compile their vector code for the baseline and for AVX2 with FMA (the step also for
# AVX-512). Outside a -march=native build, -ffp-contract=off keeps GCC from fusing
# multiply–adds anywhere in the library (the AVX2 and AVX-512 functions, or all of it where
# the baseline has FMA), so every kernel and the scalar contact model give the same bits; the
# lens polynomial's fused multiply–adds are explicit (std::fma, exact either way;
# docs/dem.md, "The pair kernel").
if(NOT SHAKEDOWN_NATIVE)
  target_compile_options(shakedown_dem PRIVATE -ffp-contract=off)
else()
  # Tests that compare the fused and unfused lens polynomial need to know that here GCC
  # contracts the unfused one too.
  target_compile_definitions(shakedown_dem PUBLIC SHAKEDOWN_FP_CONTRACT=1)
endif()

# The sweep over MPI ranks: its own target, so that nothing else links MPI.
if(SHAKEDOWN_WITH_MPI)
  add_library(shakedown_dem_mpi protocols/sweep_mpi.cpp)
  add_library(shakedown::dem_mpi ALIAS shakedown_dem_mpi)
  target_include_directories(shakedown_dem_mpi PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  target_link_libraries(shakedown_dem_mpi PUBLIC shakedown::common PRIVATE MPI::MPI_CXX)
endif()
