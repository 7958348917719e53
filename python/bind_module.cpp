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
  // pybind11 sets up numpy's C API on the first array it makes, inside a function-local
  // static: two threads making their first arrays at once deadlock there (one waits on the
  // static holding the GIL, the other imports numpy and needs it). Made once here, at import.
  py::array_t<double> first(0);
  static_cast<void>(first);
  bind_inputs(m);
  bind_runs(m);
  bind_calibration(m);
}
