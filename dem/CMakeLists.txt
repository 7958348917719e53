add_library(shakedown_dem
  scene.cpp
  contact_law.cpp
  system.cpp
  system_step.cpp
  sample.cpp
  biaxial.cpp
  checkpoint.cpp
  quasi_static.cpp
  converge.cpp
  sweep.cpp
)
add_library(shakedown::dem ALIAS shakedown_dem)
# The step's pair loop takes square roots of sums of squares: without errno, sqrt is one
# instruction with no branch (nothing in the DEM reads errno).
# (Its flags differ from the library's precompiled header, which it therefore skips.)
set_source_files_properties(system_step.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno
                            SKIP_PRECOMPILE_HEADERS ON)
target_include_directories(shakedown_dem PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shakedown_dem
  PUBLIC shakedown::common tomlplusplus::tomlplusplus fmt::fmt
  PRIVATE OpenMP::OpenMP_CXX)
shakedown_precompile(shakedown_dem <string> <vector> <fmt/format.h> <toml++/toml.h> <H5Cpp.h>)
