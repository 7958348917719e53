#include "calibration/model_rates.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.hpp"
#include "plasticity/path.hpp"

namespace shakedown::calibration {

namespace {

/// Mean over the last third (at least one value).
double tail_mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t first = v.size() - std::max<std::size_t>(1, v.size() / 3);
  double s = 0.0;
  for (std::size_t i = first; i < v.size(); ++i) s += v[i];
  return s / static_cast<double>(v.size() - first);
}

}  // namespace

std::vector<RatePoint> model_ratcheting_rates(const plasticity::ModelParameters& model, double p0,
                                              double period, int cycles,
                                              const std::vector<double>& amplitudes,
                                              const plasticity::IntegrationOptions& integration) {
  std::vector<RatePoint> out;
  for (double a : amplitudes) {
    RatePoint p;
    p.amplitude = a;
    p.rate = std::numeric_limits<double>::quiet_NaN();
    try {
      const plasticity::LoadPath path =
          plasticity::cyclic_biaxial_path(p0, a, period, std::max(cycles, 3));
      plasticity::IntegrationOptions io = integration;
      io.samples_per_cycle = 0;
      if (plasticity::exact_supports(model, path, nullptr))
        io.integrator = plasticity::Integrator::exact;
      const plasticity::Response r = plasticity::simulate(model, path, io);
      p.collapsed = r.status == plasticity::RunStatus::collapse;
      if (r.cycles.rows() > 0) {
        p.rate = tail_mean(r.cycles.values("dgamma_dN"));
        // dγ/dN is a difference of two γ_N, each rounded to ε |γ|: a mean within a few of
        // those roundings is no rate, and is reported (and drawn) as none.
        double scale = 0.0;
        for (double g : r.cycles.values("gamma")) scale = std::max(scale, std::abs(g));
        if (std::abs(p.rate) <= 16.0 * std::numeric_limits<double>::epsilon() * scale) p.rate = 0.0;
      }
      // The DEM's rules on the model's cycles: the share of surfaces sliding stands for the
      // share of sliding contacts (0: elastic, the model's "nothing slides").
      DemRun as_dem;
      as_dem.file = fmt::format("model at Δσ = {:g}", a);
      as_dem.amplitude = a;
      as_dem.cycles = static_cast<int>(r.cycles.rows());
      as_dem.collapsed = p.collapsed;
      as_dem.complete = !p.collapsed;
      as_dem.cycle_table = r.cycles;
      std::vector<double> sliding = r.cycles.values("max_active_surfaces");
      for (double& v : sliding)
        v /= static_cast<double>(std::max<std::size_t>(1, model.surfaces.size()));
      Column share;
      share.name = "sliding_fraction_max";
      share.unit = "1";
      share.description = "largest share of the surfaces sliding during the cycle";
      share.values = std::move(sliding);
      as_dem.cycle_table.columns().push_back(std::move(share));
      p.regime = classify_dem_run(as_dem).regime;
      p.classified = true;
    } catch (const Error&) {
      // A failing model run leaves a gap in the curve; the report is not the place to stop.
    }
    out.push_back(p);
  }
  return out;
}

std::vector<RatePoint> refine_rule_onsets(const plasticity::ModelParameters& model, double p0,
                                          double period, int cycles, std::vector<RatePoint> curve,
                                          const plasticity::IntegrationOptions& integration,
                                          double ratio, int max_runs) {
  require(ratio > 1.0 && std::isfinite(ratio),
          fmt::format("the model's onsets: the ratio {} must be > 1", ratio));
  const auto by_amplitude = [](const RatePoint& a, const RatePoint& b) {
    return a.amplitude < b.amplitude;
  };
  for (int added = 0; added < max_runs;) {
    std::vector<double> next;
    for (const RuleOnset& o : onsets_by_dem_rules(curve))
      if (o.found && o.high / o.low > ratio) {
        const double m = std::sqrt(o.low * o.high);
        // Two onsets in one bracket share its midpoint; a midpoint already run (its model
        // run failed, so it classified nothing) is not run again.
        const bool run = std::any_of(curve.begin(), curve.end(),
                                     [&](const RatePoint& p) { return p.amplitude == m; });
        if (m > o.low && m < o.high && !run && std::find(next.begin(), next.end(), m) == next.end())
          next.push_back(m);
      }
    if (next.empty()) break;
    if (static_cast<int>(next.size()) > max_runs - added)
      next.resize(static_cast<std::size_t>(max_runs - added));
    for (RatePoint& p : model_ratcheting_rates(model, p0, period, cycles, next, integration))
      curve.push_back(p);
    added += static_cast<int>(next.size());
  }
  std::sort(curve.begin(), curve.end(), by_amplitude);
  return curve;
}

std::vector<RuleOnset> onsets_by_dem_rules(const std::vector<RatePoint>& curve) {
  std::vector<const RatePoint*> points;
  for (const RatePoint& p : curve)
    if (p.classified) points.push_back(&p);
  std::sort(points.begin(), points.end(),
            [](const RatePoint* a, const RatePoint* b) { return a->amplitude < b->amplitude; });
  std::vector<RuleOnset> out;
  for (const Onset onset : kOnsets) {
    const int k = static_cast<int>(onset);
    RuleOnset o;
    o.onset = onset;
    o.name = to_string(onset);
    std::size_t h = 0;
    while (h < points.size() && static_cast<int>(points[h]->regime) < k) ++h;
    if (points.empty()) {
      o.estimate = std::numeric_limits<double>::quiet_NaN();
    } else if (h == points.size()) {  // above the grid
      o.low = o.high = o.estimate = points.back()->amplitude;
      o.high = std::numeric_limits<double>::infinity();
      o.estimate = points.back()->amplitude;
    } else if (h == 0) {  // at or below the grid's first point
      o.high = o.estimate = points.front()->amplitude;
    } else {
      o.low = points[h - 1]->amplitude;
      o.high = points[h]->amplitude;
      o.estimate = std::sqrt(o.low * o.high);
      o.found = true;
    }
    out.push_back(o);
  }
  return out;
}

}  // namespace shakedown::calibration
