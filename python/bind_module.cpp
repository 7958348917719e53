// The extension module _shakedown; the package shakedown/ (__init__.py) is its public face.
#include <pybind11/pybind11.h>

#include "common/error.hpp"
#include "common/version.hpp"
#include "python/convert.hpp"

PYBIND11_MODULE(_shakedown, m) {
  namespace py = pybind11;
  using namespace shakedown::python;
  m.doc() = "shakedown's libraries from Python (see the package shakedown)";
  m.attr("__version__") = shakedown::kVersion;
  // An input or run error: the sentence the command line prints. Registered before its
  // subclass, so that the subclass's translator (tried first) sees NumericalFailure.
  auto& error = py::register_exception<shakedown::Error>(m, "Error", PyExc_RuntimeError);
  py::register_exception<shakedown::NumericalFailure>(m, "NumericalFailure", error.ptr());
  bind_inputs(m);
  bind_runs(m);
  bind_calibration(m);
}
