// The misfit (calibration/fit.hpp, "Misfit"): the runs grouped into ensembles, their scales,
// the model run once per group along its path and the residuals of the compared measures.
#include "calibration/detail/fit_misfit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <thread>

#include <sched.h>

#include "calibration/dem_regimes.hpp"
#include "calibration/detail/tail_rate.hpp"
#include "common/dem_run_file.hpp"
#include "common/error.hpp"
#include "common/parallel.hpp"

namespace shakedown::calibration {

std::string to_string(EnsembleCentre centre) {
  return centre == EnsembleCentre::median ? "median" : "mean";
}

namespace detail {

double weight(const FitSpec& spec, int m) {
  switch (m) {
    case 0:
      return spec.weight_gamma;
    case 1:
      return spec.weight_dgamma_dN;
    case 2:
      return spec.weight_resilient_strain;
    case 3:
      return spec.weight_loop_dissipation;
    case 4:
      return spec.weight_eps_v;
    case kLoops:
      return spec.weight_loops;
    case kTailRate:
      return spec.weight_tail_rate;
    default:
      return spec.weight_collapse;
  }
}

namespace {

/// Relative agreement of two loading values (common/dem_run_file.hpp).
bool agree(double a, double b) {
  return run_file::same_loading_value(a, b);
}

bool same_channel(const plasticity::Channel& a, const plasticity::Channel& b) {
  if (a.control != b.control || a.kind != b.kind || !agree(a.base, b.base) ||
      !agree(a.range, b.range) || !agree(a.period, b.period) || a.times.size() != b.times.size() ||
      a.values.size() != b.values.size())
    return false;
  for (std::size_t i = 0; i < a.times.size(); ++i)
    if (!agree(a.times[i], b.times[i])) return false;
  for (std::size_t i = 0; i < a.values.size(); ++i)
    if (!agree(a.values[i], b.values[i])) return false;
  return true;
}

/// Whether `b` is another sample of the loading of `a`: the same amplitude, P0 and period,
/// the same applied path, the same cycles (and collapse), and, where loops are compared,
/// history samples at the same times. The model then runs once for both.
bool same_loading(const FitSpec& spec, const DemRun& a, const DemRun& b) {
  // Runs that collapsed in their first cycle compare their collapse only: one loading when
  // that is compared, else nothing to group.
  const bool first_cycle_collapses =
      a.cycles == 0 && a.collapsed && b.collapsed && weight(spec, kCollapse) > 0.0;
  if (!first_cycle_collapses && (a.cycles <= 0 || b.cycles <= 0)) return false;
  if (a.cycles != b.cycles || a.collapsed != b.collapsed || a.stress_unit != b.stress_unit ||
      a.time_unit != b.time_unit || !agree(a.amplitude, b.amplitude) || !agree(a.p0, b.p0) ||
      !agree(a.period, b.period) || !agree(a.path.period, b.path.period) ||
      !same_channel(a.path.p, b.path.p) || !same_channel(a.path.q, b.path.q))
    return false;
  if (spec.weight_loops > 0.0 && !first_cycle_collapses) {
    if (a.samples_per_cycle != b.samples_per_cycle || a.history.rows() != b.history.rows())
      return false;
    if (a.history.has_column("t") && b.history.has_column("t")) {
      const auto& ta = a.history.values("t");
      const auto& tb = b.history.values("t");
      for (std::size_t i = 0; i < ta.size(); ++i)
        if (std::abs(ta[i] - tb[i]) > 1e-9 * a.period) return false;
    }
  }
  return true;
}

/// How many of a group's `cycles` are compared: N = first_cycle … cycles.
int compared_cycle_count(const FitSpec& spec, int cycles) {
  return std::max(0, cycles - spec.first_cycle + 1);
}

/// RMS over the compared cycles N ≥ first_cycle of `v` (index N − 1).
double rms_from(const std::vector<double>& v, int first_cycle, int cycles) {
  double sum = 0.0;
  int count = 0;
  for (int N = first_cycle; N <= cycles; ++N, ++count) sum += v[N - 1] * v[N - 1];
  return count > 0 ? std::sqrt(sum / count) : 0.0;
}

/// The centre (mean or median) over the members (columns of `samples`, one row per point)
/// and the RMS over the points of the sample standard deviation.
void centre_and_noise(const std::vector<std::vector<double>>& samples, EnsembleCentre how,
                      std::vector<double>& centre, double& noise) {
  const std::size_t n = samples.size(), points = samples.front().size();
  centre.assign(points, 0.0);
  std::vector<double> column(n);
  double variance_sum = 0.0;
  for (std::size_t i = 0; i < points; ++i) {
    double sum = 0.0;
    for (const auto& s : samples) sum += s[i];
    const double mean = sum / static_cast<double>(n);
    double squares = 0.0;
    for (const auto& s : samples) squares += (s[i] - mean) * (s[i] - mean);
    variance_sum += squares / static_cast<double>(n - 1);
    centre[i] = mean;
    if (how == EnsembleCentre::median && n > 2) {
      for (std::size_t k = 0; k < n; ++k) column[k] = samples[k][i];
      std::sort(column.begin(), column.end());
      centre[i] = n % 2 == 1 ? column[n / 2] : 0.5 * (column[n / 2 - 1] + column[n / 2]);
    }
  }
  noise = points > 0 ? std::sqrt(variance_sum / static_cast<double>(points)) : 0.0;
}

/// Each member's deviation from the members' mean at every point (rows of `samples` are the
/// members), point-major: out[i n + k] for point i, member k.
std::vector<double> deviations_from_mean(const std::vector<std::vector<double>>& samples) {
  const std::size_t n = samples.size(), points = samples.front().size();
  std::vector<double> out(points * n);
  for (std::size_t i = 0; i < points; ++i) {
    double mean = 0.0;
    for (const auto& s : samples) mean += s[i];
    mean /= static_cast<double>(n);
    for (std::size_t k = 0; k < n; ++k) out[i * n + k] = samples[k][i] - mean;
  }
  return out;
}

/// The cycle numbers 1 … cycles: the abscissa of the tail rates.
std::vector<double> cycle_numbers(int cycles) {
  std::vector<double> N(static_cast<std::size_t>(std::max(0, cycles)));
  std::iota(N.begin(), N.end(), 1.0);
  return N;
}

/// The first cycle of a group's tail rate: the DEM classification's tail (dem_regimes.hpp)
/// from first_cycle on, or 0 when that leaves fewer than 3 cycles (no error can be had).
int tail_first_cycle(const FitSpec& spec, int cycles) {
  if (cycles <= 0) return 0;
  const auto tail = static_cast<int>(
      tail_length(static_cast<std::size_t>(cycles), DemClassifyOptions{}.tail_cycles));
  const int first = std::max(spec.first_cycle, cycles - tail + 1);
  return cycles - first + 1 >= 3 ? first : 0;
}

/// The group's DEM tail rate and the error of it (PreparedGroup::dem_tail_rate), for an
/// ensemble the spread of its members' rates (noise[kTailRate]), and the data's size before
/// the floor (relative_scale[kTailRate]): the RMS of the members' rates, |r| for one run.
void prepare_tail_rate(const FitSpec& spec, PreparedGroup& g) {
  g.tail_first = tail_first_cycle(spec, g.cycles);
  if (g.tail_first == 0) return;
  const std::vector<double> N = cycle_numbers(g.cycles);
  const auto i0 = static_cast<std::size_t>(g.tail_first - 1);
  const auto i1 = static_cast<std::size_t>(g.cycles);
  std::vector<std::vector<double>> rates;  // one "point" per member, for centre_and_noise
  double error_squares = 0.0;              // Σ s_r² over the members
  double rate_squares = 0.0;               // Σ r² over the members
  for (const DemRun* r : g.members) {
    const TailRate t = tail_rate(N, r->cycle_table.values("gamma"), i0, i1);
    rates.push_back({t.rate});
    rate_squares += t.rate * t.rate;
    if (std::isfinite(t.std_error)) error_squares += t.std_error * t.std_error;
  }
  const std::size_t n = g.members.size();
  // The members' RMS rather than the centre's |d|: samples that ratchet in opposite senses
  // have a centre near 0, which as a scale would make the relative residual of any model,
  // and the noise floor, explode; the RMS is the typical size of the rates measured.
  g.relative_scale[kTailRate] = std::sqrt(rate_squares / static_cast<double>(n));
  if (n == 1) {
    g.dem_tail_rate = rates.front().front();
    g.dem_tail_rate_error = std::sqrt(error_squares);
    return;
  }
  // The spread between the samples holds their own errors (E σ_r² = mean s_r² + the
  // samples' true spread), but 2–5 samples can agree by chance more closely than those
  // errors allow: the variance of the centre is then taken from the errors.
  std::vector<double> centre;
  centre_and_noise(rates, spec.centre, centre, g.noise[kTailRate]);
  g.deviations[kTailRate] = deviations_from_mean(rates);
  g.dem_tail_rate = centre.front();
  const double spread = g.noise[kTailRate];
  const double variance = std::max(spread * spread, error_squares / static_cast<double>(n));
  const double error_factor =
      spec.centre == EnsembleCentre::median && n > 2 ? std::sqrt(std::numbers::pi / 2.0) : 1.0;
  g.dem_tail_rate_error = error_factor * std::sqrt(variance / static_cast<double>(n));
}

/// The DEM's strain at a collapse (PreparedGroup::dem_collapse_strain): max(|γ|, |ε_v|) at
/// the last history row, where the run passed its cap, or without a history at its last
/// complete cycle (a lower bound of it); an ensemble's the mean over its members (they
/// collapsed in the same cycle: same_loading).
void prepare_collapse(PreparedGroup& g) {
  g.collapsed = g.members.front()->collapsed;
  if (!g.collapsed) return;
  double sum = 0.0;
  for (const DemRun* r : g.members) {
    double strain = 0.0;
    const Table& t =
        r->history.rows() > 0 && r->history.has_column("gamma") && r->history.has_column("eps_v")
            ? r->history
            : r->cycle_table;
    if (t.rows() > 0 && t.has_column("gamma") && t.has_column("eps_v"))
      strain = std::max(std::abs(t.values("gamma").back()), std::abs(t.values("eps_v").back()));
    require(std::isfinite(strain) && strain > 0.0,
            fmt::format("{}: the run collapsed, but its last strain (|γ|, |ε_v| at the last "
                        "history row) is {}: misfit.weights.collapse needs it finite and > 0",
                        r->file, strain));
    sum += strain;
  }
  g.dem_collapse_strain = sum / static_cast<double>(g.members.size());
}

/// The cores this process may run on (its CPU affinity: `taskset -c 1` gives 1), at least 1.
int usable_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) return std::max(1, CPU_COUNT(&set));
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace

Prepared prepare(const FitSpec& spec, const std::vector<DemRun>& runs) {
  Prepared out;
  out.threads = spec.threads > 0 ? spec.threads : usable_cores();
  for (const DemRun& run : runs)
    if (run.cycles > 0) {
      for (const char* name : kCycleColumn) {
        if (!run.cycle_table.has_column(name))
          throw Error(fmt::format("{}: /cycles has no column {}", run.file, name));
        if (static_cast<int>(run.cycle_table.values(name).size()) < run.cycles)
          throw Error(fmt::format("{}: /cycles has {} rows, /meta cycles_done = {}", run.file,
                                  run.cycle_table.values(name).size(), run.cycles));
      }
      if (spec.weight_loops > 0.0 && spec.first_cycle <= run.cycles &&
          (run.history.rows() == 0 || !run.history.has_column("t") ||
           !run.history.has_column("gamma")))
        throw Error(
            fmt::format("{}: misfit.weights.loops > 0 needs /history with t and gamma", run.file));
    }
  // Groups: each run joins the first group whose first member has its loading.
  for (std::size_t i = 0; i < runs.size(); ++i) {
    PreparedGroup* group = nullptr;
    for (PreparedGroup& g : out.groups)
      if (same_loading(spec, *g.members.front(), runs[i])) group = &g;
    if (!group) {
      out.groups.emplace_back();
      group = &out.groups.back();
      group->cycles = runs[i].cycles;
    }
    group->members.push_back(&runs[i]);
    group->indices.push_back(static_cast<int>(i));
  }
  double largest[kMeasures] = {};
  for (PreparedGroup& g : out.groups) {
    const DemRun& first = *g.members.front();
    const std::size_t n = g.members.size();
    if (weight(spec, kCollapse) > 0.0) prepare_collapse(g);
    if (g.cycles <= 0) continue;
    for (int m = 0; m < kCycleMeasures; ++m) {
      if (n == 1) {
        g.dem.push_back(first.cycle_table.values(kCycleColumn[m]));
        g.dem.back().resize(g.cycles);
      } else {
        // Centre and noise over the compared cycles only (the earlier ones are not compared).
        std::vector<std::vector<double>> samples;
        for (const DemRun* r : g.members) {
          const auto& v = r->cycle_table.values(kCycleColumn[m]);
          samples.emplace_back(
              v.begin() + (spec.first_cycle - 1 < g.cycles ? spec.first_cycle - 1 : g.cycles),
              v.begin() + g.cycles);
        }
        std::vector<double> centre;
        if (samples.front().empty()) {
          g.noise[m] = 0.0;
        } else {
          centre_and_noise(samples, spec.centre, centre, g.noise[m]);
          g.deviations[m] = deviations_from_mean(samples);
        }
        g.dem.emplace_back(g.cycles, 0.0);
        std::copy(centre.begin(), centre.end(), g.dem.back().end() - centre.size());
      }
      g.relative_scale[m] = rms_from(g.dem[m], spec.first_cycle, g.cycles);
    }
    prepare_tail_rate(spec, g);
    g.relative_scale[kLoops] = g.relative_scale[2];  // loops: scaled by the resilient strain
    if (spec.weight_loops > 0.0 && spec.first_cycle <= g.cycles) {
      const auto& t = first.history.values("t");
      g.samples = first.samples_per_cycle;
      if (g.samples <= 0) {  // infer: the rows within the first cycle
        g.samples = 0;
        for (double ti : t)
          if (ti > 0.0 && ti <= first.period * (1.0 + 1e-12)) ++g.samples;
      }
      for (std::size_t i = 0; i < t.size(); ++i) {
        const double cycle_position = t[i] / first.period;
        const int N = static_cast<int>(std::ceil(cycle_position - 1e-9));
        if (N < spec.first_cycle || N > g.cycles) continue;
        if ((N - spec.first_cycle) % spec.loop_every != 0) continue;
        g.loop_points.emplace_back(i, N);
      }
      // γ(t) − γ at the cycle's start, per member at the same rows (same_loading).
      std::vector<std::vector<double>> samples;
      for (const DemRun* r : g.members) {
        const auto& gamma = r->history.values("gamma");
        const auto& cycle_gamma = r->cycle_table.values("gamma");
        std::vector<double> v;
        for (const auto& [row, N] : g.loop_points)
          v.push_back(gamma[row] - (N >= 2 ? cycle_gamma[N - 2] : 0.0));
        samples.push_back(std::move(v));
      }
      if (n == 1)
        g.dem_loop = samples.front();
      else if (!g.loop_points.empty()) {
        centre_and_noise(samples, spec.centre, g.dem_loop, g.noise[kLoops]);
        g.deviations[kLoops] = deviations_from_mean(samples);
      }
    }
    for (int m = 0; m < kMeasures; ++m) largest[m] = std::max(largest[m], g.relative_scale[m]);
  }
  for (PreparedGroup& g : out.groups)
    for (int m = 0; m < kMeasures; ++m) {
      double& s = g.relative_scale[m];
      if (m == kCollapse) {  // a residual in decades of strain: its scale is 1
        s = g.collapsed ? 1.0 : 0.0;
        g.scale[m] = s;
        continue;
      }
      s = largest[m] > 0.0 ? std::max(s, spec.floor_fraction * largest[m]) : 0.0;
      if (m == kTailRate) {
        // One residual per group, scaled like the group's other measures: an ensemble by
        // the error of its centre, a single run by its floored data size. An error at
        // round-off of the rate is no error estimate (an exact line fitted in floating
        // point): it would make the residual of any model explode.
        if (g.tail_first == 0) s = 0.0;
        double& error = g.dem_tail_rate_error;
        if (!(error > 1e-12 * s)) error = 0.0;
        // A run that shakes down has a rate within its error of 0: its size |r| is noise,
        // and as a scale would make any model within that error look far off. The scale is
        // at least the error (so a point of the noise floor is at most w²).
        if (s > 0.0) s = std::max(s, error);
        g.scale[m] = g.members.size() > 1 && error > 0.0 ? error : s;
        continue;
      }
      // An ensemble is scaled by the standard error of its centre: σ/√n for the mean, and
      // for the median of n ≥ 3 samples its large-n value σ √(π/2n) (for n = 3 the exact
      // normal value is 7 % smaller); samples that agree exactly carry no noise estimate and
      // keep the single-run scale.
      const std::size_t n = g.members.size();
      const double error_factor =
          spec.centre == EnsembleCentre::median && n > 2 ? std::sqrt(std::numbers::pi / 2.0) : 1.0;
      g.scale[m] = n > 1 && s > 0.0 && g.noise[m] > 0.0
                       ? error_factor * g.noise[m] / std::sqrt(static_cast<double>(n))
                       : s;
    }
  // The noise floor: the points evaluate_group compares (every cycle from first_cycle, every
  // loop point, the tail rate), each (w s / s_rel)² in an ensemble with a noise estimate,
  // else 0.
  for (PreparedGroup& g : out.groups) {
    if (weight(spec, kCollapse) > 0.0 && g.collapsed)
      g.floor_count += 1;  // one point, no noise estimate: 0 in the floor
    if (g.cycles <= 0) continue;
    const bool noisy = g.members.size() > 1;
    for (int m = 0; m < kMeasures; ++m) {
      const double w = weight(spec, m);
      if (!(w > 0.0) || !(g.scale[m] > 0.0) || m == kCollapse) continue;
      if (m == kTailRate) {
        // One point, whose error is known for a single run too (its own s_r): the floor
        // counts it there as well.
        const double ratio = w * g.dem_tail_rate_error / g.relative_scale[m];
        g.floor_sum += ratio * ratio;
        g.floor_count += 1;
        g.point_floor[m] = ratio * ratio;  // a single run's is left out of the verdict
        for (double& d : g.deviations[m]) d *= w / g.relative_scale[m];
        continue;
      }
      long points = 0;
      if (m < kCycleMeasures)
        points = compared_cycle_count(spec, g.cycles);
      else if (!g.loop_points.empty())
        points = static_cast<long>(g.loop_points.size());
      const double ratio = w * g.scale[m] / g.relative_scale[m];
      if (noisy && g.noise[m] > 0.0) g.floor_sum += static_cast<double>(points) * ratio * ratio;
      g.floor_count += points;
      g.point_floor[m] = noisy && g.noise[m] > 0.0 ? ratio * ratio : 0.0;
      for (double& d : g.deviations[m]) d *= w / g.relative_scale[m];
    }
  }
  return out;
}

namespace {

/// Linear interpolation of `y(x)` at `x0` on sorted `x`, `hint` a moving start index.
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double x0,
                   std::size_t& hint) {
  if (x.empty()) return kNaN;
  if (hint >= x.size()) hint = 0;
  if (x[hint] > x0) hint = 0;
  while (hint + 1 < x.size() && x[hint + 1] <= x0) ++hint;
  if (hint + 1 >= x.size() || x[hint] == x0) return y[hint];
  const double w = (x0 - x[hint]) / (x[hint + 1] - x[hint]);
  return y[hint] + w * (y[hint + 1] - y[hint]);
}

plasticity::IntegrationOptions run_options(const FitSpec& spec,
                                           const plasticity::ModelParameters& model,
                                           const plasticity::LoadPath& path, int samples,
                                           const std::atomic<bool>* interrupt) {
  plasticity::IntegrationOptions o = spec.integration;
  if (spec.auto_integrator)
    o.integrator = plasticity::exact_supports(model, path, nullptr)
                       ? plasticity::Integrator::exact
                       : plasticity::Integrator::cvode_bdf;
  o.samples_per_cycle = samples;
  o.interrupt = interrupt;
  return o;
}

/// One group's share of an evaluation.
struct GroupOutcome {
  double sum = 0.0, relative_sum = 0.0;
  long count = 0;
  bool feasible = true;
  std::string why;
  std::vector<double> residuals;
  std::vector<ComparedPoint> points;  ///< with keep_points (the group index set by evaluate)
  RunComparison comparison;
};

GroupOutcome evaluate_group(const FitSpec& spec, const PreparedGroup& g,
                            const plasticity::ModelParameters& model, bool fitted,
                            bool keep_history, const std::atomic<bool>* interrupt,
                            bool keep_residuals, bool keep_points) {
  GroupOutcome out;
  const DemRun& run = *g.members.front();
  RunComparison& c = out.comparison;
  c.fitted = fitted;
  c.misfit_by_measure.assign(kMeasures, kNaN);
  c.relative_misfit = kNaN;
  c.ensemble_size = static_cast<int>(g.members.size());
  c.compared_cycles = compared_cycle_count(spec, g.cycles);
  c.noise_by_measure.assign(g.noise, g.noise + kMeasures);
  if (g.tail_first > 0) {
    c.tail_first = g.tail_first;
    c.dem_tail_rate = g.dem_tail_rate;
    c.dem_tail_rate_error = g.dem_tail_rate_error;
  }
  auto infeasible = [&](std::string why) {
    c.feasible = false;
    c.misfit = spec.infeasible_misfit;
    if (out.feasible) out.why = fmt::format("{}: {}", run.file, why);
    out.feasible = false;
  };
  const bool collapse = spec.weight_collapse > 0.0 && g.collapsed;
  if (g.cycles <= 0 && !collapse) {  // nothing to compare: both misfits 0, as the run's share
    c.relative_misfit = 0.0;
    return out;
  }
  plasticity::LoadPath path = run.path;
  // Through the cycle the DEM collapsed in, when that is compared.
  path.cycles = g.cycles + (collapse ? 1 : 0);
  const bool loops = spec.weight_loops > 0.0 && !g.loop_points.empty();
  const int samples =
      keep_history ? std::max(g.samples, run.samples_per_cycle) : (loops ? g.samples : 0);
  try {
    c.model = plasticity::simulate(model, path, run_options(spec, model, path, samples, interrupt));
  } catch (const Error& e) {
    infeasible(e.what());
  }
  const plasticity::Response& r = c.model;
  int compared = 0;  // cycles both have
  if (c.feasible) {
    if (r.status == plasticity::RunStatus::interrupted) throw Interrupted{};
    if (r.status == plasticity::RunStatus::numerical_failure && collapse &&
        r.cycles_done >= g.cycles)
      compared = g.cycles;  // it failed in the cycle the DEM collapsed in: see below
    else if (r.status == plasticity::RunStatus::numerical_failure)
      infeasible(r.message);
    else if (r.status == plasticity::RunStatus::collapse && !run.collapsed)
      infeasible(fmt::format("the model collapses ({}) where the DEM did not", r.message));
    else
      compared = std::min(g.cycles, r.cycles_done);
    if (c.feasible && static_cast<int>(r.cycles.rows()) < compared)
      infeasible("the model's cycle table is short");
  }
  if (!c.feasible) return out;
  double run_sum = 0.0, relative_sum = 0.0;
  long run_count = 0;
  // One measure's residuals: e with the residual scale, e_rel with the relative scale (both
  // summed the same way, so that they are equal bit for bit where the scales are); a cycle
  // (loop sample) the model lacks costs w in both.
  struct Sums {
    double sum = 0.0, relative = 0.0;
    long count = 0;
    std::vector<double> relative_residuals;  ///< with keep_points
  };
  auto add = [&](double e, double e_relative, Sums& sums) {
    sums.sum += e * e;
    sums.relative += e_relative * e_relative;
    ++sums.count;
    if (keep_residuals) out.residuals.push_back(e);
    if (keep_points) sums.relative_residuals.push_back(e_relative);
  };
  auto close = [&](int m, const Sums& sums) {
    // The measure's points, in the order added, with the floor and deviations prepare()
    // keeps per point.
    const std::size_t n = g.members.size();
    for (std::size_t i = 0; i < sums.relative_residuals.size(); ++i) {
      ComparedPoint p;
      p.measure = m;
      p.relative_residual = sums.relative_residuals[i];
      p.floor = g.point_floor[m];
      p.samples = static_cast<int>(n);
      for (const DemRun* r : g.members) p.sample_seeds.push_back(r->sample_seed);
      if (g.deviations[m].size() >= (i + 1) * n)
        p.deviations.assign(g.deviations[m].begin() + i * n, g.deviations[m].begin() + (i + 1) * n);
      out.points.push_back(std::move(p));
    }
    if (sums.count > 0) c.misfit_by_measure[m] = sums.sum / sums.count;
    run_sum += sums.sum;
    relative_sum += sums.relative;
    run_count += sums.count;
  };
  for (int m = 0; m < kCycleMeasures; ++m) {
    const double w = weight(spec, m);
    if (!(w > 0.0) || !(g.scale[m] > 0.0)) continue;
    const auto& model_values = r.cycles.values(kCycleColumn[m]);
    Sums sums;
    for (int N = spec.first_cycle; N <= g.cycles; ++N) {
      if (N <= compared) {
        const double d = model_values[N - 1] - g.dem[m][N - 1];
        add(w * d / g.scale[m], w * d / g.relative_scale[m], sums);
      } else {
        add(w, w, sums);  // a cycle the model lacks (collapsed earlier)
      }
    }
    close(m, sums);
  }
  if (loops && g.scale[kLoops] > 0.0) {
    const double w = spec.weight_loops;
    const auto& dem_t = run.history.values("t");
    const auto& model_t = r.history.values("t");
    const auto& model_gamma = r.history.values("gamma");
    const auto& model_cycle_gamma = r.cycles.values("gamma");
    std::size_t hint = 0;
    Sums sums;
    for (std::size_t k = 0; k < g.loop_points.size(); ++k) {
      const auto& [row, N] = g.loop_points[k];
      if (N <= compared) {
        const double start_model = N >= 2 ? model_cycle_gamma[N - 2] : 0.0;
        const double gm = interpolate(model_t, model_gamma, dem_t[row], hint);
        const double d = (gm - start_model) - g.dem_loop[k];
        add(w * d / g.scale[kLoops], w * d / g.relative_scale[kLoops], sums);
      } else {
        add(w, w, sums);
      }
    }
    close(kLoops, sums);
  }
  if (spec.weight_tail_rate > 0.0 && g.tail_first > 0 && g.scale[kTailRate] > 0.0) {
    const double w = spec.weight_tail_rate;
    Sums sums;
    if (compared >= g.cycles) {
      c.model_tail_rate = least_squares_slope(cycle_numbers(g.cycles), r.cycles.values("gamma"),
                                              static_cast<std::size_t>(g.tail_first - 1),
                                              static_cast<std::size_t>(g.cycles));
      const double d = c.model_tail_rate - g.dem_tail_rate;
      add(w * d / g.scale[kTailRate], w * d / g.relative_scale[kTailRate], sums);
    } else {
      add(w, w, sums);  // the model lacks cycles of the tail (collapsed earlier)
    }
    close(kTailRate, sums);
  }
  if (collapse) {
    const double w = spec.weight_collapse;
    Sums sums;
    c.dem_collapse_strain = g.dem_collapse_strain;
    c.model_collapsed = r.status == plasticity::RunStatus::collapse;
    double e = 0.0;
    if (r.status == plasticity::RunStatus::numerical_failure) {
      // The solver gave up in the cycle the DEM collapsed in: often the approach of the
      // failure surface, but not a collapse it has shown; neither rewarded nor infeasible.
      e = w;
    } else if (!c.model_collapsed) {
      // The largest strain of the cycle: γ_max = γ_N + the resilient strain (the part
      // recovered on unloading), against the DEM's at its collapse, which comes at the
      // peak of a load.
      const auto& gamma = r.cycles.values("gamma");
      const auto& resilient = r.cycles.values("resilient_strain");
      const auto& eps_v = r.cycles.values("eps_v");
      const double strain = gamma.empty()
                                ? 0.0
                                : std::max({std::abs(gamma.back() + resilient.back()),
                                            std::abs(gamma.back()), std::abs(eps_v.back())});
      c.model_collapse_strain = strain;
      // A model that has not moved at all is 12 decades short, not infinitely.
      const double reached = std::max(strain, 1e-12 * g.dem_collapse_strain);
      e = w * std::max(0.0, std::log10(g.dem_collapse_strain / reached));
    }
    add(e, e, sums);
    close(kCollapse, sums);
  }
  if (!std::isfinite(run_sum) || !std::isfinite(relative_sum)) {
    infeasible("a compared model value is not finite");
  } else {
    c.misfit = run_count > 0 ? run_sum / run_count : 0.0;
    c.relative_misfit = run_count > 0 ? relative_sum / run_count : 0.0;
    out.sum = run_sum;
    out.relative_sum = relative_sum;
    out.count = run_count;
  }
  return out;
}

}  // namespace

Evaluation evaluate(const FitSpec& spec, const Prepared& prepared,
                    const plasticity::ModelParameters& model, bool fitted, bool keep_history,
                    const std::atomic<bool>* interrupt, std::vector<double>* residuals,
                    std::vector<RunComparison>* comparisons, int only_group,
                    std::vector<ComparedPoint>* points) {
  std::vector<std::size_t> groups;
  for (std::size_t k = 0; k < prepared.groups.size(); ++k)
    if (only_group < 0 || static_cast<int>(k) == only_group) groups.push_back(k);
  std::vector<GroupOutcome> outcomes(groups.size());
  auto body = [&](std::size_t k) {
    outcomes[k] = evaluate_group(spec, prepared.groups[groups[k]], model, fitted, keep_history,
                                 interrupt, residuals != nullptr, points != nullptr);
  };
  // Each group's sums are its own and are added below in the order of the groups: the
  // misfit is bit-identical for any thread count.
  if (prepared.threads <= 1 || groups.size() <= 1)
    for (std::size_t k = 0; k < groups.size(); ++k) body(k);
  else
    parallel_for(groups.size(), prepared.threads, body);

  Evaluation result;
  double total = 0.0, relative_total = 0.0;
  long total_count = 0;
  if (residuals) residuals->clear();
  if (points) points->clear();
  for (std::size_t k = 0; k < groups.size(); ++k) {
    const GroupOutcome& o = outcomes[k];
    if (!o.feasible && result.feasible) {
      result.feasible = false;
      result.why = o.why;
    }
    total += o.sum;
    relative_total += o.relative_sum;
    total_count += o.count;
    if (residuals) residuals->insert(residuals->end(), o.residuals.begin(), o.residuals.end());
    if (points)
      for (const ComparedPoint& p : o.points) {
        points->push_back(p);
        points->back().group = static_cast<int>(groups[k]);
      }
  }
  if (comparisons) {
    std::vector<std::pair<int, RunComparison>> rows;
    for (std::size_t k = 0; k < groups.size(); ++k) {
      const PreparedGroup& g = prepared.groups[groups[k]];
      for (std::size_t i = 0; i < g.members.size(); ++i) {
        RunComparison c =
            i + 1 < g.members.size() ? outcomes[k].comparison : std::move(outcomes[k].comparison);
        c.file = g.members[i]->file;
        c.amplitude = g.members[i]->amplitude;
        c.ensemble = static_cast<int>(groups[k]);
        rows.emplace_back(g.indices[i], std::move(c));
      }
    }
    std::sort(rows.begin(), rows.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    for (auto& [index, c] : rows) comparisons->push_back(std::move(c));
  }
  if (!result.feasible) {
    result.misfit = spec.infeasible_misfit;
    result.relative_misfit = kNaN;
    if (residuals) residuals->clear();
    if (points) points->clear();
  } else {
    result.misfit = total_count > 0 ? total / static_cast<double>(total_count) : 0.0;
    result.relative_misfit =
        total_count > 0 ? relative_total / static_cast<double>(total_count) : 0.0;
  }
  return result;
}

}  // namespace detail

using namespace detail;

const std::vector<std::string>& measure_names() {
  static const std::vector<std::string> names = {
      "gamma", "dgamma_dN", "resilient_strain", "loop_dissipation",
      "eps_v", "loops",     "tail_rate",        "collapse"};
  return names;
}

std::vector<RunComparison> compare_runs(const FitSpec& spec,
                                        const plasticity::ModelParameters& model,
                                        const std::vector<DemRun>& runs, bool fitted,
                                        std::vector<double>* residuals) {
  const Prepared prepared = prepare(spec, runs);
  std::vector<RunComparison> out;
  try {
    evaluate(spec, prepared, model, fitted, true, nullptr, residuals, &out);
  } catch (const Interrupted&) {
    // no interrupt flag is passed: cannot happen
  }
  return out;
}

double relative_noise_floor(const FitSpec& spec, const std::vector<DemRun>& runs) {
  return detail::relative_noise_floor(detail::prepare(spec, runs));
}

namespace detail {
double relative_noise_floor(const Prepared& prepared) {
  double sum = 0.0;
  long count = 0;
  for (const PreparedGroup& g : prepared.groups) {
    sum += g.floor_sum;
    count += g.floor_count;
  }
  return count > 0 ? sum / static_cast<double>(count) : kNaN;
}
}  // namespace detail

std::vector<ComparedPoint> compare_points(const FitSpec& spec,
                                          const plasticity::ModelParameters& model,
                                          const std::vector<DemRun>& runs, std::string* why) {
  const Prepared prepared = prepare(spec, runs);
  std::vector<ComparedPoint> points;
  try {
    const Evaluation e =
        evaluate(spec, prepared, model, false, false, nullptr, nullptr, nullptr, -1, &points);
    if (why) *why = e.why;
  } catch (const Interrupted&) {
    // no interrupt flag is passed: cannot happen
  }
  return points;
}

ValidationVerdict judge_against_noise(const FitSpec& spec, const plasticity::ModelParameters& model,
                                      const std::vector<DemRun>& runs) {
  std::string why;
  const std::vector<ComparedPoint> points = compare_points(spec, model, runs, &why);
  if (!why.empty()) return validation_infeasible(why);
  return judge_validation(points);
}

RunComparison compare_run_in_set(const FitSpec& spec, const plasticity::ModelParameters& model,
                                 const std::vector<DemRun>& runs, bool fitted,
                                 const std::string& file) {
  const Prepared prepared = prepare(spec, runs);
  for (std::size_t k = 0; k < prepared.groups.size(); ++k)
    for (const DemRun* r : prepared.groups[k].members)
      if (r->file == file) {
        std::vector<RunComparison> out;
        try {
          evaluate(spec, prepared, model, fitted, true, nullptr, nullptr, &out,
                   static_cast<int>(k));
        } catch (const Interrupted&) {
          // no interrupt flag is passed: cannot happen
        }
        for (RunComparison& c : out)
          if (c.file == file) return c;
      }
  throw Error(fmt::format("{} is not one of the {} runs compared", file, runs.size()));
}

}  // namespace shakedown::calibration
