#include "dem/system.hpp"

#include <omp.h>
#include <xmmintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "common/error.hpp"
#include "dem/contact_law.hpp"

namespace shakedown::dem {

namespace {

// Gear's fifth-order corrector for second-order equations with velocity-dependent forces
// (Gear 1971; Allen & Tildesley, App. E): 3/20 instead of 3/16 for the position term.
constexpr double kGear0 = 3.0 / 20.0;
constexpr double kGear1 = 251.0 / 360.0;
constexpr double kGear3 = 11.0 / 18.0;
constexpr double kGear4 = 1.0 / 6.0;
constexpr double kGear5 = 1.0 / 60.0;

// MXCSR flush-to-zero (bit 15) and denormals-are-zero (bit 6).
constexpr unsigned int kFlushDenormals = 0x8040;

enum FailureKind : int {
  kNone = 0,
  kCentreInside = 1,
  kNotFinite = 2,
  kOutsideWalls = 3,
  kWallBox = 4,
};

/// Taylor predictor of one degree of freedom with derivatives (x, v, a, b, c, e), in
/// Horner form on local copies: the values are loaded once and stored once, so the
/// compiler need not assume that the arrays alias and the chains of different degrees
/// of freedom overlap.
struct GearPredictor {
  double dt, h2, h3, h4, h5;  // dt, dt/2 … dt/5
  explicit GearPredictor(double step)
      : dt(step), h2(step / 2.0), h3(step / 3.0), h4(step / 4.0), h5(step / 5.0) {}
  inline void apply(double& x, double& v, double& a, double& b, double& c, double e) const {
    const double x0 = x, v0 = v, a0 = a, b0 = b, c0 = c;
    x = x0 + dt * (v0 + h2 * (a0 + h3 * (b0 + h4 * (c0 + h5 * e))));
    v = v0 + dt * (a0 + h2 * (b0 + h3 * (c0 + h4 * e)));
    a = a0 + dt * (b0 + h2 * (c0 + h3 * e));
    b = b0 + dt * (c0 + h2 * e);
    c = c0 + dt * e;
  }
  /// The same without the position (rotation: the angle is not tracked).
  inline void apply_rate(double& v, double& a, double& b, double& c, double e) const {
    const double v0 = v, a0 = a, b0 = b, c0 = c;
    v = v0 + dt * (a0 + h2 * (b0 + h3 * (c0 + h4 * e)));
    a = a0 + dt * (b0 + h2 * (c0 + h3 * e));
    b = b0 + dt * (c0 + h2 * e);
    c = c0 + dt * e;
  }
};

/// Gear corrector given the computed acceleration; the error is computed − predicted.
struct GearCorrector {
  double cx, cv, cb, cc, ce;
  explicit GearCorrector(double dt)
      : cx(kGear0 * dt * dt / 2.0),
        cv(kGear1 * dt / 2.0),
        cb(kGear3 * 3.0 / dt),
        cc(kGear4 * 12.0 / (dt * dt)),
        ce(kGear5 * 60.0 / (dt * dt * dt)) {}
  inline void apply(double& x, double& v, double& a, double& b, double& c, double& e,
                    double a_new) const {
    const double da = a_new - a;
    x += cx * da;
    v += cv * da;
    a = a_new;
    b += cb * da;
    c += cc * da;
    e += ce * da;
  }
  inline void apply_rate(double& v, double& a, double& b, double& c, double& e,
                         double a_new) const {
    const double da = a_new - a;
    v += cv * da;
    a = a_new;
    b += cb * da;
    c += cc * da;
    e += ce * da;
  }
};

}  // namespace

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
  sigma1_of_t = [p0 = scene_.loading.p0](double) { return p0; };
  sigma2_of_t = sigma1_of_t;
  build_neighbour_list();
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

void System::build_neighbour_list() {
  const std::size_t n = p_.size();
  const double h = 2.0 * max_radius_ + skin_;
  double xmin = std::numeric_limits<double>::max(), ymin = xmin, xmax = -xmin, ymax = -xmin;
  for (std::size_t i = 0; i < n; ++i) {
    xmin = std::min(xmin, p_.x[i]);
    xmax = std::max(xmax, p_.x[i]);
    ymin = std::min(ymin, p_.y[i]);
    ymax = std::max(ymax, p_.y[i]);
  }
  const auto nx = static_cast<std::int64_t>(std::max(1.0, std::floor((xmax - xmin) / h)));
  const auto ny = static_cast<std::int64_t>(std::max(1.0, std::floor((ymax - ymin) / h)));
  const double hx = (xmax - xmin) / nx + 1e-300, hy = (ymax - ymin) / ny + 1e-300;
  auto cell_of = [&](std::size_t i) {
    const auto cx =
        std::clamp<std::int64_t>(static_cast<std::int64_t>((p_.x[i] - xmin) / hx), 0, nx - 1);
    const auto cy =
        std::clamp<std::int64_t>(static_cast<std::int64_t>((p_.y[i] - ymin) / hy), 0, ny - 1);
    return cy * nx + cx;
  };
  // Counting sort of particles into cells.
  std::vector<std::int64_t> cell_start(nx * ny + 1, 0), cell_of_particle(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell_of_particle[i] = cell_of(i);
    ++cell_start[cell_of_particle[i] + 1];
  }
  std::partial_sum(cell_start.begin(), cell_start.end(), cell_start.begin());
  std::vector<std::int32_t> cell_members(n);
  {
    std::vector<std::int64_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      cell_members[fill[cell_of_particle[i]]++] = static_cast<std::int32_t>(i);
  }

  PairList next;
  next.row_start.assign(n + 1, 0);
  next.first.reserve(pairs_.size() + n);
  next.second.reserve(pairs_.size() + n);
  std::vector<std::int32_t> row;
  for (std::size_t i = 0; i < n; ++i) {
    row.clear();
    const std::int64_t c = cell_of_particle[i], cx = c % nx, cy = c / nx;
    for (std::int64_t dy = -1; dy <= 1; ++dy) {
      for (std::int64_t dx = -1; dx <= 1; ++dx) {
        const std::int64_t ox = cx + dx, oy = cy + dy;
        if (ox < 0 || oy < 0 || ox >= nx || oy >= ny) continue;
        const std::int64_t o = oy * nx + ox;
        for (std::int64_t k = cell_start[o]; k < cell_start[o + 1]; ++k) {
          const std::int32_t j = cell_members[k];
          if (j <= static_cast<std::int32_t>(i)) continue;
          const double rx = p_.x[i] - p_.x[j], ry = p_.y[i] - p_.y[j];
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
  next.fx.assign(m, 0.0);
  next.fy.assign(m, 0.0);
  next.ft_lever.assign(m, 0.0);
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
          next.fx[b] = pairs_.fx[a];
          next.fy[b] = pairs_.fy[a];
          next.ft_lever[b] = pairs_.ft_lever[a];
        }
      }
    }
  }
  // Transposed index: for each particle the pairs where it is `second`.
  next.as_second_start.assign(n + 1, 0);
  for (std::size_t k = 0; k < m; ++k) ++next.as_second_start[next.second[k] + 1];
  std::partial_sum(next.as_second_start.begin(), next.as_second_start.end(),
                   next.as_second_start.begin());
  next.as_second.resize(m);
  {
    std::vector<std::int64_t> fill(next.as_second_start.begin(), next.as_second_start.end() - 1);
    for (std::size_t k = 0; k < m; ++k) next.as_second[fill[next.second[k]]++] = k;
  }
  pairs_ = std::move(next);
  x_at_build_ = p_.x;
  y_at_build_ = p_.y;
  ++counters_.list_builds;
}

template <IntegratorKind I, NormalLaw L, bool Friction, bool Field, bool Ledger>
void System::step_impl() {
  const double dt = dt_;
  const auto n = static_cast<std::int64_t>(p_.size());
  const int threads = scene_.integration.threads;
  // Time from a step count, not by repeated addition (no drift of the load phase).
  const double t_new = time_origin_ + static_cast<double>(steps_ + 1) * dt;
  Particles& p = p_;

  // 1. Predict disks and walls to t + dt.
  double max_disp2 = 0.0;
  const GearPredictor predict(dt);
#pragma omp parallel for if (threads > 1) num_threads(threads) schedule(static) \
    reduction(max                                                               \
              : max_disp2)
  for (std::int64_t i = 0; i < n; ++i) {
    if constexpr (I == IntegratorKind::gear5) {
      predict.apply(p.x[i], p.vx[i], p.ax[i], p.bx[i], p.cx[i], p.ex[i]);
      predict.apply(p.y[i], p.vy[i], p.ay[i], p.by[i], p.cy[i], p.ey[i]);
      predict.apply_rate(p.w[i], p.aw[i], p.bw[i], p.cw[i], p.ew[i]);
    } else {
      p.x[i] += (p.vx[i] + 0.5 * dt * p.ax[i]) * dt;
      p.y[i] += (p.vy[i] + 0.5 * dt * p.ay[i]) * dt;
      p.vx[i] += dt * p.ax[i];
      p.vy[i] += dt * p.ay[i];
      p.w[i] += dt * p.aw[i];
    }
    const double ux = p.x[i] - x_at_build_[i], uy = p.y[i] - y_at_build_[i];
    max_disp2 = std::max(max_disp2, ux * ux + uy * uy);
  }
  // The centre of mass of the field is summed serially: a reduction's order (and so its
  // last bits, which the chaotic packing amplifies) would depend on the thread count.
  double mx_sum = 0.0, my_sum = 0.0, m_sum = 0.0;
  if constexpr (Field) {
    for (std::int64_t i = 0; i < n; ++i) {
      mx_sum += p.mass[i] * p.x[i];
      my_sum += p.mass[i] * p.y[i];
      m_sum += p.mass[i];
    }
  }
  const double right_before = right_.displacement, top_before = top_.displacement;
  const double width_before = width(), height_before = height();
  for (MovingWall* wall : {&right_, &top_}) {
    if constexpr (I == IntegratorKind::gear5) {
      predict.apply(wall->displacement, wall->v, wall->a, wall->b, wall->c, wall->e);
    } else {
      wall->displacement += (wall->v + 0.5 * dt * wall->a) * dt;
      wall->v += dt * wall->a;
    }
  }
  const double sigma1_before = sigma1_, sigma2_before = sigma2_;
  sigma1_ = sigma1_of_t(t_new);
  sigma2_ = sigma2_of_t(t_new);
  const double field = Field ? field_of_t(t_new) : 0.0;
  const double x_cm = Field ? mx_sum / m_sum : 0.0, y_cm = Field ? my_sum / m_sum : 0.0;

  // 2. Rebuild the neighbour list when a disk may have moved into a pair's cut-off.
  if (4.0 * max_disp2 > skin_ * skin_) build_neighbour_list();

  // 3. Pair forces.
  PairList& q = pairs_;
  const auto m = static_cast<std::int64_t>(q.size());
  const double k_n = scene_.contact.k_n, k_t = scene_.contact.k_t, mu = scene_.contact.friction;
  const double nu = scene_.contact.damping_rate;
  const double f_floor =
      scene_.contact.allow_attraction ? -std::numeric_limits<double>::infinity() : 0.0;
  std::int64_t contacts = 0, sliding = 0, made = 0, broken = 0;
  std::int64_t failed_pair = std::numeric_limits<std::int64_t>::max();
  double fric_loss = 0.0, visc_loss = 0.0;
#pragma omp parallel for if (threads > 1) num_threads(threads) schedule(static) \
    reduction(+ : contacts, sliding, made, broken, fric_loss, visc_loss) \
    reduction(min : failed_pair)
  for (std::int64_t k = 0; k < m; ++k) {
    const std::int32_t i = q.first[k], j = q.second[k];
    const double rx = p.x[i] - p.x[j], ry = p.y[i] - p.y[j];
    const double ri = p.radius[i], rj = p.radius[j];
    const double s2 = rx * rx + ry * ry, reach = ri + rj;
    if (s2 >= reach * reach) {
      if (q.touching[k]) {
        ++broken;
        if constexpr (Friction && Ledger) fric_loss += 0.5 * k_t * q.xi[k] * q.xi[k];
        q.touching[k] = 0;
        q.xi[k] = 0.0;
      }
      q.fx[k] = q.fy[k] = q.ft_lever[k] = 0.0;
      continue;
    }
    const bool new_contact = !q.touching[k];
    if (new_contact) {
      ++made;
      q.touching[k] = 1;
    }
    ++contacts;
    const double s = std::sqrt(s2), inv_s = 1.0 / s;
    if (s < std::max(ri, rj)) failed_pair = std::min<std::int64_t>(failed_pair, k);
    const double nx = rx * inv_s, ny = ry * inv_s;  // from j to i
    const double tx = -ny, ty = nx;                 // z × n
    const double damping = q.damping[k];            // ν m_ij
    // Lever arms r_i s/(r_i + r_j) and r_j s/(r_i + r_j): the contact point divides the
    // branch vector in the ratio of the radii, so the pair's forces act at one point
    // (angular momentum is conserved exactly) and gears with r_i ω_i = −r_j ω_j roll
    // without slip (MODEL.md §2.1); for touching disks the levers are the radii.
    const double lever = s / reach;
    const double spin = (ri * p.w[i] + rj * p.w[j]) * lever;
    const double vcx = p.vx[i] - p.vx[j] - spin * tx, vcy = p.vy[i] - p.vy[j] - spin * ty;
    const double vn = vcx * nx + vcy * ny, vt = vcx * tx + vcy * ty;
    double f_elastic;
    if constexpr (L == NormalLaw::overlap_area) {
      // k_n A / (2 (a + b)); this division is off the critical path (sqrt → 1/s → A).
      f_elastic =
          0.5 * k_n / reach * overlap_area(ri, rj, s, p.inv_radius[i], p.inv_radius[j], inv_s);
    } else {
      f_elastic = k_n * (reach - s);
    }
    const double f_normal = std::max(f_elastic - damping * vn, f_floor);
    double f_tangent = 0.0;
    if constexpr (Friction) {
      // ξ is integrated to second order: with Gear by the trapezoidal rule between the
      // last and the predicted tangential velocity, with Verlet by the half-step velocity
      // v_t − ½ dt a_t (old accelerations). The end-of-step velocity alone (rectangle
      // rule) made both integrators first order (bench/accuracy).
      double vt_step;
      if constexpr (I == IntegratorKind::gear5) {
        vt_step = new_contact ? vt : 0.5 * (q.vt_last[k] + vt);
        q.vt_last[k] = vt;
      } else {
        const double at = (p.ax[i] - p.ax[j]) * tx + (p.ay[i] - p.ay[j]) * ty -
                          (ri * p.aw[i] + rj * p.aw[j]) * lever;
        vt_step = vt - 0.5 * dt * at;
      }
      const double xi_old = q.xi[k];
      const double trial = xi_old + vt_step * dt;
      const double cap = mu * f_elastic;
      double xi = trial;
      if (k_t * std::abs(trial) > cap) {
        xi = std::copysign(cap / k_t, trial);
        ++sliding;
        // Work of the mean spring force over the step, ½k_t(ξ_old + ξ)(ξ* − ξ_old), minus
        // the change of stored energy: exact Coulomb dissipation for steady sliding, and
        // zero for a sticking step, consistent with the trapezoidal work of the integrator.
        if constexpr (Ledger) fric_loss += 0.5 * k_t * (xi_old + xi) * (trial - xi);
      }
      q.xi[k] = xi;
      f_tangent = -k_t * xi - damping * vt;
    } else {
      f_tangent = -damping * vt;
    }
    if constexpr (Ledger) {
      const double viscous_normal = f_normal - f_elastic;
      const double viscous_tangent = f_tangent - (Friction ? -k_t * q.xi[k] : 0.0);
      visc_loss -= (viscous_normal * vn + viscous_tangent * vt) * dt;
    }
    q.fx[k] = f_normal * nx + f_tangent * tx;
    q.fy[k] = f_normal * ny + f_tangent * ty;
    q.ft_lever[k] = f_tangent * lever;  // torque on disk i is −r_i × this (see lever above)
  }

  // 4. Gather per disk, add wall contacts and the field, correct.
  const double x_right = width(), y_top = height();
  const double v_right = right_.v, v_top = top_.v;
  double wall_visc = 0.0;
  // Per-disk wall reactions, summed serially below: an OpenMP reduction's order depends
  // on the thread count, and the walls' motion must not.
  wall_force_right_.resize(n);
  wall_force_top_.resize(n);
  std::int64_t failed_particle = std::numeric_limits<std::int64_t>::max();
  int particle_kind = kNone;
  const GearCorrector gear(dt);
#pragma omp parallel for if (threads > 1) num_threads(threads) schedule(static) \
    reduction(+ : wall_visc) reduction(min : failed_particle) \
    reduction(max : particle_kind)
  for (std::int64_t i = 0; i < n; ++i) {
    double fx = 0.0, fy = 0.0, ft_sum = 0.0;
    for (std::int64_t k = q.row_start[i]; k < q.row_start[i + 1]; ++k) {
      fx += q.fx[k];
      fy += q.fy[k];
      ft_sum += q.ft_lever[k];
    }
    for (std::int64_t s = q.as_second_start[i]; s < q.as_second_start[i + 1]; ++s) {
      const std::int64_t k = q.as_second[s];
      fx -= q.fx[k];
      fy -= q.fy[k];
      ft_sum += q.ft_lever[k];
    }
    const double r = p.radius[i], mi = p.mass[i];
    const double xi = p.x[i], yi = p.y[i];
    double on_right = 0.0, on_top = 0.0;
    // Walls: left x = 0, right x = x_right, bottom y = 0, top y = y_top; the damping acts
    // on the approach velocity, the total force is clipped like a disk contact's.
    if (xi < r) {
      const double f = std::max(k_n * (r - xi) - nu * mi * p.vx[i], f_floor);
      fx += f;
      if constexpr (Ledger) wall_visc += (f - k_n * (r - xi)) * -p.vx[i] * dt;
    }
    if (x_right - xi < r) {
      const double approach = p.vx[i] - v_right;
      const double f = std::max(k_n * (r - (x_right - xi)) + nu * mi * approach, f_floor);
      fx -= f;
      on_right = f;
      if constexpr (Ledger) wall_visc += (f - k_n * (r - (x_right - xi))) * approach * dt;
    }
    if (yi < r) {
      const double f = std::max(k_n * (r - yi) - nu * mi * p.vy[i], f_floor);
      fy += f;
      if constexpr (Ledger) wall_visc += (f - k_n * (r - yi)) * -p.vy[i] * dt;
    }
    if (y_top - yi < r) {
      const double approach = p.vy[i] - v_top;
      const double f = std::max(k_n * (r - (y_top - yi)) + nu * mi * approach, f_floor);
      fy -= f;
      on_top = f;
      if constexpr (Ledger) wall_visc += (f - k_n * (r - (y_top - yi))) * approach * dt;
    }
    wall_force_right_[i] = on_right;
    wall_force_top_[i] = on_top;
    if constexpr (Field) {
      fx += mi * field * (x_cm - xi);
      fy += mi * field * (y_cm - yi);
    }
    const double ax = fx * p.inv_mass[i], ay = fy * p.inv_mass[i];
    const double aw = -r * ft_sum * p.inv_inertia[i];
    if (!std::isfinite(ax + ay + aw)) {
      failed_particle = std::min<std::int64_t>(failed_particle, i);
      particle_kind = std::max<int>(particle_kind, kNotFinite);
    } else if (!(xi >= 0.0 && xi <= x_right && yi >= 0.0 && yi <= y_top)) {
      failed_particle = std::min<std::int64_t>(failed_particle, i);
      particle_kind = std::max<int>(particle_kind, kOutsideWalls);
    }
    if constexpr (I == IntegratorKind::gear5) {
      gear.apply(p.x[i], p.vx[i], p.ax[i], p.bx[i], p.cx[i], p.ex[i], ax);
      gear.apply(p.y[i], p.vy[i], p.ay[i], p.by[i], p.cy[i], p.ey[i], ay);
      gear.apply_rate(p.w[i], p.aw[i], p.bw[i], p.cw[i], p.ew[i], aw);
    } else {
      p.vx[i] += 0.5 * dt * (ax - p.ax[i]);
      p.vy[i] += 0.5 * dt * (ay - p.ay[i]);
      p.w[i] += 0.5 * dt * (aw - p.aw[i]);
      p.ax[i] = ax;
      p.ay[i] = ay;
      p.aw[i] = aw;
    }
  }

  // 5. Walls: applied load, disk reactions, optional wall damping.
  const double nu_wall = scene_.walls.damping_rate;
  double force_on_right = 0.0, force_on_top = 0.0;
  for (std::int64_t i = 0; i < n; ++i) {
    force_on_right += wall_force_right_[i];
    force_on_top += wall_force_top_[i];
  }
  right_.contact_force = force_on_right;
  top_.contact_force = force_on_top;
  const double load_right = -sigma1_ * height(), load_top = -sigma2_ * width();
  for (auto [wall, load] : {std::pair{&right_, load_right}, std::pair{&top_, load_top}}) {
    const double a_new = (wall->contact_force + load) / wall->mass - nu_wall * wall->v;
    if constexpr (Ledger) wall_visc += wall->mass * nu_wall * wall->v * wall->v * dt;
    if constexpr (I == IntegratorKind::gear5) {
      gear.apply(wall->displacement, wall->v, wall->a, wall->b, wall->c, wall->e, a_new);
    } else {
      wall->v += 0.5 * dt * (a_new - wall->a);
      wall->a = a_new;
    }
  }
  if constexpr (Ledger) {
    // Work of the applied stresses, trapezoidal in stress and wall length.
    ledger_.wall_work += -0.5 * (sigma1_before + sigma1_) * 0.5 * (height_before + height()) *
                         (right_.displacement - right_before);
    ledger_.wall_work += -0.5 * (sigma2_before + sigma2_) * 0.5 * (width_before + width()) *
                         (top_.displacement - top_before);
    ledger_.frictional_dissipation += fric_loss;
    ledger_.viscous_dissipation += visc_loss + wall_visc;
  }

  counters_.contacts = contacts;
  counters_.sliding = sliding;
  counters_.made += made;
  counters_.broken += broken;
  if (contacts > 0)
    counters_.max_sliding_fraction =
        std::max(counters_.max_sliding_fraction, static_cast<double>(sliding) / contacts);
  ++steps_;
  time_ = t_new;

  failure_kind_ = kNone;
  if (failed_pair != std::numeric_limits<std::int64_t>::max()) {
    failure_kind_ = kCentreInside;
    failed_pair_ = failed_pair;
  } else if (particle_kind != kNone) {
    failure_kind_ = particle_kind;
    failed_particle_ = failed_particle;
  } else if (!(width() > 0.0 && height() > 0.0 && std::isfinite(width() + height()) &&
               width() < 1e3 * right_.origin && height() < 1e3 * top_.origin)) {
    failure_kind_ = kWallBox;
  }
}

void System::check_failure() {
  if (failure_kind_ == kNone) return;
  const std::string when =
      "at t = " + std::to_string(time_) + " (step of " + std::to_string(dt_) + ")";
  const std::string remedy =
      " Try a smaller integration.time_step_factor, a smaller load, or more damping.";
  switch (failure_kind_) {
    case kCentreInside: {
      const auto i = pairs_.first[failed_pair_], j = pairs_.second[failed_pair_];
      throw NumericalFailure("numerical blow-up " + when + ": the centre of disk " +
                                 std::to_string(p_.id[i]) + " entered disk " +
                                 std::to_string(p_.id[j]) + " (overlap larger than a radius)." +
                                 remedy,
                             time_);
    }
    case kNotFinite:
      throw NumericalFailure("numerical blow-up " + when + ": the force on disk " +
                                 std::to_string(p_.id[failed_particle_]) + " is not finite." +
                                 remedy,
                             time_);
    case kOutsideWalls:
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
using StepFn = void (System::*)();
}

std::int64_t System::advance(std::int64_t steps, const std::function<bool()>& after_step) {
  const auto& c = scene_.contact;
  const bool friction = c.k_t > 0.0 && c.friction > 0.0;
  const bool field = static_cast<bool>(field_of_t);
  const bool ledger = scene_.output.energy_ledger && !field;
  const bool gear = scene_.integration.integrator == IntegratorKind::gear5;
  const bool area = c.normal_law == NormalLaw::overlap_area;
  // Select the instantiation once per call; the step itself has no branches on features.
  static constexpr StepFn table[2][2][2][2][2] = {
#define SD_LEDGER(I, L, F, G) \
  {&System::step_impl<I, L, F, G, false>, &System::step_impl<I, L, F, G, true>}
#define SD_FIELD(I, L, F) \
  { SD_LEDGER(I, L, F, false), SD_LEDGER(I, L, F, true) }
#define SD_FRICTION(I, L) \
  { SD_FIELD(I, L, false), SD_FIELD(I, L, true) }
#define SD_LAW(I) \
  { SD_FRICTION(I, NormalLaw::linear), SD_FRICTION(I, NormalLaw::overlap_area) }
      SD_LAW(IntegratorKind::velocity_verlet), SD_LAW(IntegratorKind::gear5)};
#undef SD_LAW
#undef SD_FRICTION
#undef SD_FIELD
#undef SD_LEDGER
  const StepFn fn = table[gear][area][friction][field][ledger];
  // Resting disks drive the Gear derivatives into subnormal numbers, which cost ~100
  // cycles per operation; they are flushed to zero (on this thread and the OpenMP pool's),
  // and the caller's floating-point mode is restored afterwards.
  const int threads = scene_.integration.threads;
  const unsigned int saved_mode = _mm_getcsr();
  auto set_mode = [](unsigned int mode) { _mm_setcsr(mode); };
  set_mode(saved_mode | kFlushDenormals);
  if (threads > 1) {
#pragma omp parallel num_threads(threads)
    set_mode(saved_mode | kFlushDenormals);
  }
  // The step's trapezoidal wall work needs the applied stresses at the current time
  // (the load functions may have been replaced since the last call).
  sigma1_ = sigma1_of_t(time_);
  sigma2_ = sigma2_of_t(time_);
  std::int64_t done = 0;
  try {
    while (done < steps) {
      (this->*fn)();
      ++done;
      if (failure_kind_ != kNone) check_failure();
      if (after_step && !after_step()) break;
    }
  } catch (...) {
    set_mode(saved_mode);
    throw;
  }
  if (threads > 1) {
#pragma omp parallel num_threads(threads)
    set_mode(saved_mode);
  }
  set_mode(saved_mode);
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
  const double k_n = scene_.contact.k_n, k_t = scene_.contact.k_t;
  const bool area = scene_.contact.normal_law == NormalLaw::overlap_area;
  double e = 0.0;
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    const auto i = pairs_.first[k], j = pairs_.second[k];
    const double s = std::hypot(p_.x[i] - p_.x[j], p_.y[i] - p_.y[j]);
    const double ri = p_.radius[i], rj = p_.radius[j];
    if (s >= ri + rj) continue;
    e += area ? overlap_area_energy(k_n, ri, rj, s) : linear_energy(k_n, ri, rj, s);
    e += 0.5 * k_t * pairs_.xi[k] * pairs_.xi[k];
  }
  const double xr = width(), yt = height();
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const double r = p_.radius[i];
    for (double gap : {p_.x[i], xr - p_.x[i], p_.y[i], yt - p_.y[i]})
      if (gap < r) e += 0.5 * k_n * (r - gap) * (r - gap);
  }
  return e;
}

std::array<double, 3> System::internal_stress() const {
  // Elastic contact forces from the current geometry and springs (no damping), so the
  // stress is defined for a system that has not stepped yet as well.
  const double k_n = scene_.contact.k_n, k_t = scene_.contact.k_t;
  const bool area_law = scene_.contact.normal_law == NormalLaw::overlap_area;
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    const auto i = pairs_.first[k], j = pairs_.second[k];
    const double lx = p_.x[i] - p_.x[j], ly = p_.y[i] - p_.y[j];
    const double ri = p_.radius[i], rj = p_.radius[j], s = std::hypot(lx, ly);
    if (s >= ri + rj) continue;
    const double fn = area_law ? overlap_area_force(k_n, ri, rj, s) : linear_force(k_n, ri, rj, s);
    const double ft = -k_t * pairs_.xi[k];
    const double nx = lx / s, ny = ly / s, tx = -ny, ty = nx;
    const double fx = fn * nx + ft * tx, fy = fn * ny + ft * ty;
    sxx += fx * lx;
    syy += fy * ly;
    sxy += 0.5 * (fx * ly + fy * lx);
  }
  const double xr = width(), yt = height();
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const double r = p_.radius[i], x = p_.x[i], y = p_.y[i];
    // Elastic wall forces times the lever from the wall to the centre.
    if (x < r) sxx += k_n * (r - x) * x;
    if (xr - x < r) sxx += k_n * (r - (xr - x)) * (xr - x);
    if (y < r) syy += k_n * (r - y) * y;
    if (yt - y < r) syy += k_n * (r - (yt - y)) * (yt - y);
  }
  const double area = xr * yt;
  return {sxx / area, syy / area, sxy / area};
}

double System::packing_fraction() const {
  double a = 0.0;
  for (double r : p_.radius) a += M_PI * r * r;
  return a / (width() * height());
}

std::int64_t System::wall_contacts() const {
  std::int64_t c = 0;
  const double xr = width(), yt = height();
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const double r = p_.radius[i];
    for (double gap : {p_.x[i], xr - p_.x[i], p_.y[i], yt - p_.y[i]})
      if (gap < r) ++c;
  }
  return c;
}

double System::coordination_number() const {
  std::int64_t c = 0;
  for (std::size_t k = 0; k < pairs_.size(); ++k) c += pairs_.touching[k];
  return (2.0 * c + wall_contacts()) / p_.size();
}

}  // namespace shakedown::dem
