find_package(Threads REQUIRED)
shakedown_add_library(common
  SOURCES error.cpp digest.cpp table.cpp cycle_measures.cpp plot.cpp hdf5_io.cpp output.cpp
          dem_run_file.cpp parallel.cpp toml_input.cpp key_reference.cpp
  PUBLIC HDF5::HDF5 Threads::Threads tomlplusplus::tomlplusplus
  PRIVATE fmt::fmt
  PRECOMPILE <string> <vector> <fmt/format.h> <toml++/toml.h> <H5Cpp.h>)
target_compile_definitions(shakedown_common PUBLIC SHAKEDOWN_VERSION_STRING="${PROJECT_VERSION}")
