#pragma once
/// @file
/// What the bindings share: tables as dicts of numpy arrays, `--set`-style overrides from a
/// dict, Ctrl-C while a run holds no GIL, and Python callbacks called from C++ (also from
/// worker threads) whose exceptions stop the run and are raised when it returns.

#include <atomic>
#include <csignal>
#include <exception>
#include <initializer_list>
#include <mutex>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "common/table.hpp"

namespace shakedown::python {

namespace py = pybind11;

/// A table as {column name: 1-D float64 array}, in column order (a copy).
py::dict table_columns(const Table& table);
/// A table's units as {column name: unit}.
py::dict table_units(const Table& table);
/// {"history": …, "cycles": …} of the units of two tables.
py::dict units_of(const Table& history, const Table& cycles);
/// A 1-D float64 array holding `values` (a copy).
py::array_t<double> to_array(const std::vector<double>& values);

/// The `--set` strings of a dict {"loading.cycles": 5, "contact.normal_law": "linear"}:
/// "key=value", the value written as the command line would be (booleans true/false,
/// numbers with 17 digits, strings as given, so "[1, 2]" is TOML text too; a list, tuple or
/// numpy array as a TOML array, its strings quoted). None gives no overrides.
std::vector<std::string> override_strings(const py::object& overrides);

/// The flags of one guarded call: `stop` is what the libraries poll; `signal` says Ctrl-C set
/// it (not only a callback that raised). Lock-free atomics: the signal handler sets them.
struct InterruptFlags {
  std::atomic<bool> stop{false};
  std::atomic<bool> signal{false};
};

/// While alive, SIGINT (Ctrl-C) sets interrupted() instead of reaching Python's handler,
/// which cannot run while a long C++ call holds no GIL: the flag is what the CLI's handler
/// sets, and the libraries stop at their next check (a DEM run after the current step
/// batch, a fit with its best point so far, the model at its next stop time). Once the call
/// has written what it had, raise_if_signalled() hands the signal on to Python. Installed
/// only on the interpreter's main thread, where Python delivers signals; the previous handler
/// is put back on destruction. Each guard has its own flags: Ctrl-C sets every live guard's,
/// a callback that raised (stop()) only its own call's, so calls in other threads go on.
class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

  /// The flag the libraries poll (RunOptions::interrupt, FitOptions::interrupt, …).
  [[nodiscard]] const std::atomic<bool>* flag() const;
  [[nodiscard]] bool interrupted() const;
  /// Ctrl-C stopped the call (rather than only a callback that raised).
  [[nodiscard]] bool signalled() const;
  /// The guard is on the interpreter's main thread (its handler is installed).
  [[nodiscard]] bool on_main_thread() const { return installed_; }
  /// Stops the run as Ctrl-C does (a callback that raised).
  void stop() const;

 private:
  mutable InterruptFlags flags_;  // stop() sets them on a const guard too
  int slot_ = -1;  ///< its place among the flags the signal handler sets (−1: none free)
  struct sigaction previous_ {};
  bool installed_ = false;
};

/// After a call that Ctrl-C stopped has written what it had (its files marked incomplete),
/// hands the SIGINT on to Python as if it arrived now (call with the GIL held). On the main
/// thread Python's SIGINT handler runs (PyErr_SetInterrupt, then PyErr_CheckSignals): by
/// default it raises KeyboardInterrupt, which gets `what` (what the call kept) as its
/// message; a script's own handler runs instead, and if it raises nothing this returns and
/// the call returns its result, marked interrupted. On another thread it returns: the
/// signal reached a call on the main thread too, and that one raises.
void raise_if_signalled(const InterruptGuard& guard, const std::string& what);

/// A Python callable called from C++ with the GIL taken (from any thread, one call at a
/// time). An exception it raises is kept, stops the run through `guard`, and is raised by
/// rethrow() once the run has returned; further calls are skipped.
class Callback {
 public:
  Callback(py::object function, const InterruptGuard& guard);
  /// Calls the function with `args` unless it is None or an earlier call raised.
  template <typename... Args>
  void operator()(Args&&... args) const {
    call_with([&] { return py::make_tuple(std::forward<Args>(args)...); });
  }
  /// The same with the arguments as a tuple that `make()` builds once the GIL is held.
  template <typename Make>
  void call_with(Make&& make) const {
    if (function_.is_none()) return;
    // The lock before the GIL: a thread waiting for the lock must not hold the GIL, which
    // the calling thread may give up in the middle of the function.
    const std::lock_guard<std::mutex> lock(mutex_);
    const py::gil_scoped_acquire gil;
    if (error_) return;
    try {
      function_(*make());
    } catch (...) {
      error_ = std::current_exception();
      guard_->stop();
    }
  }
  [[nodiscard]] bool active() const { return !function_.is_none(); }
  /// Raises what the function raised, if it did (call with the GIL held).
  void rethrow() const;

 private:
  py::object function_;
  const InterruptGuard* guard_;
  mutable std::mutex mutex_;
  mutable std::exception_ptr error_;
};

/// Runs `work` without the GIL under `guard`, then raises what a callback raised. The caller
/// then calls raise_if_signalled() once it has what the call returns. An Error the run
/// throws after a Ctrl-C (a limit search, a sample preparation stop by throwing) becomes
/// KeyboardInterrupt with its message (through Python's handler on the main thread).
template <typename Work>
auto run_released(const InterruptGuard& guard, std::initializer_list<const Callback*> callbacks,
                  Work&& work) {
  try {
    auto result = [&] {
      const py::gil_scoped_release released;
      return work();
    }();
    for (const Callback* c : callbacks) c->rethrow();
    return result;
  } catch (const py::error_already_set&) {
    throw;
  } catch (const std::exception& e) {
    for (const Callback* c : callbacks) c->rethrow();
    if (guard.interrupted()) {
      raise_if_signalled(guard, e.what());
      // There is no result to return: a script's handler that raised nothing, or a call on
      // another thread, still ends here.
      PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
      throw py::error_already_set();
    }
    throw;
  }
}

/// The module's parts (bind_*.cpp).
void bind_inputs(py::module_& m);
void bind_runs(py::module_& m);
void bind_calibration(py::module_& m);

}  // namespace shakedown::python
