#include "plasticity/classify.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.hpp"

namespace shakedown::plasticity {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMaxDecades = 16.0;

double decades(double value, double threshold) {
  if (!(value > 0.0)) return kMaxDecades;
  return std::min(kMaxDecades, std::abs(std::log10(value / threshold)));
}

void check_classify_options(const ClassifyOptions& o) {
  auto positive = [](double v, const char* name, const char* range) {
    if (!(std::isfinite(v) && v > 0.0))
      throw Error(fmt::format("classify option {} = {} must be finite and {}", name, v, range));
  };
  positive(o.elastic_tolerance, "elastic_tolerance", "> 0");
  positive(o.dissipation_threshold, "dissipation_threshold", "> 0");
  positive(o.ratchet_threshold, "ratchet_threshold", "> 0");
  positive(o.convergence_tolerance, "convergence_tolerance", "> 0");
  if (o.skip_cycles < 0)
    throw Error(fmt::format("classify option skip_cycles = {} must be >= 0", o.skip_cycles));
}

/// The regime of a run that did not complete (the strain cap, a failure, an interrupt) or
/// closed no cycle; nothing for a complete run.
bool classify_stopped_run(const Response& response, const ClassifyOptions& options,
                          ShakedownClassification& c) {
  const std::size_t n = response.cycles.rows();
  // A run stopped by the strain cap at a steady, non-growing ratchet rate is ratcheting:
  // constant-rate accumulation reaches any cap given enough cycles, and calling it collapse
  // would make the collapse limit depend on the cycle count.
  if (response.status == RunStatus::collapse && response.strain_limit && n >= 4 &&
      !c.ratchet_ratio.diverging && std::isfinite(c.ratchet_ratio.limit) &&
      c.ratchet_ratio.limit > options.ratchet_threshold) {
    c.regime = Regime::ratcheting;
    c.clear = c.ratchet_ratio.converged;
    c.confidence =
        std::min(kMaxDecades, std::log10(c.ratchet_ratio.limit / options.ratchet_threshold));
    c.reason = fmt::format(
        "steady ratcheting, {:.4g} per cycle (ratchet ratio {:.4g}), until the strain reached "
        "the run's collapse_strain cap after {} cycles: {}",
        c.gamma_rate.limit, c.ratchet_ratio.limit, response.cycles_done, response.message);
    return true;
  }
  if (response.status == RunStatus::collapse) {
    c.regime = Regime::incremental_collapse;
    c.clear = true;
    c.confidence = kMaxDecades;
    c.reason = fmt::format("the run collapsed after {} cycles: {}", response.cycles_done,
                           response.message);
    return true;
  }
  if (response.status != RunStatus::complete || n == 0) {
    c.regime = Regime::undetermined;
    c.reason = n == 0 ? fmt::format("the run produced no complete cycle: {}", response.message)
                      : fmt::format("the run did not complete: {}", response.message);
    return true;
  }
  return false;
}

/// Elastic: no dissipation against the loading work and no plastic strain left, both within
/// elastic_tolerance. Sets `c` and returns true if so.
bool classify_elastic(const Response& response, const ClassifyOptions& options,
                      ShakedownClassification& c) {
  const double elastic_ratio =
      c.total_loading_work > 0.0 ? std::abs(c.total_dissipation) / c.total_loading_work : 0.0;
  const State& s = response.final_state;
  const double plastic_strain = std::hypot(s.gamma_p, s.eps_v_p);
  const double strain_scale = c.resilient_strain > 0.0 ? c.resilient_strain : 1.0;
  if (!(elastic_ratio <= options.elastic_tolerance &&
        plastic_strain <= options.elastic_tolerance * strain_scale))
    return false;
  c.regime = Regime::elastic;
  c.clear = true;
  c.confidence = std::min(decades(elastic_ratio, options.elastic_tolerance),
                          decades(plastic_strain / strain_scale, options.elastic_tolerance));
  c.reason = fmt::format(
      "no plastic flow: total dissipation / loading work = {:.3g} <= {:.3g} over {} cycles",
      elastic_ratio, options.elastic_tolerance, response.cycles.rows());
  return true;
}

/// The regime of a complete run that is not elastic, from the fitted limits of the ratchet
/// and dissipation ratios against their thresholds.
void classify_by_limits(const ClassifyOptions& options, ShakedownClassification& c) {
  const double td = options.dissipation_threshold, tr = options.ratchet_threshold;
  const SeriesFit& r = c.ratchet_ratio;
  const SeriesFit& d = c.dissipation_ratio;
  if (r.diverging && r.limit > tr) {
    c.regime = Regime::incremental_collapse;
    c.clear = false;  // confirmed only by a longer run that collapses or keeps growing
    c.confidence = decades(r.limit, tr);
    c.reason = fmt::format(
        "the strain per cycle keeps growing (ratchet ratio {:.4g}, last ratio of differences "
        "{:.4g} >= 1) after {} cycles",
        r.limit, r.ratio, c.cycles);
    return;
  }
  if (r.limit > tr) {
    c.regime = Regime::ratcheting;
    c.clear = r.limit - r.uncertainty > tr;
    c.confidence = decades(r.limit, tr);
    c.reason = fmt::format(
        "strain per cycle tends to dgamma = {:.6g} (+- {:.2g}), {:.4g} x the resilient strain > "
        "{:.3g}",
        c.gamma_rate.limit, c.gamma_rate.uncertainty, r.limit, tr);
    return;
  }
  const bool ratchet_clear = r.limit + r.uncertainty <= tr;
  const bool dissipation_clear =
      !d.diverging && (d.limit > td ? d.limit - d.uncertainty > td : d.limit + d.uncertainty <= td);
  c.clear = ratchet_clear && dissipation_clear;
  c.confidence = std::min(decades(r.limit, tr), decades(d.limit, td));
  if (d.limit > td) {
    c.regime = Regime::plastic_shakedown;
    c.reason = fmt::format(
        "closed dissipating loops: dissipation per cycle tends to {:.6g} ({:.4g} x loading work "
        "> {:.3g}) while the strain per cycle tends to {:.3g} x the resilient strain",
        c.dissipation.limit, d.limit, td, r.limit);
  } else {
    c.regime = Regime::elastic_shakedown;
    c.reason = fmt::format(
        "dissipation per cycle dies out ({:.3g} x loading work <= {:.3g}) after a total of "
        "{:.6g}; strain per cycle tends to {:.3g} x the resilient strain",
        d.limit, td, c.total_dissipation, r.limit);
  }
}

/// Fits the per-cycle series of a run's /cycles table (into `c`): the dissipation D_N and
/// its ratio to the loading work, the strain rates and the ratchet ratio, with their totals.
void fit_cycle_series(const Response& response, const ClassifyOptions& options,
                      ShakedownClassification& c) {
  const Table& t = response.cycles;
  const std::size_t n = t.rows();
  if (n == 0) return;
  const auto& dissipation =
      t.has_column("dissipation") ? t.values("dissipation") : t.values("loop_dissipation_total");
  const auto& loading = t.values("loading_work");
  const auto& resilient = t.values("resilient_strain");
  const auto& modulus = t.values("resilient_modulus");
  const auto& dgamma = t.values("dgamma_dN");
  const auto& deps_v = t.values("deps_v_dN");

  std::vector<double> work(n), resil(n);
  double work_max = 0.0, resil_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = std::isfinite(resilient[i]) ? std::abs(resilient[i]) : 0.0;
    const double q_range = std::isfinite(modulus[i]) ? std::abs(modulus[i]) * r : 0.0;
    work[i] = std::max(std::isfinite(loading[i]) ? std::abs(loading[i]) : 0.0, 0.5 * q_range * r);
    resil[i] = r;
    work_max = std::max(work_max, work[i]);
    resil_max = std::max(resil_max, r);
  }
  // A cycle with no loading work or no resilient strain is normalised by the largest of
  // the run (and by 1 if the whole run has none).
  if (work_max == 0.0) work_max = 1.0;
  if (resil_max == 0.0) resil_max = 1.0;
  std::vector<double> ratio_d(n), ratio_r(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double w = work[i] > 0.0 ? work[i] : work_max;
    const double r = resil[i] > 0.0 ? resil[i] : resil_max;
    ratio_d[i] = dissipation[i] / w;
    ratio_r[i] = std::hypot(dgamma[i], deps_v[i]) / r;
    c.total_dissipation += dissipation[i];
    c.total_loading_work += work[i];
  }
  c.resilient_strain = resil[n - 1];

  const std::size_t skip =
      n >= static_cast<std::size_t>(options.skip_cycles) + 3 ? options.skip_cycles : 0;
  auto tail = [&](const std::vector<double>& s) {
    return std::vector<double>(s.begin() + static_cast<std::ptrdiff_t>(skip), s.end());
  };
  const int first = static_cast<int>(skip) + 1;
  const double td = options.dissipation_threshold, tr = options.ratchet_threshold;
  const double conv = options.convergence_tolerance;
  // Differences 1000 times below a threshold cannot change a decision: they count as 0.
  const double w_last = work[n - 1] > 0.0 ? work[n - 1] : work_max;
  const double r_last = resil[n - 1] > 0.0 ? resil[n - 1] : resil_max;
  c.dissipation = fit_series_limit(
      "dissipation",
      response.cycles.column(t.has_column("dissipation") ? "dissipation" : "loop_dissipation_total")
          .unit,
      tail(dissipation), first, 1e-3 * td * w_last, td * w_last, conv);
  c.dissipation_ratio =
      fit_series_limit("dissipation_ratio", "1", tail(ratio_d), first, 1e-3 * td, td, conv);
  c.gamma_rate = fit_series_limit("dgamma_dN", "1", tail(dgamma), first, 1e-3 * tr * r_last,
                                  tr * r_last, conv);
  c.eps_v_rate = fit_series_limit("deps_v_dN", "1", tail(deps_v), first, 1e-3 * tr * r_last,
                                  tr * r_last, conv);
  c.ratchet_ratio =
      fit_series_limit("ratchet_ratio", "1", tail(ratio_r), first, 1e-3 * tr, tr, conv);
}

}  // namespace

// ---------------------------------------------------------------------------------------

std::string to_string(Regime regime) {
  switch (regime) {
    case Regime::elastic:
      return "elastic";
    case Regime::elastic_shakedown:
      return "elastic shakedown";
    case Regime::plastic_shakedown:
      return "plastic shakedown";
    case Regime::ratcheting:
      return "ratcheting";
    case Regime::incremental_collapse:
      return "incremental collapse";
    case Regime::undetermined:
      return "undetermined";
  }
  return "unknown";
}

SeriesFit fit_series_limit(std::string name, std::string unit, std::vector<double> values,
                           int first_cycle, double resolution, double scale,
                           double convergence_tolerance) {
  SeriesFit f;
  f.name = std::move(name);
  f.unit = std::move(unit);
  f.values = std::move(values);
  f.first_cycle = first_cycle;
  const auto& v = f.values;
  const std::size_t n = v.size();
  auto converged = [&](double limit, double u) {
    return u <= convergence_tolerance * std::max(std::abs(limit), scale);
  };
  if (n == 0) {
    f.limit = kNaN;
    f.uncertainty = kInf;
    f.method = "none";
    return f;
  }
  const double last = v[n - 1];
  if (n == 1) {
    f.limit = last;
    f.uncertainty = std::abs(last);
    f.method = "last value";
    return f;
  }
  auto diff = [&](std::size_t k) { return v[k] - v[k - 1]; };  // Δ at index k ≥ 1
  const double d2 = diff(n - 1);
  if (n == 2) {
    f.limit = last;
    f.uncertainty = std::abs(d2);
    f.converged = std::abs(d2) <= resolution;
    f.method = f.converged ? "constant" : "last value";
    return f;
  }
  const double d1 = diff(n - 2);
  f.ratio = d1 == 0.0 ? kInf : d2 / d1;
  if (std::abs(d2) <= resolution && std::abs(d1) <= resolution) {
    f.limit = last;
    f.uncertainty = std::max(std::abs(d1), std::abs(d2));
    f.ratio = 0.0;
    f.method = "constant";
    f.converged = true;
    return f;
  }
  // Growth: the last four differences all push |s| up and do not shrink, by at least 0.1 %
  // of |s| per cycle, far above integration noise (which has no such order).
  if (n >= 5) {
    const double sign = last >= 0.0 ? 1.0 : -1.0;
    bool growing = sign * d2 >= 1e-3 * std::abs(last) && std::abs(d2) > resolution;
    for (std::size_t k = n - 1; growing && k > n - 4; --k)
      growing = sign * diff(k - 1) > 0.0 && sign * diff(k) >= sign * diff(k - 1);
    if (growing) {
      f.limit = last;
      f.uncertainty = kInf;
      f.method = "last value";
      f.diverging = true;
      return f;
    }
  }
  // Aitken Δ² on the triple ending at index k: s_∞ ≈ s_k + Δ_k ρ/(1 − ρ), ρ = Δ_k/Δ_{k−1}.
  auto rho_at = [&](std::size_t k) {
    const double a = diff(k - 1);
    return a == 0.0 ? kInf : diff(k) / a;
  };
  auto aitken = [&](std::size_t k) -> std::optional<double> {
    const double rho = rho_at(k);
    if (!(std::abs(rho) < 1.0 - 1e-12)) return std::nullopt;
    return v[k] + diff(k) * rho / (1.0 - rho);
  };
  // Geometric only if consecutive ratios agree (to 0.1): integration noise gives random
  // ratios, and Aitken with a ratio near 1 would amplify it a hundredfold.
  const bool geometric =
      std::abs(f.ratio) < 1.0 - 1e-12 && (n < 4 || std::abs(rho_at(n - 2) - f.ratio) <= 0.1);
  if (geometric) {
    const double a_last = *aitken(n - 1);
    f.limit = a_last;
    // Error of the extrapolation from how the Aitken estimates themselves settle: for a
    // geometric series they agree to rounding; for a slower (power-law) approach they drift
    // and the drift, summed as a geometric tail and doubled (a 1/N² approach leaves 1.5 × the
    // summed drift), bounds the remaining error. With too few estimates, or estimates that
    // do not settle, 10 % of the extrapolation distance.
    double u = 0.1 * std::abs(a_last - last);
    if (n >= 5) {
      const std::optional<double> a1 = aitken(n - 2), a2 = aitken(n - 3);
      if (a1 && a2) {
        const double e2 = a_last - *a1, e1 = *a1 - *a2;
        if (std::max(std::abs(e1), std::abs(e2)) <= resolution)
          u = std::abs(e2);
        else if (std::abs(e2) < std::abs(e1))
          u = 2.0 * std::abs(e2) / (1.0 - std::abs(e2 / e1));
      }
    }
    f.uncertainty = u;
    f.method = "aitken";
    f.converged = converged(f.limit, u);
    return f;
  }
  // Neither settled nor geometric nor growing: scatter about a level (integration noise,
  // DEM-like wandering). The mean of the last (up to) 8 values, ± their largest deviation.
  const std::size_t k = std::min<std::size_t>(n, 8);
  double mean = 0.0;
  for (std::size_t i = n - k; i < n; ++i) mean += v[i];
  mean /= static_cast<double>(k);
  double spread = 0.0;
  for (std::size_t i = n - k; i < n; ++i) spread = std::max(spread, std::abs(v[i] - mean));
  f.limit = mean;
  f.uncertainty = spread;
  f.method = "mean";
  f.converged = converged(mean, spread);
  return f;
}

ShakedownClassification classify_response(const Response& response,
                                          const ClassifyOptions& options) {
  check_classify_options(options);
  ShakedownClassification c;
  c.status = response.status;
  c.cycles = static_cast<int>(response.cycles.rows());
  fit_cycle_series(response, options, c);
  if (classify_stopped_run(response, options, c) || classify_elastic(response, options, c))
    return c;
  classify_by_limits(options, c);
  return c;
}

// ---------------------------------------------------------------------------------------

Integrator choose_integrator(const ModelParameters& model, const LoadPath& path,
                             const ClassifiedRunOptions& options) {
  if (options.integrator) return *options.integrator;
  std::string why;
  return exact_supports(model, path, &why) ? Integrator::exact : Integrator::cvode_bdf;
}

ClassifiedRun run_until_classified(const ModelParameters& model, const LoadPath& path_shape,
                                   const ClassifiedRunOptions& options) {
  if (options.first_cycles < 3)
    throw Error(fmt::format("run option first_cycles = {} must be >= 3", options.first_cycles));
  if (options.max_cycles < options.first_cycles)
    throw Error(fmt::format("run option max_cycles = {} must be >= first_cycles = {}",
                            options.max_cycles, options.first_cycles));
  if (!(std::isfinite(options.noise_factor) && options.noise_factor >= 0.0))
    throw Error(
        fmt::format("run option noise_factor = {} must be finite and >= 0", options.noise_factor));
  check_classify_options(options.classify);

  ClassifiedRun out;
  out.integrator = choose_integrator(model, path_shape, options);
  IntegrationOptions integration = options.integration;
  integration.integrator = out.integrator;
  ClassifyOptions classify = options.classify;
  if (out.integrator != Integrator::exact) {
    const double floor = options.noise_factor * integration.relative_tolerance;
    classify.dissipation_threshold = std::max(classify.dissipation_threshold, floor);
    classify.ratchet_threshold = std::max(classify.ratchet_threshold, floor);
  }
  int cycles = options.first_cycles;
  for (;;) {
    LoadPath path = path_shape;
    path.cycles = cycles;
    out.response = simulate(model, path, integration);
    ++out.runs;
    out.cycles_simulated += out.response.cycles_done;
    out.wall_seconds += out.response.wall_seconds;
    out.classification = classify_response(out.response, classify);
    if (out.classification.clear || !out.response.complete() || cycles >= options.max_cycles) break;
    cycles = static_cast<int>(std::min<long>(2L * cycles, options.max_cycles));
  }
  return out;
}

}  // namespace shakedown::plasticity
