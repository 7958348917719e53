add_library(shakedown_common
  error.cpp
  table.cpp
  cycle_measures.cpp
  plot.cpp
  hdf5_io.cpp
  output.cpp
  dem_run_file.cpp
  parallel.cpp
  toml_input.cpp
  key_reference.cpp
)
add_library(shakedown::common ALIAS shakedown_common)
target_include_directories(shakedown_common PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/shakedown>)
set_target_properties(shakedown_common PROPERTIES EXPORT_NAME common)
find_package(Threads REQUIRED)
target_link_libraries(shakedown_common PUBLIC HDF5::HDF5 Threads::Threads tomlplusplus::tomlplusplus PRIVATE fmt::fmt)
target_compile_definitions(shakedown_common PUBLIC SHAKEDOWN_VERSION_STRING="${PROJECT_VERSION}")
shakedown_precompile(shakedown_common <string> <vector> <fmt/format.h> <toml++/toml.h> <H5Cpp.h>)
