cmake_minimum_required(VERSION 3.25)
project(shakedown VERSION 0.3.0 LANGUAGES C CXX
        DESCRIPTION "DEM and nested-surface plasticity for shakedown of granular layers")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SHAKEDOWN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SHAKEDOWN_BUILD_BENCHMARKS "Build the Google Benchmark drivers in bench/" OFF)
option(SHAKEDOWN_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
option(SHAKEDOWN_FUZZ "Build the libFuzzer harnesses in fuzz/ (Clang only; preset fuzz)" OFF)
option(SHAKEDOWN_PCH "Precompile the heavy third-party headers of each target (faster builds)" ON)
option(SHAKEDOWN_WERROR "Treat warnings in the project's code as errors (the presets; CI)" OFF)
# MPI sweeps (`mpirun -n K shakedown dem sweep …`, dem/protocols/sweep_mpi.hpp): on when an
# MPI is found (Debian: libopenmpi-dev). Off, nothing in the build includes MPI.
find_package(MPI QUIET COMPONENTS CXX)
option(SHAKEDOWN_WITH_MPI "Build the MPI sweep (target shakedown::dem_mpi)" ${MPI_CXX_FOUND})
if(SHAKEDOWN_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
endif()

# The Python module (python/, `import shakedown`): on when pybind11 is found (Debian:
# pybind11-dev, python3-pybind11). Its extension links the static libraries, so they are
# compiled as position-independent code then (shakedown_add_library). The interpreter is
# Debian's /usr/bin/python3 (where python3-pybind11, numpy and pytest are), not a python3
# that comes first on PATH.
if(EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python the module is built for")
endif()
if(NOT DEFINED SHAKEDOWN_BUILD_PYTHON OR SHAKEDOWN_BUILD_PYTHON)  # not looked for when OFF
  find_package(Python 3 QUIET COMPONENTS Interpreter Development.Module)
  if(Python_FOUND)
    find_package(pybind11 2.10 CONFIG QUIET)
  endif()
endif()
option(SHAKEDOWN_BUILD_PYTHON "Build the Python module (python/, needs pybind11)" ${pybind11_FOUND})
if(SHAKEDOWN_BUILD_PYTHON)
  find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.10 CONFIG REQUIRED)
endif()

find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# The CVODE code is written against the SUNDIALS 6 API (SUNContext_Create(nullptr, …);
# 7.x changed it): 6.4 or a later 6.x.
find_package(SUNDIALS 6.4...<7 REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)
find_package(NLopt 2.7 REQUIRED)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
include(GNUInstallDirs)
add_compile_options(-Wall -Wextra -Wpedantic)
if(SHAKEDOWN_WERROR)
  add_compile_options(-Werror)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12's known false positives on libstdc++'s own string copies at -O2/-O3 (GCC bugs
    # 105329, 105651, 107138: "forming offset … out of the bounds" inside char_traits.h)
    # stay warnings; everything else is an error.
    add_compile_options(-Wno-error=array-bounds -Wno-error=stringop-overflow
                        -Wno-error=stringop-overread -Wno-error=restrict)
  endif()
endif()
# Precompiles the third-party headers given (only those of libraries the target uses): they
# are most of the compile time of a translation unit here (Eigen, CLI11, toml++, fmt, gtest).
function(shakedown_precompile target)
  if(SHAKEDOWN_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()
# One library of the project: the target shakedown_<name> and its alias shakedown::<name>
# (the name the installed package exports, cmake/install.cmake), the repository root as the
# root of its includes (installed: include/shakedown), its links and precompiled headers.
#   shakedown_add_library(<name> SOURCES … [PUBLIC …] [PRIVATE …] [PRECOMPILE …])
function(shakedown_add_library name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;PUBLIC;PRIVATE;PRECOMPILE")
  set(target shakedown_${name})
  add_library(${target} ${arg_SOURCES})
  add_library(shakedown::${name} ALIAS ${target})
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/shakedown>)
  # Position-independent with the Python module, whose extension links it. Only the
  # libraries: the programs' precompiled headers must keep the executables' flags.
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name}
                        POSITION_INDEPENDENT_CODE ${SHAKEDOWN_BUILD_PYTHON})
  target_link_libraries(${target} PUBLIC ${arg_PUBLIC} PRIVATE ${arg_PRIVATE})
  if(arg_PRECOMPILE)
    shakedown_precompile(${target} ${arg_PRECOMPILE})
  endif()
endfunction()
if(SHAKEDOWN_NATIVE)
  add_compile_options(-march=native)
  if(SHAKEDOWN_WERROR AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # On a processor with AVX-512, GCC 12 warns inside its own avx512fintrin.h that an
    # intrinsic's undefined-by-design source "may be used uninitialized" (in Eigen's vector
    # code, plasticity/exact_quadrature.cpp): a warning, not an error, there.
    add_compile_options(-Wno-error=maybe-uninitialized)
  endif()
endif()
if(SHAKEDOWN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SHAKEDOWN_FUZZ needs Clang (libFuzzer): configure with the preset "
                        "`fuzz` (clang++-14, package libfuzzer-14-dev); see scripts/fuzz.sh")
  endif()
  # Every library is instrumented for the fuzzer's coverage and the sanitizers.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(common)
add_subdirectory(dem)
add_subdirectory(plasticity)
add_subdirectory(calibration)
add_subdirectory(pipeline)
add_subdirectory(cli)
if(SHAKEDOWN_BUILD_PYTHON)
  add_subdirectory(python)
endif()
include(cmake/install.cmake)  # libraries, headers, shakedownConfig.cmake
include(cmake/package.cmake)  # the manual installed; cpack -G DEB

if(SHAKEDOWN_BUILD_TESTS)
  enable_testing()
  find_package(GTest 1.12 REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
  add_subdirectory(examples)
  if(SHAKEDOWN_BUILD_PYTHON)
    add_subdirectory(python/tests)
  endif()
endif()
if(SHAKEDOWN_FUZZ)
  add_subdirectory(fuzz)
endif()
if(SHAKEDOWN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
