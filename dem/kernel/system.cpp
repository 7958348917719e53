#include "dem/kernel/system.hpp"

#include <omp.h>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "common/error.hpp"
#include "dem/detail/contact_model.hpp"
#include "dem/detail/system_step.hpp"

namespace shakedown::dem {

double wall_mass(const Scene& scene, const Particles& particles) {
  if (scene.walls.mass > 0.0) return scene.walls.mass;
  double m = 0.0;
  for (double r : particles.radius) m += scene.grains.density * M_PI * r * r;
  const auto n = static_cast<double>(particles.radius.size());
  return std::sqrt(n) * m / n;
}

double shortest_contact_period(const Scene& scene, double r_min, double wall_mass) {
  const double k_n = scene.contact.k_n;
  const double m = scene.grains.density * M_PI * r_min * r_min;
  const double m_pair = m / 2.0;
  const bool area = scene.contact.normal_law == NormalLaw::overlap_area;
  double omega2 = max_normal_stiffness(area, k_n, r_min, r_min) / m_pair;
  // Tangential spring on the contact point of two equal disks: 1/m_eff = 3 (1/m_i + 1/m_j)
  // because each disk's rotation (I = m r²/2) adds 2/m to its translation's 1/m.
  omega2 = std::max(omega2, 3.0 * scene.contact.k_t / m_pair);
  const double m_wall_pair = wall_mass > 0.0 ? m * wall_mass / (m + wall_mass) : m;
  omega2 = std::max(omega2, k_n / m_wall_pair);
  return 2.0 * M_PI / std::sqrt(omega2);
}

System::System(const Scene& scene, Particles particles, double width, double height, double dt)
    : scene_(scene), p_(std::move(particles)), dt_(dt) {
  const std::size_t n = p_.size();
  require(n >= 2, "a DEM system needs at least 2 disks");
  auto resize = [n](std::vector<double>& v) { v.assign(n, 0.0); };
  for (auto* v : {&p_.ax, &p_.ay, &p_.aw, &p_.bx, &p_.by, &p_.bw, &p_.cx, &p_.cy, &p_.cw, &p_.ex,
                  &p_.ey, &p_.ew})
    if (v->size() != n) resize(*v);
  for (auto* v : {&p_.vx, &p_.vy, &p_.w})
    if (v->size() != n) resize(*v);
  p_.mass.resize(n);
  p_.inv_radius.resize(n);
  p_.inv_mass.resize(n);
  p_.inv_inertia.resize(n);
  if (p_.id.size() != n) {
    p_.id.resize(n);
    std::iota(p_.id.begin(), p_.id.end(), 0);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double r = p_.radius[i];
    p_.mass[i] = scene_.grains.density * M_PI * r * r;
    p_.inv_radius[i] = 1.0 / r;
    p_.inv_mass[i] = 1.0 / p_.mass[i];
    p_.inv_inertia[i] = 2.0 / (p_.mass[i] * r * r);
    max_radius_ = std::max(max_radius_, r);
  }
  right_.origin = width;
  top_.origin = height;
  right_.mass = top_.mass = wall_mass(scene_, p_);
  skin_ = scene_.integration.skin * scene_.grains.mean_radius;
  sums_.assign(n, ForceSum{});
  const auto threads = static_cast<std::size_t>(std::max(1, scene_.integration.threads));
  fuse_prediction_ =
      scene_.integration.integrator == IntegratorKind::velocity_verlet && n <= 40000 * threads;
  if (fuse_prediction_)
    for (auto* v : {&next_x_, &next_y_, &next_vx_, &next_vy_, &next_w_}) resize(*v);
  sigma1_of_t = [p0 = scene_.loading.p0](double) { return p0; };
  sigma2_of_t = sigma1_of_t;
  build_neighbour_list(p_.x, p_.y);
}

namespace {

/// Checks that the arrays of a saved state fit together, so that a damaged checkpoint is
/// refused instead of indexing out of range; returns the particles to build the system on.
Particles checked_particles(SystemState& state) {
  Particles& p = state.particles;
  const std::size_t n = p.size();
  require(n >= 2, "a saved DEM state holds " + std::to_string(n) + " disks (at least 2 needed)");
  for (const auto* v :
       {&p.y, &p.vx, &p.vy, &p.w, &p.ax, &p.ay, &p.aw, &p.bx, &p.by, &p.bw, &p.cx, &p.cy, &p.cw,
        &p.ex, &p.ey, &p.ew, &p.radius, &state.x_at_build, &state.y_at_build})
    require(v->size() == n, "a saved DEM state has disk arrays of different lengths (" +
                                std::to_string(v->size()) + " and " + std::to_string(n) + ")");
  require(p.id.size() == n, "a saved DEM state has " + std::to_string(p.id.size()) +
                                " disk ids for " + std::to_string(n) + " disks");
  for (double r : p.radius)
    require(std::isfinite(r) && r > 0.0, "a saved DEM state has a radius that is not positive");
  const PairList& q = state.pairs;
  const std::size_t m = q.first.size();
  for (std::size_t size : {q.second.size(), q.xi.size(), q.vt_last.size(), q.damping.size(),
                           q.touching.size(), q.sliding.size()})
    require(size == m, "a saved DEM state has pair arrays of different lengths");
  require(q.row_start.size() == n + 1 && q.row_start.front() == 0 &&
              q.row_start.back() == static_cast<std::int64_t>(m),
          "a saved DEM state has a neighbour list whose rows do not cover its pairs");
  for (std::size_t i = 0; i < n; ++i) {
    require(q.row_start[i] <= q.row_start[i + 1],
            "a saved DEM state has a neighbour list with rows out of order");
    for (std::int64_t k = q.row_start[i]; k < q.row_start[i + 1]; ++k)
      require(q.first[k] == static_cast<std::int32_t>(i) && q.second[k] > q.first[k] &&
                  q.second[k] < static_cast<std::int32_t>(n) &&
                  (k == q.row_start[i] || q.second[k - 1] < q.second[k]),
              "a saved DEM state has a neighbour list that is not a sorted half list");
  }
  require(std::isfinite(state.dt) && state.dt > 0.0 && state.steps >= 0,
          "a saved DEM state has no valid time step or step count");
  return std::move(p);
}

}  // namespace

System::System(const Scene& scene, SystemState state)
    : System(scene, checked_particles(state), state.right.origin, state.top.origin, state.dt) {
  right_ = state.right;
  top_ = state.top;
  pairs_ = std::move(state.pairs);
  x_at_build_ = std::move(state.x_at_build);
  y_at_build_ = std::move(state.y_at_build);
  ledger_ = state.ledger;
  counters_ = state.counters;
  time_ = state.time;
  time_origin_ = state.time_origin;
  steps_ = state.steps;
  sigma1_ = state.sigma1;
  sigma2_ = state.sigma2;
  partition_blocks();  // the thread blocks of the restored list
}

SystemState System::state() const {
  SystemState s;
  s.particles = p_;
  s.right = right_;
  s.top = top_;
  s.pairs = pairs_;
  s.x_at_build = x_at_build_;
  s.y_at_build = y_at_build_;
  s.ledger = ledger_;
  s.counters = counters_;
  s.time = time_;
  s.time_origin = time_origin_;
  s.steps = steps_;
  s.dt = dt_;
  s.sigma1 = sigma1_;
  s.sigma2 = sigma2_;
  return s;
}

void System::set_reference() {
  right_.origin += right_.displacement;
  right_.displacement = 0.0;
  top_.origin += top_.displacement;
  top_.displacement = 0.0;
}

void System::damp_motion(double factor) {
  // Gear's higher derivatives are scaled with the velocity, so that its predictor does not
  // bring back the motion just removed (a relaxation device: the trajectory is not physics).
  for (auto* v : {&p_.vx, &p_.vy, &p_.w, &p_.bx, &p_.by, &p_.bw, &p_.cx, &p_.cy, &p_.cw, &p_.ex,
                  &p_.ey, &p_.ew})
    for (double& value : *v) value *= factor;
  for (MovingWall* wall : {&right_, &top_}) {
    wall->v *= factor;
    wall->b *= factor;
    wall->c *= factor;
    wall->e *= factor;
  }
  drop_prediction();  // the next step predicts from the damped velocities
}

void System::restore_springs(const std::vector<std::int64_t>& first,
                             const std::vector<std::int64_t>& second,
                             const std::vector<std::int64_t>& touching,
                             const std::vector<double>& xi) {
  const auto n = static_cast<std::int64_t>(p_.size());
  require(
      first.size() == second.size() && first.size() == touching.size() && first.size() == xi.size(),
      "tangential springs of a packing have datasets of different lengths");
  for (std::size_t s = 0; s < first.size(); ++s) {
    const std::int64_t i = first[s], j = second[s];
    require(i >= 0 && i < n && j >= 0 && j < n, "tangential spring of a packing names disk " +
                                                    std::to_string(std::max(i, j)) + " of " +
                                                    std::to_string(n));
    const auto row_begin = pairs_.second.begin() + pairs_.row_start[i];
    const auto row_end = pairs_.second.begin() + pairs_.row_start[i + 1];
    const auto it = std::lower_bound(row_begin, row_end, static_cast<std::int32_t>(j));
    if (it == row_end || *it != j) continue;
    const auto k = static_cast<std::size_t>(it - pairs_.second.begin());
    pairs_.xi[k] = xi[s];
    pairs_.touching[k] = static_cast<std::uint8_t>(touching[s] != 0);
  }
}

void System::reset_counters() {
  counters_.made = counters_.broken = 0;
  counters_.max_sliding_fraction = 0.0;
}

void System::build_neighbour_list(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = p_.size();
  const double h = 2.0 * max_radius_ + skin_;
  double xmin = std::numeric_limits<double>::max(), ymin = xmin, xmax = -xmin, ymax = -xmin;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(std::isfinite(x[i]) && std::isfinite(y[i]))) continue;
    xmin = std::min(xmin, x[i]);
    xmax = std::max(xmax, x[i]);
    ymin = std::min(ymin, y[i]);
    ymax = std::max(ymax, y[i]);
  }
  if (!(xmin <= xmax && ymin <= ymax)) xmin = xmax = ymin = ymax = 0.0;
  // A disk flung far off (a blow-up that this step's checks then report as an escape) must
  // not size the grid: at most a few cells per disk, so the grid's size can neither
  // overflow nor exhaust memory. Larger cells find the same pairs, only more slowly.
  const double max_cells = 4.0 * static_cast<double>(n) + 16.0;
  const double span_x = std::min(xmax - xmin, 1e300), span_y = std::min(ymax - ymin, 1e300);
  double cells_x = std::clamp(std::floor(span_x / h), 1.0, max_cells);
  double cells_y = std::clamp(std::floor(span_y / h), 1.0, max_cells);
  if (cells_x * cells_y > max_cells) {
    const double shrink = std::sqrt(cells_x * cells_y / max_cells);
    cells_x = std::max(1.0, std::floor(cells_x / shrink));
    cells_y =
        std::max(1.0, std::min(std::floor(cells_y / shrink), std::floor(max_cells / cells_x)));
  }
  const auto nx = static_cast<std::int64_t>(cells_x);
  const auto ny = static_cast<std::int64_t>(cells_y);
  const double hx = span_x / static_cast<double>(nx) + 1e-300;
  const double hy = span_y / static_cast<double>(ny) + 1e-300;
  // Clamped as doubles before the conversion: a position that is not finite (or far off)
  // goes to an edge cell instead of an undefined integer.
  const auto index = [](double offset, double cell, std::int64_t count) {
    const double q = offset / cell;
    return static_cast<std::int64_t>(q >= 0.0 ? std::min(q, static_cast<double>(count - 1)) : 0.0);
  };
  auto cell_of = [&](std::size_t i) {
    return index(y[i] - ymin, hy, ny) * nx + index(x[i] - xmin, hx, nx);
  };
  // Counting sort of particles into cells (the buffers keep their capacity across builds).
  cell_start_.assign(nx * ny + 1, 0);
  cell_of_particle_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell_of_particle_[i] = cell_of(i);
    ++cell_start_[cell_of_particle_[i] + 1];
  }
  std::partial_sum(cell_start_.begin(), cell_start_.end(), cell_start_.begin());
  cell_members_.resize(n);
  {
    std::vector<std::int64_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      cell_members_[fill[cell_of_particle_[i]]++] = static_cast<std::int32_t>(i);
  }

  // The new list goes into the previous list's buffers.
  PairList& next = spare_pairs_;
  next.first.clear();
  next.second.clear();
  next.row_start.assign(n + 1, 0);
  std::vector<std::int32_t>& row = row_buffer_;
  for (std::size_t i = 0; i < n; ++i) {
    row.clear();
    const std::int64_t c = cell_of_particle_[i], cx = c % nx, cy = c / nx;
    for (std::int64_t dy = -1; dy <= 1; ++dy) {
      for (std::int64_t dx = -1; dx <= 1; ++dx) {
        const std::int64_t ox = cx + dx, oy = cy + dy;
        if (ox < 0 || oy < 0 || ox >= nx || oy >= ny) continue;
        const std::int64_t o = oy * nx + ox;
        for (std::int64_t k = cell_start_[o]; k < cell_start_[o + 1]; ++k) {
          const std::int32_t j = cell_members_[k];
          if (j <= static_cast<std::int32_t>(i)) continue;
          const double rx = x[i] - x[j], ry = y[i] - y[j];
          const double cut = p_.radius[i] + p_.radius[j] + skin_;
          if (rx * rx + ry * ry < cut * cut) row.push_back(j);
        }
      }
    }
    std::sort(row.begin(), row.end());
    for (std::int32_t j : row) {
      next.first.push_back(static_cast<std::int32_t>(i));
      next.second.push_back(j);
    }
    next.row_start[i + 1] = static_cast<std::int64_t>(next.first.size());
  }
  const std::size_t m = next.first.size();
  next.xi.assign(m, 0.0);
  next.vt_last.assign(m, 0.0);
  next.damping.resize(m);
  for (std::size_t k = 0; k < m; ++k) {
    const double mi = p_.mass[next.first[k]], mj = p_.mass[next.second[k]];
    next.damping[k] = scene_.contact.damping_rate * mi * mj / (mi + mj);
  }
  next.touching.assign(m, 0);
  next.sliding.assign(m, 0);
  // Carry tangential history over: both lists have rows sorted by `second`.
  if (!pairs_.row_start.empty()) {
    for (std::size_t i = 0; i < n; ++i) {
      std::int64_t a = pairs_.row_start[i];
      const std::int64_t a_end = pairs_.row_start[i + 1];
      for (std::int64_t b = next.row_start[i]; b < next.row_start[i + 1] && a < a_end; ++b) {
        while (a < a_end && pairs_.second[a] < next.second[b]) ++a;
        if (a < a_end && pairs_.second[a] == next.second[b]) {
          next.xi[b] = pairs_.xi[a];
          next.vt_last[b] = pairs_.vt_last[a];
          next.touching[b] = pairs_.touching[a];
          next.sliding[b] = pairs_.sliding[a];
        }
      }
    }
  }
  std::swap(pairs_, spare_pairs_);
  x_at_build_.assign(x.begin(), x.end());
  y_at_build_.assign(y.begin(), y.end());
  partition_blocks();
  ++counters_.list_builds;
}

void System::partition_blocks() {
  // Blocks of contiguous disks with about equal numbers of pairs (system_step.cpp).
  const auto n = static_cast<std::int64_t>(p_.size());
  const auto m = static_cast<std::int64_t>(pairs_.size());
  const int threads = std::max(1, scene_.integration.threads);
  const PairList& q = pairs_;
  blocks_.resize(threads);
  std::int64_t i = 0;
  for (int b = 0; b < threads; ++b) {
    Block& block = blocks_[b];
    block.begin = i;
    const std::int64_t target = m * (b + 1) / threads;
    while (i < n && (b == threads - 1 || q.row_start[i] < target)) ++i;
    // A multiple of four, so that the groups of four disks the corrector takes together do
    // not depend on the thread count (system_step.cpp, correct_disks).
    i = std::min(n, (i + 3) / 4 * 4);
    block.end = i;
  }
  row_cross_.resize(n);
  cross_pairs_.clear();
  for (Block& block : blocks_) {
    block.cross_begin = static_cast<std::int64_t>(cross_pairs_.size());
    block.cross_in.clear();
    for (std::int64_t r = block.begin; r < block.end; ++r) {
      const auto row_begin = q.second.begin() + q.row_start[r];
      const auto row_end = q.second.begin() + q.row_start[r + 1];
      const auto cross = std::lower_bound(row_begin, row_end, block.end);
      row_cross_[r] = cross - q.second.begin();
      for (std::int64_t k = row_cross_[r]; k < q.row_start[r + 1]; ++k) cross_pairs_.push_back(k);
    }
    block.cross_end = static_cast<std::int64_t>(cross_pairs_.size());
    // A batch holds whole rows: at least the longest row of the block (system_step.cpp).
    std::int64_t longest = 0;
    for (std::int64_t r = block.begin; r < block.end; ++r)
      longest = std::max(longest, row_cross_[r] - q.row_start[r]);
    block.batch.resize(std::max<std::int64_t>(detail::kPairBatch, longest));
  }
  for (std::size_t x = 0; x < cross_pairs_.size(); ++x) {
    const std::int64_t j = q.second[cross_pairs_[x]];
    const auto owner = std::upper_bound(blocks_.begin(), blocks_.end(), j,
                                        [](std::int64_t d, const Block& b) { return d < b.end; });
    owner->cross_in.push_back(static_cast<std::int64_t>(x));
  }
  cross_force_.resize(static_cast<std::int64_t>(cross_pairs_.size()));
}

void System::check_failure() {
  if (failure_kind_ == detail::kNone) return;
  const std::string when =
      "at t = " + std::to_string(time_) + " (step of " + std::to_string(dt_) + ")";
  const std::string remedy =
      " Try a smaller integration.time_step_factor, a smaller load, or more damping.";
  switch (failure_kind_) {
    case detail::kCentreInside: {
      const auto i = pairs_.first[failed_pair_], j = pairs_.second[failed_pair_];
      throw NumericalFailure("numerical blow-up " + when + ": the centre of disk " +
                                 std::to_string(p_.id[i]) + " entered disk " +
                                 std::to_string(p_.id[j]) + " (overlap larger than a radius)." +
                                 remedy,
                             time_);
    }
    case detail::kNotFinite:
      throw NumericalFailure("numerical blow-up " + when + ": the force on disk " +
                                 std::to_string(p_.id[failed_particle_]) + " is not finite." +
                                 remedy,
                             time_);
    case detail::kOutsideWalls:
      throw NumericalFailure("numerical blow-up " + when + ": disk " +
                                 std::to_string(p_.id[failed_particle_]) +
                                 " escaped through a wall (centre outside the box)." + remedy,
                             time_);
    default:
      throw NumericalFailure("numerical blow-up " + when + ": the wall box is " +
                                 std::to_string(width()) + " x " + std::to_string(height()) +
                                 " (a wall escaped)." + remedy,
                             time_);
  }
}

namespace {

#if defined(__SSE__)
// MXCSR flush-to-zero (bit 15) and denormals-are-zero (bit 6).
constexpr unsigned int kFlushDenormals = 0x8040;

/// Flushes subnormal numbers to zero on this thread and on the OpenMP pool's while it
/// lives, and restores the caller's floating-point mode afterwards (also on a throw).
/// Resting disks drive Gear's higher derivatives into subnormal numbers, which cost ~100
/// cycles per operation.
class FlushDenormals {
 public:
  explicit FlushDenormals(int threads) : threads_(threads), saved_(_mm_getcsr()) {
    set_everywhere(saved_ | kFlushDenormals);
  }
  ~FlushDenormals() { set_everywhere(saved_); }
  FlushDenormals(const FlushDenormals&) = delete;
  FlushDenormals& operator=(const FlushDenormals&) = delete;

 private:
  void set_everywhere(unsigned int mode) const {
    _mm_setcsr(mode);
    if (threads_ > 1) {
#pragma omp parallel num_threads(threads_)
      _mm_setcsr(mode);
    }
  }
  int threads_;
  unsigned int saved_;
};
#else
// Without SSE there is no MXCSR; subnormals then cost what the hardware makes them cost.
class FlushDenormals {
 public:
  explicit FlushDenormals(int) {}
};
#endif

}  // namespace

std::int64_t System::advance(std::int64_t steps, const std::function<bool()>& after_step) {
  const auto& c = scene_.contact;
  const bool field = static_cast<bool>(field_of_t);
  // Select the instantiation once per call; the step itself has no branches on features.
  const StepFn fn =
      step_for(scene_.integration.integrator == IntegratorKind::gear5,
               c.normal_law == NormalLaw::overlap_area, c.k_t > 0.0 && c.friction > 0.0, field,
               scene_.output.energy_ledger && !field);
  const FlushDenormals flush(static_cast<int>(blocks_.size()));
  // The step's trapezoidal wall work needs the applied stresses at the current time
  // (the load functions may have been replaced since the last call).
  sigma1_ = sigma1_of_t(time_);
  sigma2_ = sigma2_of_t(time_);
  std::int64_t done = 0;
  while (done < steps) {
    (this->*fn)();
    ++done;
    if (failure_kind_ != detail::kNone) check_failure();
    if (after_step && !after_step()) break;
  }
  return done;
}

double System::kinetic_energy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    e += 0.5 * p_.mass[i] * (p_.vx[i] * p_.vx[i] + p_.vy[i] * p_.vy[i]);
    e += 0.5 * p_.w[i] * p_.w[i] / p_.inv_inertia[i];
  }
  e += 0.5 * right_.mass * right_.v * right_.v + 0.5 * top_.mass * top_.v * top_.v;
  return e;
}

double System::elastic_energy() const {
  return measure_contacts(false, true).elastic_energy;
}

ContactForce System::contact_force(std::size_t k) const {
  const auto i = pairs_.first.at(k), j = pairs_.second.at(k);
  const double rx = p_.x[i] - p_.x[j], ry = p_.y[i] - p_.y[j];
  const double ri = p_.radius[i], rj = p_.radius[j];
  const double s2 = rx * rx + ry * ry, reach = ri + rj;
  ContactForce f;
  if (s2 >= reach * reach) return f;
  const auto& c = scene_.contact;
  const contact::PairFrame g = contact::pair_frame(p_, i, j, rx, ry, s2, reach);
  const double damping = pairs_.damping[k];
  // From the disks' stored reciprocals and the frame's, as the step and the sample compute it.
  const double f_elastic = contact::elastic_normal(
      c.normal_law, c.k_n, ri, rj, g.s, p_.inv_radius[i], p_.inv_radius[j], g.inv_s, g.inv_reach);
  const double floor = c.allow_attraction ? -std::numeric_limits<double>::infinity() : 0.0;
  f.normal = contact::normal_force(f_elastic, damping, g.vn, floor);
  const bool friction = c.k_t > 0.0 && c.friction > 0.0;
  f.tangential =
      friction ? contact::tangential_force(c.k_t, pairs_.xi[k], damping, g.vt) : -damping * g.vt;
  f.sliding = pairs_.sliding[k] != 0;
  f.fx = f.normal * g.nx + f.tangential * g.tx;
  f.fy = f.normal * g.ny + f.tangential * g.ty;
  return f;
}

std::array<double, 3> System::internal_stress() const {
  return measure_contacts(true, false).stress;
}

ContactMeasures System::contact_measures() const {
  return measure_contacts(true, true);
}

double System::packing_fraction() const {
  double a = 0.0;
  for (double r : p_.radius) a += M_PI * r * r;
  return a / (width() * height());
}

std::int64_t System::wall_contacts() const {
  std::int64_t c = 0;
  const double xr = width(), yt = height();
  for (std::size_t i = 0; i < p_.size(); ++i)
    contact::for_each_wall_overlap(p_.x[i], p_.y[i], p_.radius[i], xr, yt,
                                   [&](int, int, double, double) { ++c; });
  return c;
}

double System::coordination_number() const {
  std::int64_t c = 0;
  for (std::size_t k = 0; k < pairs_.size(); ++k) c += pairs_.touching[k];
  return (2.0 * c + wall_contacts()) / p_.size();
}

}  // namespace shakedown::dem
