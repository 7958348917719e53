#pragma once
/// @file
/// The CVODE driver (internal to plasticity/): owns the SUNDIALS objects (RAII), runs a
/// Formulation (cvode_formulation.hpp) along the path from stop time to stop time,
/// re-initialising at every event and path breakpoint, and reports to the Recorder.
/// Everything a SUNDIALS call returns is checked; a failure ends the run with
/// RunStatus::numerical_failure and a message that says what, when, and what to try.
/// Written for the SUNDIALS 6.x API (CMake asks for 6.4…<7).

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nonlinearsolver.h>

#include <memory>
#include <string>

#include "plasticity/detail/cvode_formulation.hpp"

namespace shakedown::plasticity::cvode {

class Driver {
 public:
  Driver(Formulation& formulation, const ModelParameters& model, const LoadPath& path,
         const IntegrationOptions& options);

  /// The whole run; collapse and solver failure end it with the status set.
  Response run();

 private:
  struct FreeContext {
    void operator()(SUNContext c) const { SUNContext_Free(&c); }
  };
  struct FreeVector {
    void operator()(N_Vector v) const { N_VDestroy(v); }
  };
  struct FreeMatrix {
    void operator()(SUNMatrix m) const { SUNMatDestroy(m); }
  };
  struct FreeLinearSolver {
    void operator()(SUNLinearSolver s) const { SUNLinSolFree(s); }
  };
  struct FreeNonlinearSolver {
    void operator()(SUNNonlinearSolver s) const { SUNNonlinSolFree(s); }
  };
  struct FreeCvode {
    void operator()(void* m) const { CVodeFree(&m); }
  };

  void setup(double t0);
  void restart(double t);
  void apply_root_directions();
  void check(int flag, const char* function, double t);
  void check_finite(double t);
  void accumulate_statistics();
  [[nodiscard]] double* y() const { return N_VGetArrayPointer(y_.get()); }
  [[nodiscard]] std::string describe(double t) const { return formulation_.describe(t, y()); }

  static int rhs_fn(sunrealtype t, N_Vector y, N_Vector ydot, void* data);
  static int root_fn(sunrealtype t, N_Vector y, sunrealtype* g, void* data);
  static int jac_fn(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* data, N_Vector t1,
                    N_Vector t2, N_Vector t3);
  static void error_fn(int code, const char* module, const char* function, char* msg, void* data);

  Formulation& formulation_;
  const LoadPath& path_;
  const IntegrationOptions& options_;
  Recorder recorder_;
  std::string integrator_name_;

  // Declared in creation order: destroyed in reverse (CVODE memory first, context last).
  std::unique_ptr<std::remove_pointer_t<SUNContext>, FreeContext> ctx_;
  std::unique_ptr<std::remove_pointer_t<N_Vector>, FreeVector> y_, abstol_;
  std::unique_ptr<std::remove_pointer_t<SUNMatrix>, FreeMatrix> matrix_;
  std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, FreeLinearSolver> ls_;
  std::unique_ptr<std::remove_pointer_t<SUNNonlinearSolver>, FreeNonlinearSolver> nls_;
  std::unique_ptr<void, FreeCvode> mem_;

  std::string solver_message_;  ///< the last message CVODE's error handler gave
  bool interrupted_ = false;    ///< a rate evaluation was refused because of an interrupt
  long steps_ = 0, rhs_evals_ = 0, events_ = 0;
};

}  // namespace shakedown::plasticity::cvode
