# The Debian package: `cpack -G DEB` in a build folder makes shakedown_<version>_<arch>.deb
# from the install tree under /usr: the program, the examples, the static libraries with
# their headers and CMake package, the Python module, and the manual (docs/, README, the
# changelog, the licence) in share/doc/shakedown. Its Depends are the shared libraries the program and the
# Python module link, as dpkg-shlibdeps finds them (dpkg-dev). scripts/check_package.sh
# builds and checks it without installing it.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/CHANGELOG.md
              ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/CITATION.cff
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME shakedown)
set(CPACK_PACKAGE_VENDOR "the shakedown authors")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION
    "A 2D discrete-element biaxial test of frictional disks under cyclic load, a continuum
nested-surface kinematic-hardening model with Melan's check and its shakedown limits, and
their calibration; the program shakedown, its examples, the C++ libraries and the Python
module (import shakedown).")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # shakedown_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "the shakedown authors")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# Used at run time, not linked: gnuplot draws the reports' plots (without it they are
# warnings). The Python module is built for this python3 only (another one cannot import
# its extension), so that python3 is a dependency; numpy is what it hands out.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS gnuplot-nox)
if(SHAKEDOWN_BUILD_PYTHON)
  math(EXPR next_minor "${Python_VERSION_MINOR} + 1")
  set(CPACK_DEBIAN_PACKAGE_DEPENDS
      "python3 (>= ${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}), python3 (<< ${Python_VERSION_MAJOR}.${next_minor}), python3-numpy")
endif()
include(CPack)
