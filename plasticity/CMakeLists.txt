add_library(shakedown_plasticity
  model.cpp
  path.cpp
  response.cpp
  integrate.cpp
  accuracy.cpp
  exact.cpp
  exact_elements.cpp
  exact_quadrature.cpp
  exact_fading.cpp
  cvode_formulation.cpp
  cvode_rate_independent.cpp
  cvode_viscoplastic.cpp
  cvode_driver.cpp
  cvode.cpp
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
shakedown_precompile(shakedown_plasticity <string> <vector> <Eigen/Dense> <fmt/format.h> <toml++/toml.h>)
