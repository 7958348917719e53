// The event-driven exact integrator (integrate.hpp). In 1D every element of the series
// form is a play operator of width R_j: its centre α_j only depends on the extremes of
// x, and within a monotone stretch of x the element's plastic strain, work, stored energy
// and dissipation are closed-form functions of the end points. The path is therefore cut
// at its breakpoints (where x may turn) and at the recorder's stop times, and each piece is
// one closed-form update: no time steps, no tolerances.
//
// Where the mean stress matters (pressure-dependent moduli, dilatancy, the stress-ratio
// form with p varying; docs/plasticity.md §5), the play operators still give every α_j and
// γ_j in closed form, and what depends on p(t) — the elastic shear strain ∫ dq/G(p), the
// plastic compaction ∫ D(η) |dγ^p|, and in the ratio form the works and the dissipation with
// their factor p — is a path integral along the stress path (rate independence: only the
// path in the (p, q) plane matters, not the speed). The paths it accepts are straight
// segments in (p, q) between breakpoints (the DEM path: p = P0 + q; tables; a constant p),
// so a piece is parametrised by λ ∈ [0, 1], (p, q) = (p_a, q_a) + λ (Δp, Δq): no time, no
// trigonometry, and the engagement of element j (x = x_s) is at a λ found in closed form.
// The piece is cut there (and where η changes sign, the kink of D) and each sub-piece
// integrated by Gauss–Legendre quadrature with kNodes nodes: the integrands are analytic on
// it, so the error falls like (length)^(2 kNodes); it is at rounding level (measured against
// CVODE at rtol 1e-12, tests/test_plasticity_exact.cpp). Where the flow feeds back into the
// surfaces (densification grows the radii with ε_c, fading weakens the recall with κ), the
// quadrature becomes collocation of an ODE in (ε_c, κ) along the piece, and the engagements
// move with ε_c (exact_densification.cpp).

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "plasticity/detail/exact_run.hpp"
#include "plasticity/integrate.hpp"

namespace shakedown::plasticity {

namespace exact_detail {

std::string ExactRun::describe(const Cause& cause, const Point& at, double t_hit) const {
  const std::string when = fmt::format(
      "t = {:.10g} (cycle {})", t_hit,
      std::min<long>(path_.cycles, static_cast<long>(std::floor(t_hit / path_.period)) + 1));
  const char* x_name = ratio_form_ ? "q/p" : "q";
  switch (cause.kind) {
    case Cause::failure_surface:
      return fmt::format(
          "incremental collapse at {}: {} reaches the failure surface (surface {}, radius {:.6g}) "
          "and the prescribed stress keeps growing",
          when, x_name, cause.element + 1, material_.radius[cause.element]);
    case Cause::saturation: {
      const int j = cause.element;
      if (j < 0) return fmt::format("incremental collapse at {}: a recall saturates", when);
      // With fading the reach is 1/(zeta(kappa) c), with densification the radius R_j(eps_c).
      const double reach = (threshold_ ? material_.threshold[j] : 0.0) +
                           1.0 / (kappa_[j] * material_.recall_factor(at.state.kappa));
      const double radius = material_.radius[j] * material_.radius_scale(at.state.eps_c);
      return fmt::format(
          "incremental collapse at {}: the recall of surface {} saturates (|alpha| -> "
          "{}1/(zeta c) = {:.6g}, |{}| -> {:.6g}) and its plastic strain grows without bound",
          when, j + 1, threshold_ ? "a + " : "", reach, x_name, radius + reach);
    }
    case Cause::stalled:
      return fmt::format(
          "numerical failure at {}: the exact integrator's steps along the path shrank without "
          "end (eps_c = {:.6g}, kappa = {:.6g}, {} = {:.6g}); run with the cvode-bdf integrator",
          when, at.state.eps_c, at.state.kappa, x_name, at.x);
    case Cause::outgrown: {
      const int j = cause.element;
      return fmt::format(
          "numerical failure at {}: densification has grown surface {} to the failure surface's "
          "radius (eps_c = {:.6g}, R_{} = {:.6g} * (1 + {} eps_c) = {:.6g}): the nested surfaces "
          "would cross; lower densification.hardening (now {})",
          when, j + 1, at.state.eps_c, j + 1, material_.radius[j], hardening_,
          material_.radius[failure_], hardening_);
    }
    case Cause::strain_limit:
      return fmt::format(
          "incremental collapse at {}: |gamma| = {:.6g} reaches the collapse "
          "strain {:.6g}",
          when, std::abs(at.state.gamma), options_.collapse_strain);
    case Cause::volume_limit:
      return fmt::format(
          "incremental collapse at {}: |eps_v| = {:.6g} reaches the collapse "
          "strain {:.6g}",
          when, std::abs(at.state.eps_v), options_.collapse_strain);
    case Cause::none:
      break;
  }
  return fmt::format("incremental collapse at {}", when);
}

Response ExactRun::run() {
  const auto start = std::chrono::steady_clock::now();
  Recorder recorder(model_, path_, options_.samples_per_cycle);
  const std::vector<double>& stops = recorder.stop_times();
  const std::vector<double> breaks = path_.breakpoints();

  Point pt;
  pt.state.p = p_start_;
  pt.state.backstress.assign(model_.size(), 0.0);
  if (memory_ > 0.0)
    for (int j = 0; j < model_.size(); ++j)
      pt.state.threshold.push_back(material_.virgin_threshold(j));
  pt.engaged.assign(model_.size(), 0);
  Point saved = pt, trial = pt;

  auto finish = [&](RunStatus status, std::string message, const State& final_state) {
    Response r = recorder.finish(status, std::move(message), "exact", final_state);
    r.steps = increments_;
    r.rhs_evaluations = evaluations_;
    r.events = pt.events;
    r.wall_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
  };
  // Advances to t; on collapse locates, by bisection in time, the last state the model can
  // carry (every failure criterion is monotone within a monotone piece of the path).
  Cause cause;
  double t_hit = 0.0;
  auto advance = [&](double t) {
    saved = pt;
    if (step(pt, t, &cause)) return true;
    double lo = saved.state.t, hi = t;
    t_hit = t;
    pt = saved;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      if (!(mid > lo && mid < hi)) break;
      trial = saved;
      Cause c;
      if (step(trial, mid, &c)) {
        lo = mid;
        pt = trial;
      } else {
        hi = t_hit = mid;
        cause = c;
      }
    }
    return false;
  };
  auto collapse = [&]() {
    std::string message = describe(cause, pt, t_hit);
    recorder.observe_extremum(pt.state);
    Response r = finish(cause.kind == Cause::outgrown || cause.kind == Cause::stalled
                            ? RunStatus::numerical_failure
                            : RunStatus::collapse,
                        std::move(message), pt.state);
    r.strain_limit = cause.kind == Cause::strain_limit || cause.kind == Cause::volume_limit;
    return r;
  };

  // The virgin state is at x = 0; a path that starts elsewhere is loaded to its start at t = 0.
  if (!advance(0.0)) return collapse();
  recorder.observe(pt.state);
  // Breakpoints within rounding of a stop time are that stop time (half periods).
  const double merge = 4.0 * kEps * path_.end_time();
  std::size_t next_break = 0;
  for (std::size_t k = 1; k < stops.size(); ++k) {
    const double t_stop = stops[k];
    while (next_break < breaks.size() && breaks[next_break] < t_stop - merge) {
      if (!advance(breaks[next_break])) return collapse();
      recorder.observe_extremum(pt.state);
      ++next_break;
    }
    while (next_break < breaks.size() && breaks[next_break] <= t_stop + merge) ++next_break;
    if (!advance(t_stop)) return collapse();
    recorder.observe(pt.state);
    if (options_.interrupt && options_.interrupt->load())
      return finish(
          RunStatus::interrupted,
          fmt::format("interrupted at t = {:.10g} after {} cycles", t_stop, recorder.cycles_done()),
          pt.state);
  }
  return finish(RunStatus::complete,
                fmt::format("complete: {} cycles, exact integrator", recorder.cycles_done()),
                pt.state);
}

}  // namespace exact_detail

namespace {

using exact_detail::ExactRun;

bool constant_channel(const Channel& c) {
  if (c.kind == Channel::Kind::cosine) return c.range == 0.0;
  return std::all_of(c.values.begin(), c.values.end(),
                     [&](double v) { return v == c.values.front(); });
}

}  // namespace

bool exact_supports(const ModelParameters& model, const LoadPath& path, std::string* why) {
  auto no = [&](std::string reason) {
    if (why) *why = std::move(reason);
    return false;
  };
  if (!model.rate_independent())
    return no(fmt::format("viscoplastic regularisation (viscosity = {} > 0)", model.viscosity));
  if (path.p.control == Control::strain)
    return no("a strain-controlled volumetric channel (eps_v prescribed instead of p)");
  // The quadrature mode (docs/plasticity.md §5): p(t) enters through K(p), G(p), D(q/p) or
  // x = q/p. It integrates stress-controlled paths from the virgin state on which p > 0 and
  // x is monotone between breakpoints.
  const bool ratio_varying = model.form == SurfaceForm::stress_ratio && !constant_channel(path.p);
  std::string term;
  if (model.elasticity.exponent != 0.0)
    term = fmt::format("pressure-dependent elastic moduli (elasticity.exponent = {})",
                       model.elasticity.exponent);
  else if (model.dilatancy.rate != 0.0)
    term = fmt::format("dilatancy (dilatancy.rate = {})", model.dilatancy.rate);
  else if (ratio_varying)
    term = "the stress_ratio form with a varying mean stress p";
  // Recall fading is integrated along each move of x under stress control (exact_fading.cpp,
  // and with the quadrature mode's terms exact_densification.cpp); the strain-controlled
  // inversion assumes closed-form strains. Densification always comes with dilatancy, a term
  // of the quadrature mode, and is integrated there (exact_densification.cpp).
  if (model.recall_fading.on() && path.q.control == Control::strain)
    return no(fmt::format(
        "recall fading (recall_fading.strain = {} > 0) on a strain-controlled shear channel "
        "(gamma prescribed)",
        model.recall_fading.strain));
  if (!term.empty()) {
    if (path.q.control == Control::strain)
      return no(term + " on a strain-controlled shear channel (gamma prescribed)");
    if (path.q.value(0.0) != 0.0)
      return no(term + fmt::format(" on a path that starts at q = {:.6g} (not the virgin q = 0)",
                                   path.q.value(0.0)));
    const double p_min = path.p.kind == Channel::Kind::cosine
                             ? std::min(path.p.base, path.p.base + path.p.range)
                             : *std::min_element(path.p.values.begin(), path.p.values.end());
    if (!(p_min > 0.0))
      return no(term + fmt::format(" on a path whose mean stress reaches p = {:.6g} <= 0", p_min));
    // The quadrature follows straight segments in (p, q) between breakpoints: p constant,
    // p and q both tables (linear between the knots of both), or both cosines of one period
    // (affine in the same phase).
    const bool same_cosine = path.p.kind == Channel::Kind::cosine &&
                             path.q.kind == Channel::Kind::cosine && path.p.period == path.q.period;
    const bool both_tables =
        path.p.kind == Channel::Kind::table && path.q.kind == Channel::Kind::table;
    if (!constant_channel(path.p) && !same_cosine && !both_tables)
      return no(term +
                " where p and q are not both tables or both the same cosine (the stress path is "
                "not a straight segment between breakpoints)");
  }
  if (why) why->clear();
  return true;
}

Response simulate_exact(const ModelParameters& model, const LoadPath& path,
                        const IntegrationOptions& options) {
  validate(model);
  std::string why;
  if (!exact_supports(model, path, &why))
    throw Error(
        fmt::format("the exact integrator does not support {}: it is outside its closed "
                    "forms; use the cvode-bdf integrator",
                    why));
  return ExactRun(model, path, options).run();
}

}  // namespace shakedown::plasticity
