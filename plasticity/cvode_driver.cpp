// The CVODE driver (cvode_driver.hpp): SUNDIALS objects, the run loop, error handling.

#include "plasticity/detail/cvode_driver.hpp"

#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

namespace shakedown::plasticity::cvode {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string flag_name(long flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string out = name ? name : std::to_string(flag);
  std::free(name);
  return out;
}

}  // namespace

Driver::Driver(Formulation& formulation, const ModelParameters& model, const LoadPath& path,
               const IntegrationOptions& options)
    : formulation_(formulation),
      path_(path),
      options_(options),
      recorder_(model, path, options.samples_per_cycle),
      integrator_name_(options.integrator == Integrator::cvode_adams ? "cvode-adams"
                                                                     : "cvode-bdf") {}

int Driver::rhs_fn(sunrealtype t, N_Vector y, N_Vector ydot, void* data) {
  auto* driver = static_cast<Driver*>(data);
  // Checked at every rate evaluation, not only at the output times: a stiff model can take
  // millions of steps between two samples. A refused evaluation ends CVode at once.
  if (driver->options_.interrupt && driver->options_.interrupt->load(std::memory_order_relaxed)) {
    driver->interrupted_ = true;
    return -1;
  }
  return driver->formulation_.rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
}

int Driver::root_fn(sunrealtype t, N_Vector y, sunrealtype* g, void* data) {
  static_cast<Driver*>(data)->formulation_.roots(t, N_VGetArrayPointer(y), g);
  return 0;
}

int Driver::jac_fn(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* data, N_Vector t1,
                   N_Vector t2, N_Vector /*t3*/) {
  return static_cast<Driver*>(data)->formulation_.jacobian(t, y, fy, J, t1, t2);
}

void Driver::error_fn(int code, const char* /*module*/, const char* function, char* msg,
                      void* data) {
  auto* driver = static_cast<Driver*>(data);
  if (code < 0) driver->solver_message_ = std::string(function) + ": " + msg;
}

void Driver::check(int flag, const char* function, double t) {
  if (flag >= 0) return;
  std::string message = std::string(function) + " failed with " + flag_name(flag) + " at " +
                        (y_ ? describe(t) : "t = " + number_text(t));
  if (!solver_message_.empty()) message += ": " + solver_message_;
  if (!formulation_.rhs_problem().empty())
    message += "; last refused rate evaluation: " + formulation_.rhs_problem();
  message += "; " + formulation_.suggestion();
  throw RunEnd{RunStatus::numerical_failure, message};
}

void Driver::check_finite(double t) {
  const double* v = y();
  for (int i = 0; i < formulation_.size(); ++i)
    if (!std::isfinite(v[i]))
      throw RunEnd{RunStatus::numerical_failure, "CVode returned a non-finite state (component " +
                                                     std::to_string(i) + " = " + number_text(v[i]) +
                                                     ") at " + describe(t) + "; " +
                                                     formulation_.suggestion()};
}

void Driver::accumulate_statistics() {
  long v = 0;
  check(CVodeGetNumSteps(mem_.get(), &v), "CVodeGetNumSteps", 0.0);
  steps_ += v;
  check(CVodeGetNumRhsEvals(mem_.get(), &v), "CVodeGetNumRhsEvals", 0.0);
  rhs_evals_ += v;
}

void Driver::apply_root_directions() {
  std::vector<int> directions = formulation_.root_directions();
  if (directions.empty()) return;  // both directions for every root, set once
  check(CVodeSetRootDirection(mem_.get(), directions.data()), "CVodeSetRootDirection", 0.0);
}

void Driver::setup(double t0) {
  SUNContext ctx = nullptr;
  check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create", t0);
  ctx_.reset(ctx);
  const int size = formulation_.size();
  y_.reset(N_VNew_Serial(size, ctx));
  abstol_.reset(N_VNew_Serial(size, ctx));
  if (!y_ || !abstol_) throw RunEnd{RunStatus::numerical_failure, "N_VNew_Serial failed"};
  N_VConst(0.0, y_.get());
  formulation_.absolute_tolerances(t0, N_VGetArrayPointer(abstol_.get()));

  const bool adams = options_.integrator == Integrator::cvode_adams;
  mem_.reset(CVodeCreate(adams ? CV_ADAMS : CV_BDF, ctx));
  if (!mem_) throw RunEnd{RunStatus::numerical_failure, "CVodeCreate failed"};
  void* mem = mem_.get();
  check(CVodeSetErrHandlerFn(mem, error_fn, this), "CVodeSetErrHandlerFn", t0);
  check(CVodeInit(mem, rhs_fn, t0, y_.get()), "CVodeInit", t0);
  check(CVodeSetUserData(mem, this), "CVodeSetUserData", t0);
  check(CVodeSVtolerances(mem, options_.relative_tolerance, abstol_.get()), "CVodeSVtolerances",
        t0);
  check(CVodeSetMaxNumSteps(mem, options_.max_steps), "CVodeSetMaxNumSteps", t0);
  check(CVodeSetMaxHnilWarns(mem, -1), "CVodeSetMaxHnilWarns", t0);
  if (adams) {
    // Fixed-point iteration: the rate-independent rates under stress control do not depend
    // on the state at all (one iteration converges), and the strain-controlled ones only
    // weakly; a stiff viscoplastic model is what cvode-bdf is for.
    nls_.reset(SUNNonlinSol_FixedPoint(y_.get(), 0, ctx));
    if (!nls_) throw RunEnd{RunStatus::numerical_failure, "SUNNonlinSol_FixedPoint failed"};
    check(CVodeSetNonlinearSolver(mem, nls_.get()), "CVodeSetNonlinearSolver", t0);
  } else {
    matrix_.reset(SUNDenseMatrix(size, size, ctx));
    ls_.reset(SUNLinSol_Dense(y_.get(), matrix_.get(), ctx));
    if (!matrix_ || !ls_) throw RunEnd{RunStatus::numerical_failure, "SUNLinSol_Dense failed"};
    check(CVodeSetLinearSolver(mem, ls_.get(), matrix_.get()), "CVodeSetLinearSolver", t0);
    check(CVodeSetJacFn(mem, jac_fn), "CVodeSetJacFn", t0);
  }
  check(CVodeRootInit(mem, formulation_.root_count(), root_fn), "CVodeRootInit", t0);
  check(CVodeSetNoInactiveRootWarn(mem), "CVodeSetNoInactiveRootWarn", t0);
}

void Driver::restart(double t) {
  accumulate_statistics();
  formulation_.rebase(y());
  // CVODE's own first-step estimate: seeding it with the previous segment's last step was
  // measured slower (more rejected order-1 steps after a kink).
  check(CVodeReInit(mem_.get(), t, y_.get()), "CVodeReInit", t);
}

Response Driver::run() {
  const std::vector<double>& stops = recorder_.stop_times();
  std::vector<double> breaks = path_.breakpoints();
  const double end = path_.end_time();
  breaks.push_back(end);
  State last;
  double t = 0.0;
  RunStatus status = RunStatus::complete;
  std::string message = "complete";
  bool strain_limit = false;
  try {
    setup(t);
    std::size_t b = 0;
    while (b + 1 < breaks.size() && breaks[b] <= t) ++b;
    double seg_end = breaks[b];
    formulation_.start(t, seg_end, y());
    apply_root_directions();
    check(CVodeReInit(mem_.get(), t, y_.get()), "CVodeReInit", t);
    check(CVodeSetStopTime(mem_.get(), seg_end), "CVodeSetStopTime", t);
    std::size_t next = 0;
    last = formulation_.make_state(t, y());
    if (!stops.empty() && stops[0] <= t) {
      recorder_.observe(last);
      next = 1;
    }
    double last_event_t = -kInf;
    int events_here = 0;
    std::vector<int> found(formulation_.root_count());
    while (next < stops.size()) {
      const double tout = std::min(stops[next], seg_end);
      sunrealtype tret = tout;
      int flag = CV_SUCCESS;
      // An event can land on a stop or breakpoint to within rounding; CVODE refuses an
      // output time that close to its start (CV_TOO_CLOSE), and nothing happens in between.
      if (tout - t > 1e-13 * std::max(1.0, std::abs(t))) {
        flag = CVode(mem_.get(), tout, y_.get(), &tret, CV_NORMAL);
        t = tret;
        if (flag < 0 && interrupted_) {
          status = RunStatus::interrupted;
          message = "interrupted at t = " + number_text(t);
          break;
        }
        if (flag < 0) check(flag, "CVode", tret);
        check_finite(tret);
      }
      if (flag == CV_ROOT_RETURN) {
        ++events_;
        t = tret;
        if (t - last_event_t <= 1e-12 * std::max(1.0, std::abs(t))) {
          if (++events_here > 50)
            throw RunEnd{RunStatus::numerical_failure, "event chattering: more than 50 events at " +
                                                           describe(t) + "; " +
                                                           formulation_.suggestion()};
        } else {
          events_here = 0;
        }
        last_event_t = t;
        check(CVodeGetRootInfo(mem_.get(), found.data()), "CVodeGetRootInfo", t);
        last = formulation_.make_state(t, y());
        recorder_.observe_extremum(last);
        formulation_.on_roots(t, y(), found.data());
        formulation_.decide(t, seg_end, y());
        apply_root_directions();
        restart(t);
        check(CVodeSetStopTime(mem_.get(), seg_end), "CVodeSetStopTime", t);
        continue;
      }
      t = tout;
      if (tout == stops[next]) {
        last = formulation_.make_state(t, y());
        recorder_.observe(last);
        ++next;
        if (options_.interrupt && options_.interrupt->load()) {
          status = RunStatus::interrupted;
          message = "interrupted at t = " + number_text(t);
          break;
        }
      }
      if (tout == seg_end && b + 1 < breaks.size()) {
        // A breakpoint (table knot, half period) can be a turning point: within-cycle
        // extremes must see it even when it is not an output time.
        if (next == 0 || tout != stops[next - 1])
          recorder_.observe_extremum(formulation_.make_state(t, y()));
        ++b;
        seg_end = breaks[b];
        formulation_.decide(t, seg_end, y());
        apply_root_directions();
        restart(t);
        check(CVodeSetStopTime(mem_.get(), seg_end), "CVodeSetStopTime", t);
      }
    }
    if (status == RunStatus::complete)
      message = "complete: " + std::to_string(recorder_.cycles_done()) + " cycles";
  } catch (const RunEnd& e) {
    status = e.status;
    message = e.message;
    strain_limit = e.strain_limit;
    if (y_) last = formulation_.make_state(t, y());
  }
  if (mem_) {
    long v = 0;
    if (CVodeGetNumSteps(mem_.get(), &v) >= 0) steps_ += v;
    if (CVodeGetNumRhsEvals(mem_.get(), &v) >= 0) rhs_evals_ += v;
  }
  Response response = recorder_.finish(status, message, integrator_name_, last);
  response.strain_limit = strain_limit;
  response.steps = steps_;
  response.rhs_evaluations = rhs_evals_ + formulation_.extra_rhs_evaluations();
  response.events = events_;
  return response;
}

}  // namespace shakedown::plasticity::cvode
