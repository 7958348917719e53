/// @file
/// Our side of the LAMMPS comparison (bench/peer/README.md): the benchmark packing of N
/// disks with the physics LAMMPS's gran/hooke/history + fix wall/gran can express —
/// linear normal law k_n δ, Cundall–Strack tangential spring k_t with Coulomb cap μ,
/// damping ν m_ij on the relative contact velocity, velocity Verlet, one thread, fixed
/// frictionless walls, attractive total normal force allowed, no energy ledger.
///
/// Sample runs:
///   shakedown_peer_run --disks 4000 --write-data peer_4000.data   # LAMMPS data file; prints
///                                                                 # the deck's -var values
///   shakedown_peer_run --disks 4000 --steps 20000                 # timed run
///   shakedown_peer_run --disks 4000 --steps 1000 --report-every 100   # equivalence check
///   shakedown_peer_run --disks 40000 --steps 2000 --threads 2         # two threads
///   shakedown_peer_run --disks 4000 --steps 20000 --law area          # the default law
///   shakedown_peer_run --disks 4000 --steps 20000 --kernel baseline   # SSE2 pair kernel
/// --threads, --law area, --ledger and --kernel leave the LAMMPS-equivalent physics (they measure
/// our own options on the same packing); the `digest` line (a hash of every disk's position,
/// velocity and acceleration bits) shows whether two runs are bit-identical.
///
/// Output lines start with a keyword so that run_peer.sh can parse them:
///   vars  -var … for in.peer          loop  <seconds> <steps> <disks>
///   state <step> <KE translation> <KE rotation> <disk–disk contacts>
///   digest <hex>

#include <fmt/core.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "bench/step/bench_system.hpp"
#include "common/error.hpp"

namespace {

namespace dem = shakedown::dem;
namespace sb = shakedown::bench;

/// Translational and rotational kinetic energy of the disks (walls excluded: LAMMPS's
/// planes have none).
std::pair<double, double> disk_kinetic_energy(const dem::System& system) {
  const dem::Particles& p = system.particles();
  double trans = 0.0, rot = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    trans += 0.5 * p.mass[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]);
    rot += 0.5 * p.w[i] * p.w[i] / p.inv_inertia[i];
  }
  return {trans, rot};
}

/// FNV-1a over the bits of every disk's x, y, vx, vy, w, ax, ay, aw.
std::uint64_t state_digest(const dem::System& system) {
  const dem::Particles& p = system.particles();
  std::uint64_t h = 1469598103934665603ULL;
  for (const auto* v : {&p.x, &p.y, &p.vx, &p.vy, &p.w, &p.ax, &p.ay, &p.aw}) {
    for (double value : *v) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &value, sizeof bits);
      for (int b = 0; b < 8; ++b) {
        h ^= (bits >> (8 * b)) & 0xffU;
        h *= 1099511628211ULL;
      }
    }
  }
  return h;
}

void print_state(std::int64_t step, const dem::System& system, std::int64_t contacts) {
  const auto [trans, rot] = disk_kinetic_energy(system);
  fmt::print("state {} {:.10e} {:.10e} {}\n", step, trans, rot, contacts);
}

/// LAMMPS data file, atom_style sphere: id type diameter density x y z, and velocities
/// with angular velocity. The density column is overwritten by `set … density/disc` in
/// in.peer (read_data would make the mass 4/3 π r³ ρ even in 2D).
void write_lammps_data(const std::string& path, const sb::BenchPacking& k) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  shakedown::require(f != nullptr, "cannot write " + path);
  const dem::Particles& p = k.particles;
  const double margin = 4.0 * k.scene.grains.mean_radius;
  std::fprintf(f, "shakedown benchmark packing: %zu disks, walls [0, %.17g] x [0, %.17g]\n\n",
               p.size(), k.width, k.height);
  std::fprintf(f, "%zu atoms\n1 atom types\n\n", p.size());
  std::fprintf(f, "%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n-0.5 0.5 zlo zhi\n\n", -margin,
               k.width + margin, -margin, k.height + margin);
  std::fprintf(f, "Atoms # sphere\n\n");
  for (std::size_t i = 0; i < p.size(); ++i)
    std::fprintf(f, "%zu 1 %.17g %.17g %.17g %.17g 0\n", i + 1, 2.0 * p.radius[i],
                 k.scene.grains.density, p.x[i], p.y[i]);
  std::fprintf(f, "\nVelocities\n\n");
  for (std::size_t i = 0; i < p.size(); ++i)
    std::fprintf(f, "%zu %.17g %.17g 0 0 0 %.17g\n", i + 1, p.vx[i], p.vy[i], p.w[i]);
  std::fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"shakedown side of the LAMMPS step-cost comparison (bench/peer/README.md)"};
  int disks = 4000;
  std::int64_t steps = 0, report_every = 0;
  double speed = sb::BenchSystemSpec{}.speed;
  std::string data_file, law = "linear";
  int threads = 1;
  bool ledger = false;
  std::string kernel = "widest";
  app.add_option("--disks", disks, "number of disks (rounded to whole 400-disk tiles)");
  app.add_option("--steps", steps, "time steps to run and time (0 = none)");
  app.add_option("--report-every", report_every,
                 "print kinetic energy and contacts every this many steps (untimed run)");
  app.add_option("--speed", speed, "std of the random disk velocities [lambda/t_s]");
  app.add_option("--write-data", data_file, "write the packing as a LAMMPS data file");
  app.add_option("--threads", threads, "threads of the step (1 = the comparison)")
      ->check(CLI::Range(1, 64));
  app.add_option("--law", law, "normal law: linear (the comparison) or area (overlap area)")
      ->check(CLI::IsMember({"linear", "area"}));
  app.add_flag("--ledger", ledger, "keep the energy ledger (off in the comparison)");
  app.add_option("--kernel", kernel,
                 "instruction set of the pair kernel: widest (default), avx512, avx2 or baseline "
                 "(SSE2)")
      ->check(CLI::IsMember({"widest", "avx512", "avx2", "baseline"}));
  CLI11_PARSE(app, argc, argv);

  try {
    if (kernel != "widest")
      dem::use_pair_kernel(kernel == "avx512" ? dem::PairKernel::avx512
                           : kernel == "avx2" ? dem::PairKernel::avx2
                                              : dem::PairKernel::baseline);
    sb::BenchSystemSpec spec;
    spec.count = disks;
    spec.normal_law = law == "area" ? dem::NormalLaw::overlap_area : dem::NormalLaw::linear;
    spec.integrator = dem::IntegratorKind::velocity_verlet;
    spec.threads = threads;
    spec.speed = speed;
    spec.energy_ledger = ledger;
    spec.lammps_equivalent = true;
    const sb::BenchPacking packing = sb::make_bench_packing(spec);
    const dem::Scene& s = packing.scene;
    if (!data_file.empty()) {
      write_lammps_data(data_file, packing);
      const sb::BenchFigures fig = sb::measure(packing);
      fmt::print("# {} disks ({}x{} tiles), packing fraction {:.4f}, {:.3f} contacts per disk\n",
                 fig.disks, packing.tiles_x, packing.tiles_y, fig.packing_fraction,
                 fig.contacts_per_disk);
      // gran/hooke/history: Kn = k_n, Kt = k_t (both force/distance, ξ = ∫ v_t dt),
      // gamma_n = gamma_t = ν (LAMMPS multiplies them by m_i m_j / (m_i + m_j)).
      fmt::print(
          "vars -var data {} -var kn {:.17g} -var kt {:.17g} -var gamman {:.17g} "
          "-var gammat {:.17g} -var mu {:.17g} -var rho {:.17g} -var skin {:.17g} "
          "-var dt {:.17g} -var W {:.17g} -var H {:.17g}\n",
          data_file, s.contact.k_n, s.contact.k_t, s.contact.damping_rate, s.contact.damping_rate,
          s.contact.friction, s.grains.density, s.integration.skin * s.grains.mean_radius,
          packing.time_step.dt, packing.width, packing.height);
    }
    if (steps <= 0) return 0;
    dem::System system = sb::make_bench_system(packing);
    const auto n = static_cast<std::int64_t>(system.particles().size());
    if (report_every > 0) {
      print_state(0, system, sb::measure(packing).contacts);
      for (std::int64_t done = 0; done < steps;) {
        const std::int64_t chunk = std::min(report_every, steps - done);
        system.advance(chunk);
        done += chunk;
        print_state(done, system, system.counters().contacts);
      }
    } else {
      const auto start = std::chrono::steady_clock::now();
      system.advance(steps);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      fmt::print("loop {:.6f} {} {}\n", seconds, steps, n);
      print_state(steps, system, system.counters().contacts);
      fmt::print("digest {:016x}\n", state_digest(system));
    }
    fmt::print("# list builds {} (incl. the initial one), wall displacement {:.3e} {:.3e}\n",
               system.counters().list_builds, system.right_wall().displacement,
               system.top_wall().displacement);
    fmt::print("# pair kernel {}\n", dem::pair_kernel_name(dem::pair_kernel()));
    fmt::print("# pairs on the list per disk {:.3f}, contacts per disk {:.3f}\n",
               static_cast<double>(system.pairs().size()) / n,
               static_cast<double>(system.counters().contacts) / n);
  } catch (const shakedown::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
