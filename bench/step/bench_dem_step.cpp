/// @file
/// Throughput of one full DEM time step, System::advance(1): prediction, neighbour-list
/// check (and rebuild when due), pair forces with friction and damping, gather, wall
/// contacts, correction, walls, energy ledger — for N = 400, 4000, 40'000 disks of the
/// benchmark packing (bench_system.hpp), both normal laws × both integrators, one thread,
/// and two threads at N = 40'000.
///
/// Counters: `per_particle_step` = wall-clock seconds per disk and step (printed as
/// e.g. "35.2ns"); `contacts_per_disk` = 2 × disk–disk contacts / N at the end;
/// `rebuilds_per_kstep` = neighbour-list rebuilds per 1000 steps during the timing.
/// Complexity is fitted as O(N) per family. BM_ListBuild times one neighbour-list build
/// (System construction) per disk, to price rebuild rates other than the ones met here;
/// BM_Sample what a history sample computes, per disk (its cost in steps is its
/// per_particle over BM_Step's per_particle_step of the same law).
///
/// Sample runs:
///   bench_dem_step                                   # all cases, ≈ 1–2 minutes
///   bench_dem_step --figures                         # the packings: φ, contacts, dt
///   bench_dem_step --benchmark_filter='linear_verlet' --benchmark_repetitions=5
///       --benchmark_report_aggregates_only=true     # best of 5 is the "min" row
/// The first run prepares the two 400-disk tiles (seconds each) into <build>/bench_cache/.

#include <benchmark/benchmark.h>
#include <fmt/core.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <memory>
#include <tuple>
#include <vector>

#include "bench/step/bench_system.hpp"

namespace {

namespace dem = shakedown::dem;
namespace sb = shakedown::bench;

/// Packings are built once per (N, law, integrator, threads, ledger) and reused by every
/// run of a benchmark, so each run starts from the same state.
const sb::BenchPacking& packing_for(const sb::BenchSystemSpec& spec) {
  using Key = std::tuple<int, dem::NormalLaw, dem::IntegratorKind, int, bool>;
  static std::map<Key, std::unique_ptr<sb::BenchPacking>> cache;
  auto& slot =
      cache[{spec.count, spec.normal_law, spec.integrator, spec.threads, spec.energy_ledger}];
  if (!slot) slot = std::make_unique<sb::BenchPacking>(sb::make_bench_packing(spec));
  return *slot;
}

void BM_Step(benchmark::State& state, dem::NormalLaw law, dem::IntegratorKind integrator,
             int threads, bool ledger) {
  sb::BenchSystemSpec spec;
  spec.count = static_cast<int>(state.range(0));
  spec.normal_law = law;
  spec.integrator = integrator;
  spec.threads = threads;
  spec.energy_ledger = ledger;
  const sb::BenchPacking& packing = packing_for(spec);
  dem::System system = sb::make_bench_system(packing);
  const std::int64_t builds_before = system.counters().list_builds;
  for (auto _ : state) system.advance(1);
  const auto n = static_cast<double>(packing.particles.size());
  state.SetComplexityN(static_cast<std::int64_t>(n));
  state.counters["per_particle_step"] = benchmark::Counter(
      n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["contacts_per_disk"] = 2.0 * static_cast<double>(system.counters().contacts) / n;
  state.counters["rebuilds_per_kstep"] =
      1000.0 * static_cast<double>(system.counters().list_builds - builds_before) /
      static_cast<double>(std::max<benchmark::IterationCount>(1, state.iterations()));
}

/// What a /history row computes from the state, without the step: the contacts' stress
/// and elastic energy (System::contact_measures) and the kinetic energy, on the same
/// packings as BM_Step, so that per_particle here over BM_Step's per_particle_step is the
/// sample's cost in steps.
void BM_Sample(benchmark::State& state, dem::NormalLaw law) {
  sb::BenchSystemSpec spec;
  spec.count = static_cast<int>(state.range(0));
  spec.normal_law = law;
  spec.integrator = dem::IntegratorKind::velocity_verlet;
  const sb::BenchPacking& packing = packing_for(spec);
  dem::System system = sb::make_bench_system(packing);
  system.advance(1);  // contacts and springs as a run samples them
  for (auto _ : state) {
    benchmark::DoNotOptimize(system.contact_measures());
    benchmark::DoNotOptimize(system.kinetic_energy());
  }
  const auto n = static_cast<double>(packing.particles.size());
  state.SetComplexityN(static_cast<std::int64_t>(n));
  state.counters["per_particle"] = benchmark::Counter(
      n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

/// One neighbour-list build: System construction from a copy of the particles (the copy
/// is not timed; the per-disk mass setup in the constructor is, and is small).
void BM_ListBuild(benchmark::State& state) {
  sb::BenchSystemSpec spec;
  spec.count = static_cast<int>(state.range(0));
  spec.normal_law = dem::NormalLaw::linear;
  spec.integrator = dem::IntegratorKind::velocity_verlet;
  const sb::BenchPacking& packing = packing_for(spec);
  for (auto _ : state) {
    state.PauseTiming();
    dem::Particles copy = packing.particles;
    state.ResumeTiming();
    dem::System system(packing.scene, std::move(copy), packing.width, packing.height,
                       packing.time_step.dt);
    benchmark::DoNotOptimize(system.pairs().size());
    state.PauseTiming();  // the destructor is not part of a rebuild either
    { dem::System gone = std::move(system); }
    state.ResumeTiming();
  }
  const auto n = static_cast<double>(packing.particles.size());
  state.SetComplexityN(static_cast<std::int64_t>(n));
  state.counters["per_particle"] = benchmark::Counter(
      n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

double min_of(const std::vector<double>& v) {
  return *std::min_element(v.begin(), v.end());
}

void sizes(benchmark::internal::Benchmark* b) {
  b->Arg(400)->Arg(4000)->Arg(40000)->Unit(benchmark::kMicrosecond)->UseRealTime();
  b->ComputeStatistics("min", min_of);
}

void one_thread(benchmark::internal::Benchmark* b) {
  sizes(b);
  b->Complexity(benchmark::oN);
}

void two_threads(benchmark::internal::Benchmark* b) {
  b->Arg(40000)->Unit(benchmark::kMicrosecond)->UseRealTime();
  b->ComputeStatistics("min", min_of);
}

using L = dem::NormalLaw;
using I = dem::IntegratorKind;
BENCHMARK_CAPTURE(BM_Step, area_gear5, L::overlap_area, I::gear5, 1, true)->Apply(one_thread);
BENCHMARK_CAPTURE(BM_Step, area_verlet, L::overlap_area, I::velocity_verlet, 1, true)
    ->Apply(one_thread);
BENCHMARK_CAPTURE(BM_Step, linear_gear5, L::linear, I::gear5, 1, true)->Apply(one_thread);
BENCHMARK_CAPTURE(BM_Step, linear_verlet, L::linear, I::velocity_verlet, 1, true)
    ->Apply(one_thread);
// Without the energy ledger (what the LAMMPS comparison runs): the ledger's share.
BENCHMARK_CAPTURE(BM_Step, linear_verlet_noledger, L::linear, I::velocity_verlet, 1, false)
    ->Apply(one_thread);
BENCHMARK_CAPTURE(BM_Step, area_gear5_threads2, L::overlap_area, I::gear5, 2, true)
    ->Apply(two_threads);
BENCHMARK_CAPTURE(BM_Step, area_verlet_threads2, L::overlap_area, I::velocity_verlet, 2, true)
    ->Apply(two_threads);
BENCHMARK_CAPTURE(BM_Step, linear_gear5_threads2, L::linear, I::gear5, 2, true)->Apply(two_threads);
BENCHMARK_CAPTURE(BM_Step, linear_verlet_threads2, L::linear, I::velocity_verlet, 2, true)
    ->Apply(two_threads);
BENCHMARK_CAPTURE(BM_Sample, area, L::overlap_area)->Apply(one_thread);
BENCHMARK_CAPTURE(BM_Sample, linear, L::linear)->Apply(one_thread);
BENCHMARK(BM_ListBuild)->Apply(one_thread);

/// --figures: what the benchmark systems are.
int print_figures() {
  fmt::print("{:>7} {:>7} {:>6} {:>8} {:>9} {:>9} {:>9} {:>10} {:>9} {:>9}\n", "law", "N", "tiles",
             "phi", "z_disks", "z_all", "overlap", "dt [t_s]", "width", "height");
  for (L law : {L::overlap_area, L::linear})
    for (int n : {400, 4000, 40000}) {
      sb::BenchSystemSpec spec;
      spec.count = n;
      spec.normal_law = law;
      const sb::BenchPacking p = sb::make_bench_packing(spec);
      const sb::BenchFigures f = sb::measure(p);
      fmt::print(
          "{:>7} {:>7} {:>6} {:>8.4f} {:>9.3f} {:>9.3f} {:>9.2e} {:>10.5f} {:>9.2f} {:>9.2f}\n",
          sb::law_name(law), f.disks, fmt::format("{}x{}", p.tiles_x, p.tiles_y),
          f.packing_fraction, f.contacts_per_disk, f.coordination, f.mean_overlap, p.time_step.dt,
          p.width, p.height);
    }
  fmt::print(
      "z_disks = 2 disk-disk contacts / N; z_all adds disk-wall contacts; overlap = mean "
      "(r_i + r_j - s) / lambda\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int a = 1; a < argc; ++a)
    if (std::strcmp(argv[a], "--figures") == 0) return print_figures();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
