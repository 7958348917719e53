shakedown_add_library(plasticity
  SOURCES model.cpp path.cpp response.cpp integrate.cpp accuracy.cpp
          exact.cpp exact_elements.cpp exact_quadrature.cpp exact_fading.cpp
          exact_densification.cpp
          cvode_formulation.cpp cvode_rate_independent.cpp cvode_viscoplastic.cpp
          cvode_driver.cpp cvode.cpp melan.cpp classify.cpp limits.cpp
  PUBLIC shakedown::common Eigen3::Eigen
  PRIVATE tomlplusplus::tomlplusplus fmt::fmt
          SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense
  PRECOMPILE <string> <vector> <Eigen/Dense> <fmt/format.h> <toml++/toml.h>)
