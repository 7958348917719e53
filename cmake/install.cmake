# `cmake --install` of the libraries: the static libraries, their headers under
# include/shakedown/<module>/, and a CMake package, so that another project's
#   find_package(shakedown 0.3 REQUIRED)
#   target_link_libraries(app PRIVATE shakedown::dem)   # or ::plasticity, ::calibration
# builds against them (examples/consumer, checked by scripts/check_install.sh). The
# package finds the Debian packages the libraries need itself (shakedownConfig.cmake.in).
include(CMakePackageConfigHelpers)

set(shakedown_libraries shakedown_common shakedown_dem shakedown_plasticity
                        shakedown_calibration shakedown_pipeline)
install(TARGETS ${shakedown_libraries} EXPORT shakedownTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/shakedown)
# Only the public headers: those a module keeps in <module>/detail/ are its internals
# (included by its sources and tests only, never by a public header; scripts/check_install.sh
# checks both). The MPI sweep's headers belong to the program's targets shakedown::dem_mpi and
# shakedown::pipeline_mpi.
foreach(module common dem plasticity calibration pipeline)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${module}/
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/shakedown/${module}
          FILES_MATCHING PATTERN "*.hpp" PATTERN "sweep_mpi.hpp" EXCLUDE
          PATTERN "sweep_job_mpi.hpp" EXCLUDE PATTERN "detail" EXCLUDE)
endforeach()

set(shakedown_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/shakedown)
install(EXPORT shakedownTargets NAMESPACE shakedown:: DESTINATION ${shakedown_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/shakedownConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/shakedownConfig.cmake
                              INSTALL_DESTINATION ${shakedown_cmake_dir})
# 0.x: a minor version may change the API, so only the same minor version is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/shakedownConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/shakedownConfig.cmake
              ${PROJECT_BINARY_DIR}/shakedownConfigVersion.cmake
        DESTINATION ${shakedown_cmake_dir})
