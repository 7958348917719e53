#include "calibration/model_rates.hpp"

#include <algorithm>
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
      if (r.cycles.rows() > 0) p.rate = tail_mean(r.cycles.values("dgamma_dN"));
    } catch (const Error&) {
      // A failing model run leaves a gap in the curve; the report is not the place to stop.
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace shakedown::calibration
