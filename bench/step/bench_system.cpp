#include "bench/step/bench_system.hpp"

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <random>

#include "common/error.hpp"

#ifndef SHAKEDOWN_BENCH_CACHE_DIR
#define SHAKEDOWN_BENCH_CACHE_DIR "bench_cache"
#endif

namespace shakedown::bench {

namespace {

double standard_normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - static_cast<double>(rng() >> 11) * 0x1.0p-53;
  const double u2 = static_cast<double>(rng() >> 11) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

/// The most nearly square factor pair nx ≤ ny of k.
std::pair<int, int> grid_of(int k) {
  int nx = static_cast<int>(std::sqrt(static_cast<double>(k)));
  while (nx > 1 && k % nx != 0) --nx;
  return {nx, k / nx};
}

dem::Scene tile_scene(dem::NormalLaw law) {
  dem::Scene scene;
  scene.source = "benchmark tile (built in code)";
  scene.grains.count = kTileDisks;
  scene.contact.normal_law = law;
  scene.loading.p0 = confining_pressure(law);
  scene.integration.skin = kBenchSkin;
  return scene;
}

/// FNV-1a of the resolved tile scene: the cache file name changes with any default the
/// preparation depends on, so a stale tile is never reused.
std::string scene_digest(const dem::Scene& scene) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : dem::to_toml(scene)) h = (h ^ c) * 0x100000001b3ull;
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
  return std::string(text, 8);
}

}  // namespace

double confining_pressure(dem::NormalLaw law) {
  return law == dem::NormalLaw::linear ? kLinearConfiningPressure : dem::Scene{}.loading.p0;
}

std::string default_cache_dir() {
  if (const char* env = std::getenv("SHAKEDOWN_BENCH_CACHE"); env && *env) return env;
  return SHAKEDOWN_BENCH_CACHE_DIR;
}

std::string law_name(dem::NormalLaw law) {
  return law == dem::NormalLaw::overlap_area ? "area" : "linear";
}

std::string integrator_name(dem::IntegratorKind integrator) {
  return integrator == dem::IntegratorKind::gear5 ? "gear5" : "verlet";
}

dem::Scene bench_scene(const BenchSystemSpec& spec) {
  dem::Scene scene;
  scene.source = "benchmark system (built in code)";
  scene.grains.count = spec.count;
  scene.contact.normal_law = spec.normal_law;
  scene.integration.integrator = spec.integrator;
  scene.integration.threads = spec.threads;
  scene.output.energy_ledger = spec.energy_ledger;
  scene.loading.p0 = confining_pressure(spec.normal_law);
  scene.integration.skin = kBenchSkin;
  if (spec.lammps_equivalent) {
    // A wall of mass 1e30 under a load that its contact forces nearly balance moves by
    // less than 1e-20 λ in a million steps: the fixed planes of fix wall/gran.
    scene.walls.mass = 1e30;
    scene.contact.allow_attraction = true;
  }
  return scene;
}

const dem::Packing& tile(dem::NormalLaw law, const std::string& cache_dir) {
  static std::mutex mutex;
  static std::map<std::pair<dem::NormalLaw, std::string>, std::unique_ptr<dem::Packing>> tiles;
  const std::lock_guard lock(mutex);
  auto& slot = tiles[{law, cache_dir}];
  if (slot) return *slot;
  const dem::Scene scene = tile_scene(law);
  const std::filesystem::path file =
      std::filesystem::path(cache_dir) / ("tile_" + std::to_string(kTileDisks) + "_" +
                                          law_name(law) + "_" + scene_digest(scene) + ".h5");
  if (std::filesystem::exists(file)) {
    slot = std::make_unique<dem::Packing>(dem::load_packing(file.string(), scene));
  } else {
    std::fprintf(stderr, "bench: preparing the %d-disk %s tile once (cached in %s) ...\n",
                 kTileDisks, law_name(law).c_str(), file.c_str());
    const auto start = std::chrono::steady_clock::now();
    dem::Packing packing = dem::prepare_sample(scene);
    std::filesystem::create_directories(file.parent_path());
    // Write under a private name and rename, so that concurrent first runs never read a
    // half-written file.
    const std::string partial = file.string() + ".tmp" + std::to_string(::getpid());
    dem::save_packing(partial, packing, scene);
    std::filesystem::rename(partial, file);
    std::fprintf(stderr, "bench: tile prepared in %.1f s: packing fraction %.4f, z = %.3f\n",
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                 packing.report.packing_fraction, packing.report.coordination_number);
    slot = std::make_unique<dem::Packing>(std::move(packing));
  }
  return *slot;
}

BenchPacking make_bench_packing(const BenchSystemSpec& spec, const std::string& cache_dir) {
  require(spec.count >= 1, "benchmark system: count must be ≥ 1");
  const dem::Packing& t = tile(spec.normal_law, cache_dir);
  const int copies = std::max(1, static_cast<int>(std::lround(double(spec.count) / kTileDisks)));
  const auto [nx, ny] = grid_of(copies);
  const dem::Particles& src = t.particles;
  const std::size_t per_tile = src.size();
  const double w = t.width, h = t.height;

  // Copies, odd columns mirrored in x and odd rows in y.
  const std::size_t n = per_tile * nx * ny;
  std::vector<double> x, y, r;
  x.reserve(n);
  y.reserve(n);
  r.reserve(n);
  for (int b = 0; b < ny; ++b)
    for (int a = 0; a < nx; ++a)
      for (std::size_t i = 0; i < per_tile; ++i) {
        x.push_back(a * w + (a % 2 ? w - src.x[i] : src.x[i]));
        y.push_back(b * h + (b % 2 ? h - src.y[i] : src.y[i]));
        r.push_back(src.radius[i]);
      }
  const double width = nx * w, height = ny * h;

  // Serpentine rows of cells of 2λ (dem::generate_disks' order).
  const std::vector<std::size_t> order =
      dem::spatial_order(x, y, width, height, 2.0 * dem::Scene{}.grains.mean_radius);

  BenchPacking out;
  out.scene = bench_scene(spec);
  out.scene.grains.count = static_cast<int>(n);
  out.width = width;
  out.height = height;
  out.tiles_x = nx;
  out.tiles_y = ny;
  out.tile_file = t.report.source;
  dem::Particles& p = out.particles;
  std::mt19937_64 rng(spec.seed);
  double mvx = 0.0, mvy = 0.0, msum = 0.0;
  for (std::size_t k : order) {
    p.x.push_back(x[k]);
    p.y.push_back(y[k]);
    p.radius.push_back(r[k]);
    p.id.push_back(static_cast<std::int64_t>(p.id.size()));
    const double vx = spec.speed * standard_normal(rng), vy = spec.speed * standard_normal(rng);
    p.vx.push_back(vx);
    p.vy.push_back(vy);
    p.w.push_back(spec.speed / r[k] * standard_normal(rng));
    const double m = r[k] * r[k];  // ∝ mass
    mvx += m * vx;
    mvy += m * vy;
    msum += m;
  }
  for (std::size_t i = 0; i < n; ++i) {
    p.vx[i] -= mvx / msum;
    p.vy[i] -= mvy / msum;
  }
  out.time_step = dem::derive_time_step(out.scene, p);
  return out;
}

dem::System make_bench_system(const BenchPacking& packing) {
  return dem::System(packing.scene, packing.particles, packing.width, packing.height,
                     packing.time_step.dt);
}

BenchFigures measure(const dem::Particles& p, double width, double height, double mean_radius) {
  BenchFigures f;
  const std::size_t n = p.size();
  f.disks = static_cast<std::int64_t>(n);
  double area = 0.0, r_max = 0.0;
  for (double r : p.radius) {
    area += M_PI * r * r;
    r_max = std::max(r_max, r);
  }
  f.packing_fraction = area / (width * height);
  // Cell grid of 2 r_max: contacts are pairs in neighbouring cells.
  const double hc = 2.0 * r_max;
  const auto cols = std::max<std::int64_t>(1, std::int64_t(width / hc));
  const auto rows = std::max<std::int64_t>(1, std::int64_t(height / hc));
  auto cell = [&](double v, double side, std::int64_t count) {
    return std::clamp<std::int64_t>(std::int64_t(v / side * count), 0, count - 1);
  };
  std::vector<std::vector<std::size_t>> grid(cols * rows);
  for (std::size_t i = 0; i < n; ++i)
    grid[cell(p.y[i], height, rows) * cols + cell(p.x[i], width, cols)].push_back(i);
  double overlap_sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto cx = cell(p.x[i], width, cols), cy = cell(p.y[i], height, rows);
    for (auto oy = std::max<std::int64_t>(0, cy - 1); oy <= std::min(rows - 1, cy + 1); ++oy)
      for (auto ox = std::max<std::int64_t>(0, cx - 1); ox <= std::min(cols - 1, cx + 1); ++ox)
        for (std::size_t j : grid[oy * cols + ox]) {
          if (j <= i) continue;
          const double s = std::hypot(p.x[i] - p.x[j], p.y[i] - p.y[j]);
          const double reach = p.radius[i] + p.radius[j];
          if (s < reach) {
            ++f.contacts;
            overlap_sum += reach - s;
          }
        }
    const double r = p.radius[i];
    for (double gap : {p.x[i], width - p.x[i], p.y[i], height - p.y[i]})
      if (gap < r) ++f.wall_contacts;
  }
  f.contacts_per_disk = 2.0 * f.contacts / n;
  f.coordination = (2.0 * f.contacts + f.wall_contacts) / n;
  f.mean_overlap = f.contacts ? overlap_sum / f.contacts / mean_radius : 0.0;
  return f;
}

BenchFigures measure(const BenchPacking& packing) {
  return measure(packing.particles, packing.width, packing.height,
                 packing.scene.grains.mean_radius);
}

}  // namespace shakedown::bench
