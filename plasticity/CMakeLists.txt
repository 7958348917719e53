add_library(shakedown_plasticity
  toml_input.cpp
  model.cpp
  path.cpp
  response.cpp
  integrate.cpp
  accuracy.cpp
  exact.cpp
  cvode_formulation.cpp
  cvode_rate_independent.cpp
  cvode_viscoplastic.cpp
  cvode_driver.cpp
  cvode.cpp
  enclosing_ball.cpp
  melan.cpp
  classify.cpp
  limits.cpp
)
add_library(shakedown::plasticity ALIAS shakedown_plasticity)
target_include_directories(shakedown_plasticity PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/shakedown>)
set_target_properties(shakedown_plasticity PROPERTIES EXPORT_NAME plasticity)
target_link_libraries(shakedown_plasticity
  PUBLIC shakedown::common Eigen3::Eigen
  PRIVATE tomlplusplus::tomlplusplus fmt::fmt
          SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
