shakedown_add_library(pipeline
  SOURCES console.cpp demo_settings.cpp demo.cpp model_side.cpp report_folder.cpp
  PUBLIC shakedown::calibration shakedown::dem shakedown::common
  PRIVATE tomlplusplus::tomlplusplus fmt::fmt
  PRECOMPILE <string> <vector> <fmt/format.h> <toml++/toml.h>)
# An installed program finds its examples relative to itself (demo_settings.cpp):
# <prefix>/<bindir>/shakedown → <prefix>/<datadir>/shakedown/examples.
include(GNUInstallDirs)
file(RELATIVE_PATH shakedown_examples_from_bin "/prefix/${CMAKE_INSTALL_BINDIR}"
     "/prefix/${CMAKE_INSTALL_DATADIR}/shakedown/examples")
set_source_files_properties(demo_settings.cpp PROPERTIES COMPILE_DEFINITIONS
                            SHAKEDOWN_EXAMPLES_FROM_BIN="${shakedown_examples_from_bin}")
