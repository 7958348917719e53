#include "dem/protocols/sample.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <utility>

#include <fmt/format.h>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "common/version.hpp"

namespace shakedown::dem {

namespace {

/// Uniform in [0, 1) from the 53 high bits: the same on every platform for a seed.
double uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

/// Standard normal by Box–Muller (std::normal_distribution is not portable bit-for-bit).
double standard_normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform(rng), u2 = uniform(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

double kinetic_energy_per_disk(const System& s) {
  return s.kinetic_energy() / static_cast<double>(s.particles().size());
}

}  // namespace

std::vector<std::size_t> spatial_order(const std::vector<double>& x, const std::vector<double>& y,
                                       double width, double height, double cell) {
  const std::size_t n = x.size();
  const auto cols = std::max<std::int64_t>(1, static_cast<std::int64_t>(width / cell));
  const auto rows = std::max<std::int64_t>(1, static_cast<std::int64_t>(height / cell));
  std::vector<std::int64_t> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto cy = std::clamp<std::int64_t>(static_cast<std::int64_t>(y[i] / cell), 0, rows - 1);
    auto cx = std::clamp<std::int64_t>(static_cast<std::int64_t>(x[i] / cell), 0, cols - 1);
    if (cy % 2) cx = cols - 1 - cx;  // serpentine rows keep neighbours close
    key[i] = cy * cols + cx;
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  return order;
}

Particles generate_disks(const Scene& scene, double* box_side) {
  const auto& g = scene.grains;
  const double lo_sigma = 1.0 - g.truncation_sigmas * g.radius_std_fraction;
  require(lo_sigma > 0.05, scene.source +
                               ": grains.radius_std_fraction × grains.truncation_sigmas = " +
                               std::to_string(g.truncation_sigmas * g.radius_std_fraction) +
                               " allows radii ≤ 5 % of the mean; allowed: product below 0.95");
  std::mt19937_64 rng(g.seed);
  const std::size_t n = static_cast<std::size_t>(g.count);
  std::vector<double> radii(n);
  for (auto& r : radii) {
    double z;
    do z = standard_normal(rng);
    while (std::abs(z) > g.truncation_sigmas);
    r = g.mean_radius * (1.0 + g.radius_std_fraction * z);
  }
  double disk_area = 0.0, r_max = 0.0;
  for (double r : radii) {
    disk_area += M_PI * r * r;
    r_max = std::max(r_max, r);
  }
  const double side = std::sqrt(disk_area / scene.preparation.initial_packing_fraction);
  *box_side = side;

  // Random sequential placement, largest first, on a grid of cells of size 2 r_max.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return radii[a] > radii[b]; });
  const double h = 2.0 * r_max;
  const auto cells = std::max<std::int64_t>(1, static_cast<std::int64_t>(side / h));
  const double hc = side / cells;
  std::vector<std::vector<std::size_t>> grid(cells * cells);
  std::vector<double> x(n), y(n);
  auto cell = [&](double v) {
    return std::clamp<std::int64_t>(std::int64_t(v / hc), 0, cells - 1);
  };
  for (std::size_t idx : order) {
    const double r = radii[idx];
    bool placed = false;
    for (int attempt = 0; attempt < 100000 && !placed; ++attempt) {
      const double px = r + (side - 2 * r) * uniform(rng), py = r + (side - 2 * r) * uniform(rng);
      const std::int64_t cx = cell(px), cy = cell(py);
      bool free = true;
      for (std::int64_t oy = std::max<std::int64_t>(0, cy - 1);
           free && oy <= std::min(cells - 1, cy + 1); ++oy)
        for (std::int64_t ox = std::max<std::int64_t>(0, cx - 1);
             free && ox <= std::min(cells - 1, cx + 1); ++ox)
          for (std::size_t o : grid[oy * cells + ox]) {
            const double dx = px - x[o], dy = py - y[o], reach = r + radii[o];
            if (dx * dx + dy * dy < reach * reach) {
              free = false;
              break;
            }
          }
      if (free) {
        x[idx] = px;
        y[idx] = py;
        grid[cy * cells + cx].push_back(idx);
        placed = true;
      }
    }
    require(placed, scene.source + ": could not place disk " + std::to_string(idx) +
                        " without overlap at preparation.initial_packing_fraction = " +
                        std::to_string(scene.preparation.initial_packing_fraction) +
                        "; use a smaller value (allowed 0.05 … 0.6)");
  }

  // Number the disks in cell order for memory locality.
  const std::vector<std::size_t> spatial = spatial_order(x, y, side, side, 2.0 * g.mean_radius);
  Particles p;
  for (std::size_t k : spatial) {
    p.x.push_back(x[k]);
    p.y.push_back(y[k]);
    p.radius.push_back(radii[k]);
    p.id.push_back(static_cast<std::int64_t>(k));
  }
  return p;
}

namespace {

/// factor × the shortest contact period, before any rounding.
TimeStepInfo contact_time_step(const Scene& scene, const Particles& particles) {
  const double r_min = *std::min_element(particles.radius.begin(), particles.radius.end());
  TimeStepInfo info;
  info.shortest_period = shortest_contact_period(scene, r_min, wall_mass(scene, particles));
  info.dt = scene.integration.time_step_factor * info.shortest_period;
  info.factor = scene.integration.time_step_factor;
  return info;
}

/// The largest damping rate × time step accepted. Damping also limits explicit steps: a
/// disk's contacts add their ν m_ij, so its damping rate is several times ν. Gear5 with
/// these coefficients goes unstable near ν dt ≈ 0.16; velocity Verlet, measured on a
/// 30-disk preparation (coordination 3.6, factor 0.1): rests at ν dt = 0.07 and 0.10,
/// rings without coming to rest at 0.14 and blows up at 0.19 and above. A looser bound would
/// let such a damping blow up in preparation, where the failure's advice, "more damping",
/// would be wrong.
constexpr double kStableDampingStep = 0.1;

double damping_step(const Scene& scene, double dt) {
  return std::max(scene.contact.damping_rate, scene.walls.damping_rate) * dt;
}

/// Throws Error if the damping is too strong for the step.
void check_damping_limit(const Scene& scene, const TimeStepInfo& info) {
  const bool gear = scene.integration.integrator == IntegratorKind::gear5;
  const double nu = std::max(scene.contact.damping_rate, scene.walls.damping_rate);
  require(damping_step(scene, info.dt) <= kStableDampingStep,
          fmt::format("{}: contact.damping_rate (or walls.damping_rate) = {:g} times the time "
                      "step {:.4g} is {:.3g}, above the stable {:g} of {}; lower the damping "
                      "rate or integration.time_step_factor",
                      scene.source, nu, info.dt, damping_step(scene, info.dt), kStableDampingStep,
                      gear ? "gear5" : "velocity_verlet"));
}

/// The time step in words, with the keys it comes from (for the messages below).
std::string time_step_text(const Scene& scene, const TimeStepInfo& info) {
  return fmt::format(
      "the time step {:.4g} = integration.time_step_factor {:g} × the shortest contact period "
      "{:.4g} (from contact.k_n = {:g}, grains.density = {:g}, grains.mean_radius = {:g})",
      info.dt, scene.integration.time_step_factor, info.shortest_period, scene.contact.k_n,
      scene.grains.density, scene.grains.mean_radius);
}

/// Throws Error unless the contact time step is a finite number > 0 (extreme stiffness,
/// density or radius can make it 0 or infinite).
void check_time_step(const Scene& scene, const TimeStepInfo& info) {
  require(std::isfinite(info.dt) && info.dt > 0.0,
          fmt::format("{}: {}: it must be a finite number > 0; bring these keys nearer to 1",
                      scene.source, time_step_text(scene, info)));
}

/// Throws Error if a number of steps the run needs is past what it can take: the
/// preparation's central-field phase lasts 2 preparation.field_period at least, a cycle
/// loading.period. Such a run could not end in any time anyone would wait (and a cycle's
/// per-step strains are kept for its diagnostics, 8 bytes a step); said up front, with the
/// keys, instead of after the run's hopeless wait or as an allocation failure.
void check_step_count(const Scene& scene, const TimeStepInfo& contact, double steps,
                      const char* what, const char* key, double value, double periods) {
  if (steps <= kMaxStepsPerPeriod) return;
  throw Error(fmt::format(
      "{}: {} = {:g} needs {:.3g} steps for {} with {}, more than the {:.0e} a run can take: "
      "{} must be at most {:.4g} with this time step, or integration.time_step_factor at least "
      "{:.3g}",
      scene.source, key, value, steps, what, time_step_text(scene, contact), kMaxStepsPerPeriod,
      key, kMaxStepsPerPeriod * contact.dt / periods,
      scene.integration.time_step_factor * steps / kMaxStepsPerPeriod));
}

}  // namespace

TimeStepInfo preparation_time_step(const Scene& scene, const Particles& particles) {
  const TimeStepInfo info = contact_time_step(scene, particles);
  check_time_step(scene, info);
  if (scene.preparation.from_file.empty())
    check_step_count(scene, info, 2.0 * scene.preparation.field_period / info.dt,
                     "the preparation's central field", "preparation.field_period",
                     scene.preparation.field_period, 2.0);
  // The loading cycle too (the run's step is at most this one): refused before the
  // preparation's work rather than after it.
  check_step_count(scene, info, scene.loading.period / info.dt, "a loading cycle", "loading.period",
                   scene.loading.period, 1.0);
  check_damping_limit(scene, info);
  return info;
}

TimeStepInfo derive_time_step(const Scene& scene, const Particles& particles) {
  TimeStepInfo info = contact_time_step(scene, particles);
  check_time_step(scene, info);
  const double dt_max = info.dt;
  const auto samples = static_cast<double>(scene.output.samples_per_cycle);
  const double steps_per_cycle = samples * std::ceil(scene.loading.period / (samples * dt_max));
  check_step_count(scene, info, steps_per_cycle, "a loading cycle", "loading.period",
                   scene.loading.period, 1.0);
  info.dt = scene.loading.period / steps_per_cycle;
  info.factor = info.dt / info.shortest_period;
  check_damping_limit(scene, info);
  return info;
}

Packing prepare_sample(const Scene& scene, const PreparationProgress& progress) {
  double side = 0.0;
  Particles disks = generate_disks(scene, &side);
  // The preparation's step comes from the contacts alone, so the sample depends on the
  // grains and the preparation, not on the loading period or the history sampling.
  const TimeStepInfo step = preparation_time_step(scene, disks);
  System system(scene, std::move(disks), side, side, step.dt);
  const auto& prep = scene.preparation;
  const double p0 = scene.loading.p0, t0 = prep.field_period;
  const double g0 = prep.g0, gf = prep.gf_over_g0 * prep.g0;
  system.sigma1_of_t = [p0](double) { return p0; };
  system.sigma2_of_t = system.sigma1_of_t;
  system.field_of_t = [=](double t) {
    if (t < t0 || t >= 2.0 * t0) return g0;
    return g0 + 0.5 * (gf - g0) * (1.0 + std::cos(100.0 * M_PI * t / t0));
  };
  const double lambda = scene.grains.mean_radius;
  const double rest = prep.rest_kinetic_energy * p0 * lambda * lambda;
  const auto check_every = std::max<std::int64_t>(1, std::int64_t(0.01 * t0 / step.dt));
  auto fail_timeout = [&](const std::string& phase) {
    // %g-style numbers: the energies are ~1e-12 in reduced units (std::to_string printed
    // "0.000000, wanted below 0.000000").
    throw Error(fmt::format(
        "{}: preparation did not reach {} within preparation.max_time = {:g} (kinetic energy "
        "per disk {:.3g}, wanted below {:.3g} = preparation.rest_kinetic_energy × P0 λ²); "
        "raise preparation.max_time or preparation.rest_kinetic_energy",
        scene.source, phase, prep.max_time, kinetic_energy_per_disk(system), rest));
  };
  // The progress callback is also how a caller stops the preparation (it throws on an
  // interrupt): between the checks, which come by simulated time, it is called by wall clock
  // too, so that a tiny time step cannot hide Ctrl-C. It changes no state.
  using Clock = std::chrono::steady_clock;
  Clock::time_point last_report = Clock::now();
  std::int64_t steps_since = 0;
  const char* phase = "central field";
  const auto report_now = [&](double ke) {
    last_report = Clock::now();
    if (progress) progress(phase, system.time(), ke);
  };
  const auto heartbeat = [&] {
    if (progress && ++steps_since % 256 == 0 &&
        Clock::now() - last_report > std::chrono::milliseconds(250))
      report_now(kinetic_energy_per_disk(system));
    return true;
  };
  // Phase 1–3: central field, modulated between t0 and 2 t0, then g0 until at rest.
  while (true) {
    system.advance(check_every, heartbeat);
    const double ke = kinetic_energy_per_disk(system);
    report_now(ke);
    if (system.time() >= 2.0 * t0 && ke < rest) break;
    if (system.time() > prep.max_time) fail_timeout("rest under the central field");
  }
  // Phase 4: field off, relax at P0 to equilibrium.
  system.field_of_t = nullptr;
  phase = "relaxation at P0";
  while (true) {
    system.advance(check_every, heartbeat);
    const double ke = kinetic_energy_per_disk(system);
    const auto s = system.internal_stress();
    report_now(ke);
    if (ke < rest && std::abs(s[0] - p0) < prep.stress_tolerance * p0 &&
        std::abs(s[1] - p0) < prep.stress_tolerance * p0)
      break;
    if (system.time() > prep.max_time) fail_timeout("equilibrium at P0");
  }
  PreparationReport report;
  // Phase 5 (optional): settle until the strain drift per loading period is below
  // max_drift. The drift is measured with the scene's own physics, the damping only
  // speeds the approach to rest (docs/dem.md "Settling").
  if (prep.max_drift > 0.0) {
    const auto steps_per_period = std::llround(scene.loading.period / step.dt);
    const double factor = std::exp(-prep.settle_damping_rate * step.dt);
    phase = "settling";
    while (true) {
      system.advance(steps_per_period, [&] {
        system.damp_motion(factor);
        return heartbeat();
      });
      // The largest excursion of γ and ε_v from their values at the start of the period,
      // over every step of it: a wall that rings cannot pass by being back in place at
      // the period's end.
      const double ux = system.right_wall().displacement, uy = system.top_wall().displacement;
      double excursion = 0.0;
      system.advance(steps_per_period, [&] {
        const double d1 = -(system.right_wall().displacement - ux) / system.width();
        const double d2 = -(system.top_wall().displacement - uy) / system.height();
        excursion = std::max({excursion, std::abs(d2 - d1), std::abs(d1 + d2)});
        return heartbeat();
      });
      report.drift_per_period = excursion;
      report_now(kinetic_energy_per_disk(system));
      if (report.drift_per_period < prep.max_drift) break;
      if (system.time() > prep.max_time)
        throw Error(fmt::format(
            "{}: preparation did not settle within preparation.max_time = {:g}: the strain "
            "still drifts by {:.3g} per loading period, wanted below preparation.max_drift = "
            "{:.3g}; raise preparation.max_time, or preparation.settle_damping_rate (now {:g})",
            scene.source, prep.max_time, report.drift_per_period, prep.max_drift,
            prep.settle_damping_rate));
    }
  }
  const auto s = system.internal_stress();
  report.time = system.time();
  report.steps = static_cast<std::int64_t>(std::llround(system.time() / step.dt));
  report.packing_fraction = system.packing_fraction();
  report.coordination_number = system.coordination_number();
  report.stress_xx = s[0];
  report.stress_yy = s[1];
  report.kinetic_energy = system.kinetic_energy();
  report.source = "prepared";
  return capture_packing(system, report);
}

Packing make_sample(const Scene& scene, const PreparationProgress& progress) {
  if (!scene.preparation.from_file.empty()) return load_packing(scene.preparation.from_file, scene);
  return prepare_sample(scene, progress);
}

Packing capture_packing(const System& system, const PreparationReport& report) {
  Packing k;
  const Particles& p = system.particles();
  k.particles.x = p.x;
  k.particles.y = p.y;
  k.particles.vx = p.vx;
  k.particles.vy = p.vy;
  k.particles.w = p.w;
  k.particles.radius = p.radius;
  k.particles.id = p.id;
  k.width = system.width();
  k.height = system.height();
  const PairList& q = system.pairs();
  k.spring_first.assign(q.first.begin(), q.first.end());
  k.spring_second.assign(q.second.begin(), q.second.end());
  k.spring_touching.assign(q.touching.begin(), q.touching.end());
  k.spring_xi = q.xi;
  k.report = report;
  return k;
}

System system_from_packing(const Scene& scene, const Packing& packing) {
  const TimeStepInfo step = derive_time_step(scene, packing.particles);
  System system(scene, packing.particles, packing.width, packing.height, step.dt);
  system.restore_springs(packing.spring_first, packing.spring_second, packing.spring_touching,
                         packing.spring_xi);
  return system;
}

void save_packing(const std::string& path, const Packing& packing, const Scene& scene) {
  const Particles& p = packing.particles;
  const PreparationReport& report = packing.report;
  const std::size_t n = p.size();
  io::H5Writer out(path);
  const std::string L = scene.length_unit();
  out.write_attributes("/meta", {{"program", std::string("shakedown ") + kVersion},
                                 {"kind", std::string("prepared packing")},
                                 {"units", scene.units == UnitSystem::si ? std::string("SI")
                                                                         : std::string("reduced")},
                                 {"sign_convention", std::string("compression positive")}});
  out.write_text("/meta", "scene", to_toml(scene), "resolved scene that prepared the packing");
  out.write_array("/packing", "x", p.x, n, 1, L, "disk centre x (left wall at x = 0)");
  out.write_array("/packing", "y", p.y, n, 1, L, "disk centre y (bottom wall at y = 0)");
  out.write_array("/packing", "radius", p.radius, n, 1, L, "disk radius");
  out.write_array("/packing", "vx", p.vx, n, 1, L + "/" + scene.time_unit(), "velocity x");
  out.write_array("/packing", "vy", p.vy, n, 1, L + "/" + scene.time_unit(), "velocity y");
  out.write_array("/packing", "w", p.w, n, 1, "1/" + scene.time_unit(),
                  "angular velocity (about +z)");
  out.write_indices("/packing", "id", p.id, "index of the disk in generation order");
  out.write_indices("/packing/springs", "first", packing.spring_first,
                    "disk row of the pair (file order)");
  out.write_indices("/packing/springs", "second", packing.spring_second,
                    "disk row of the pair (file order)");
  out.write_indices("/packing/springs", "touching", packing.spring_touching, "1 if in contact");
  out.write_array("/packing/springs", "xi", packing.spring_xi, packing.spring_xi.size(), 1, L,
                  "tangential spring elongation");
  out.write_attributes("/packing", {{"width", packing.width},
                                    {"height", packing.height},
                                    {"count", static_cast<std::int64_t>(n)},
                                    {"p0", scene.loading.p0},
                                    {"packing_fraction", report.packing_fraction},
                                    {"coordination_number", report.coordination_number},
                                    {"preparation_time", report.time},
                                    {"drift_per_period", report.drift_per_period},
                                    {"length_unit", L}});
  out.commit();
}

Packing load_packing(const std::string& path, const Scene& scene) {
  io::H5Reader in(path);
  Packing k;
  Particles& p = k.particles;
  p.x = in.read_array("/packing", "x");
  p.y = in.read_array("/packing", "y");
  p.radius = in.read_array("/packing", "radius");
  p.vx = in.read_array("/packing", "vx");
  p.vy = in.read_array("/packing", "vy");
  p.w = in.read_array("/packing", "w");
  p.id = in.read_indices("/packing", "id");
  const auto count = static_cast<std::int64_t>(p.x.size());
  require(count == scene.grains.count,
          path + ": the packing has " + std::to_string(count) + " disks but " + scene.source +
              " asks for grains.count = " + std::to_string(scene.grains.count));
  for (const auto* v : {&p.y, &p.radius, &p.vx, &p.vy, &p.w})
    require(v->size() == p.x.size(), path + ": the datasets of /packing have different lengths (" +
                                         std::to_string(v->size()) + " and " +
                                         std::to_string(p.x.size()) + ")");
  require(p.id.size() == p.x.size(), path + ": /packing/id has " + std::to_string(p.id.size()) +
                                         " entries for " + std::to_string(p.x.size()) + " disks");
  const double p0 = in.read_double_attribute("/packing", "p0");
  require(std::abs(p0 - scene.loading.p0) <= 1e-12 * std::abs(p0),
          path + ": the packing was prepared at P0 = " + std::to_string(p0) + " but " +
              scene.source + " has loading.p0 = " + std::to_string(scene.loading.p0) +
              "; a packing is in equilibrium only at its own P0");
  const std::string unit = in.read_string_attribute("/packing", "length_unit");
  require(unit == scene.length_unit(), path + ": packing lengths are in '" + unit + "' but " +
                                           scene.source + " uses '" + scene.length_unit() + "'");
  k.width = in.read_double_attribute("/packing", "width");
  k.height = in.read_double_attribute("/packing", "height");
  require(std::isfinite(k.width) && k.width > 0.0 && std::isfinite(k.height) && k.height > 0.0,
          fmt::format("{}: /packing width = {}, height = {}: a wall box needs finite positive "
                      "sides",
                      path, k.width, k.height));
  // Every disk must be a disk inside the box: a negative or NaN radius or coordinate would
  // otherwise "run" to a meaningless result.
  for (std::size_t i = 0; i < p.x.size(); ++i) {
    require(std::isfinite(p.radius[i]) && p.radius[i] > 0.0,
            fmt::format("{}: /packing/radius row {} = {}: radii must be finite and positive", path,
                        i, p.radius[i]));
    for (const auto& [name, values] :
         {std::pair{"x", &p.x}, {"y", &p.y}, {"vx", &p.vx}, {"vy", &p.vy}, {"w", &p.w}})
      require(std::isfinite((*values)[i]),
              fmt::format("{}: /packing/{} row {} is not finite", path, name, i));
    require(p.x[i] > 0.0 && p.x[i] < k.width && p.y[i] > 0.0 && p.y[i] < k.height,
            fmt::format("{}: /packing row {}: the centre ({}, {}) is outside the wall box "
                        "[0, {}] × [0, {}]",
                        path, i, p.x[i], p.y[i], k.width, k.height));
  }
  k.spring_first = in.read_indices("/packing/springs", "first");
  k.spring_second = in.read_indices("/packing/springs", "second");
  k.spring_touching = in.read_indices("/packing/springs", "touching");
  k.spring_xi = in.read_array("/packing/springs", "xi");
  k.report.packing_fraction = in.read_double_attribute("/packing", "packing_fraction");
  k.report.coordination_number = in.read_double_attribute("/packing", "coordination_number");
  k.report.time = in.read_double_attribute("/packing", "preparation_time");
  if (in.has_attribute("/packing", "drift_per_period"))
    k.report.drift_per_period = in.read_double_attribute("/packing", "drift_per_period");
  k.report.source = path;
  return k;
}

}  // namespace shakedown::dem
