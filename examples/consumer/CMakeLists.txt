# A project of one's own built on an installed shakedown (sample run):
#   cmake --install build/release --prefix "$HOME/opt/shakedown"
#   cmake -S examples/consumer -B build/consumer -DCMAKE_PREFIX_PATH="$HOME/opt/shakedown"
#   cmake --build build/consumer && build/consumer/ten_cycles examples/quick_biaxial.toml
# scripts/check_install.sh does this in CI.
cmake_minimum_required(VERSION 3.25)
# C as well as C++: shakedown's package finds HDF5 with CMake's FindHDF5, which needs C.
project(shakedown_consumer LANGUAGES C CXX)

find_package(shakedown 0.3 REQUIRED)
# The libraries the package gives (this example needs only the DEM).
foreach(library dem plasticity calibration)
  if(NOT TARGET shakedown::${library})
    message(FATAL_ERROR "find_package(shakedown) gave no target shakedown::${library}")
  endif()
endforeach()

add_executable(ten_cycles ten_cycles.cpp)
target_compile_features(ten_cycles PRIVATE cxx_std_20)
target_link_libraries(ten_cycles PRIVATE shakedown::dem)
