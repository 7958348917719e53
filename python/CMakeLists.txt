# The Python module: the extension _shakedown (pybind11) over the libraries, and the pure
# Python package shakedown/ around it. In the build tree both land in
# <build>/python/shakedown/, so PYTHONPATH=<build>/python makes `import shakedown` work.
pybind11_add_module(shakedown_python
  bind_module.cpp
  bind_inputs.cpp
  bind_runs.cpp
  bind_calibration.cpp
  convert.cpp)
target_link_libraries(shakedown_python PRIVATE shakedown::pipeline fmt::fmt)
set_target_properties(shakedown_python PROPERTIES
  OUTPUT_NAME _shakedown
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/shakedown)
configure_file(shakedown/__init__.py ${CMAKE_CURRENT_BINARY_DIR}/shakedown/__init__.py COPYONLY)

# Installed where Debian's python3 looks under the prefix, decided when installing (the
# prefix of `cmake --install --prefix P` or of the Debian package is not the build's):
# /usr/local → lib/python3.X/dist-packages, any other prefix (/usr, the package's) →
# lib/python3/dist-packages (outside /usr and /usr/local, PYTHONPATH must name it).
# SHAKEDOWN_INSTALL_PYTHONDIR, if set, is used instead.
set(SHAKEDOWN_INSTALL_PYTHONDIR "" CACHE STRING
    "Where the Python package is installed, relative to the prefix (empty: Debian's layout)")
install(CODE "
  set(shakedown_python_dir \"${SHAKEDOWN_INSTALL_PYTHONDIR}\")
  if(NOT shakedown_python_dir)
    if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr/local\")
      set(shakedown_python_dir lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages)
    else()
      set(shakedown_python_dir lib/python3/dist-packages)
    endif()
  endif()")
install(TARGETS shakedown_python LIBRARY DESTINATION \${shakedown_python_dir}/shakedown)
install(FILES shakedown/__init__.py DESTINATION \${shakedown_python_dir}/shakedown)
