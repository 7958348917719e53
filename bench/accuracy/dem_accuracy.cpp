// dem_accuracy: error against run time of the DEM time integration (docs/physics.md §2.7).
//
// Sample runs:
//   cmake -S . -B build/bench -G Ninja -DSHAKEDOWN_BUILD_BENCHMARKS=ON
//   cmake --build build/bench --target dem_accuracy
//   build/bench/dem_accuracy --quick     # 100 disks, 2 cycles, Δσ = 0.1: a few seconds
//   build/bench/dem_accuracy             # the full study: 400 disks, 12 cycles, ~5 min
//   build/bench/dem_accuracy --amplitudes 0.1 --factors 0.2,0.1,0.05 --repeats 3 --csv a.csv
//   build/bench/dem_accuracy --cost-only --cost-factors gear5=0.05,velocity_verlet=0.1
//   cmake --build build/bench --target run_dem_accuracy   # full study, in
//                                                          # build/bench/dem_accuracy_results/
// Files (in the working directory): dem_accuracy.csv (one row per run), dem_accuracy_cycles.csv
// (γ_n, Λ_n, D_n, W_n of every run and cycle), dem_accuracy_cost.csv (paper-scene timing), and the
// cached sample dem_accuracy_packing_n<disks>_seed<seed>.h5 (delete it to prepare afresh).
//
// What it does:
// 1. Prepares ONE sample with the paper's physics (docs/physics.md §2.6; --disks, default 400) and
// caches
//    it as HDF5 (--packing; reused only if the scene stored in it is the one asked for).
// 2. For every amplitude Δσ (--amplitudes; default 0.1, where contacts slide, and 1e-3, where they
//    do not), runs the cyclic test for N_c cycles (--cycles) from that same packing:
//    - the reference: gear5 at a tiny factor (--reference-factor, default 0.005);
//    - the noise floor: the reference again with the disk nearest the box centre shifted by
//      --perturbation λ (default 1e-12) in x before loading;
//    - a check of the reference: velocity Verlet at the reference factor;
//    - the candidates: both integrators at every --factors value up to their stability limit
//      (stable_time_step_factor: gear5 0.12, velocity Verlet 0.286).
// 3. Reports each run's difference from the reference (below), its wall time (the fastest of
//    --repeats runs, which must agree bit for bit: the code is deterministic), the time per step
//    per disk, and the mean kinetic energy (a step too large for an integrator makes the packing
//    hum: the kinetic energy of a quasi-static test rises above the reference's).
// 4. Suggests per integrator the largest factor that passes (below) and times the paper scene
//    (400 disks, --cost-amplitude, default output settings) at it, extrapolated to 1000 cycles.
//
// Error measures, against the reference, cycle n = 1 … N_c:
//   γ: |γ_N − γ_N,ref|, relative to |γ_N,ref|; max_n |γ_n − γ_n,ref| relative to max_n |γ_n,ref|
//      (γ_n wanders through zero at small Δσ, so the cycle-by-cycle ratio is not used).
//   Λ: |Λ_N − Λ_N,ref|, relative to |Λ_N,ref|; and the dissipation error max_n |D_n − D_n,ref| / W̄,
//      D = loop dissipation ∮ q dγ, W̄ = mean over cycles of the reference's loading work. That is
//      the error of Λ with a fixed denominator: at Δσ = 1e-3 the loading work of single cycles
//      nearly vanishes (γ drifts as much as it recovers) and Λ_n jumps, even changes sign.
//   short horizon: the same max-over-cycles measures over cycles 1 … H only (--horizon, default 3).
//
// The physics caveat. A dense frictional packing is chaotic: a difference in the last bit grows,
// by one to two decades per cycle at Δσ = 0.1, until the two runs differ as two samples of the
// same ensemble do. So the difference of any time step from the reference saturates, after enough
// cycles, at the level of this chaotic noise, however small the step. The perturbed reference
// measures that level (the noise floor): it stays at round-off for the first cycles and reaches
// saturation after about 12 cycles at Δσ = 0.1 (400 disks). A time-step error is an O(1e-7)
// perturbation in the first cycle and saturates sooner, after 3–5 cycles. Hence two horizons:
// - over cycles 1 … H (before chaos) the difference is the deterministic time-step error and the
//   floor is at round-off: this is where the integrators and factors are told apart;
// - at N_c the floor is (near) saturated and a factor is acceptable if its difference is of the
//   floor's size (one chaotic sample each, so up to a few times the floor is still noise): there
//   only a systematic bias, e.g. a packing that hums, stands out.
// A factor passes if, at every Δσ, the short-horizon errors of γ and D are ≤ --tolerance (1 %)
// and the N_c errors are ≤ max(tolerance, 3 × floor); the suggestion is the largest factor that
// passes together with every smaller one.
//
// What the study found, with the committed runs and their dates: bench/accuracy/README.md.
//
// Time steps: a factor is validated against the integrator's stability limit, and the step used
// is the largest dt ≤ factor × shortest contact period that divides the load period into whole
// steps (derive_time_step in dem/protocols/sample.cpp); the table gives the factor asked for and
// dt used.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "common/error.hpp"
#include "common/hdf5_io.hpp"
#include "dem/kernel/system.hpp"
#include "dem/protocols/biaxial.hpp"
#include "dem/protocols/sample.hpp"
#include "dem/scene/scene.hpp"

namespace {

namespace dem = shakedown::dem;
using shakedown::Error;
using shakedown::require;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::array<dem::IntegratorKind, 2> kIntegrators{dem::IntegratorKind::gear5,
                                                          dem::IntegratorKind::velocity_verlet};
/// Allowance for the N_c criterion: a chaotic difference is one random sample of the spread.
constexpr double kFloorAllowance = 3.0;

struct Options {
  bool quick = false;
  int disks = 400;
  std::uint64_t seed = 1;
  int cycles = 12;
  int horizon = 3;
  std::vector<double> amplitudes{0.1, 1e-3};
  std::vector<double> factors{0.25, 0.2, 0.15, 0.12, 0.1, 0.08, 0.07, 0.06, 0.05, 0.035, 0.025};
  double reference_factor = 0.005;
  double perturbation = 1e-12;  ///< shift of one disk for the noise floor [λ]
  int repeats = 2;
  double tolerance = 0.01;
  std::string csv = "dem_accuracy.csv";
  std::string cycles_csv = "dem_accuracy_cycles.csv";
  std::string packing;  ///< default: dem_accuracy_packing_n<disks>_seed<seed>.h5
  int cost_cycles = 5;
  int cost_disks = 400;
  double cost_amplitude = 0.01;
  std::vector<std::string> cost_factors;  ///< "integrator=factor"; default: the suggestion
  bool cost_only = false;
};

std::string name_of(dem::IntegratorKind k) {
  return k == dem::IntegratorKind::gear5 ? "gear5" : "velocity_verlet";
}

/// The role of a run in the study.
enum class Role { reference, perturbed, cross_check, candidate };
std::string name_of(Role r) {
  switch (r) {
    case Role::reference:
      return "reference";
    case Role::perturbed:
      return "perturbed";
    case Role::cross_check:
      return "cross_check";
    case Role::candidate:
      return "candidate";
  }
  return "?";
}

/// One cyclic run and what the study keeps of it (per-cycle columns of RunResult::cycles).
struct Run {
  double amplitude = 0.0;
  dem::IntegratorKind integrator = dem::IntegratorKind::gear5;
  Role role = Role::candidate;
  double factor = 0.0;  ///< asked for; step.factor is the one used
  dem::TimeStepInfo step;
  std::int64_t steps_per_cycle = 0;
  double wall_seconds = kNaN;  ///< fastest of the repeats [s]
  int repeats = 0;
  std::vector<double> gamma;         ///< γ_n, permanent deviatoric strain at the end of cycle n
  std::vector<double> lambda;        ///< Λ_n = D_n / W_n
  std::vector<double> dissipation;   ///< D_n = ∮ q dγ [k_n]
  std::vector<double> loading_work;  ///< W_n = ∫ q dγ over the rising half [k_n]
  /// Mean kinetic energy of disks and walls over the history samples [k_n λ²].
  double kinetic_energy_mean = kNaN;
  std::string status;
  bool complete = false;
};

double last_or_nan(const std::vector<double>& v) {
  return v.empty() ? kNaN : v.back();
}

double ratio(double a, double b) {
  return b != 0.0 && std::isfinite(b) ? a / std::abs(b) : kNaN;
}

/// A run's difference from the reference, at N_c and over cycles 1 … N_c, and over 1 … H.
struct Errors {
  double gamma = kNaN, gamma_rel = kNaN, gamma_max = kNaN, gamma_max_rel = kNaN;
  double lambda = kNaN, lambda_rel = kNaN, lambda_max = kNaN;
  double dissipation_max_rel = kNaN;  ///< max_n |D_n − D_n,ref| / mean_n W_n,ref
  double gamma_short_rel = kNaN, dissipation_short_rel = kNaN;  ///< the same over cycles 1 … H
};

/// max_n |a_n − b_n| over n < count.
double max_difference(const std::vector<double>& a, const std::vector<double>& b,
                      std::size_t count) {
  double m = 0.0;
  for (std::size_t k = 0; k < count; ++k) m = std::max(m, std::abs(a[k] - b[k]));
  return m;
}

double max_abs(const std::vector<double>& a, std::size_t count) {
  double m = 0.0;
  for (std::size_t k = 0; k < count; ++k) m = std::max(m, std::abs(a[k]));
  return m;
}

double mean_abs(const std::vector<double>& a, std::size_t count) {
  double s = 0.0;
  for (std::size_t k = 0; k < count; ++k) s += std::abs(a[k]);
  return count > 0 ? s / static_cast<double>(count) : kNaN;
}

Errors compare(const Run& run, const Run& ref, int horizon) {
  Errors e;
  const std::size_t n = ref.gamma.size();
  if (!run.complete || !ref.complete || run.gamma.size() != n || n == 0) return e;
  e.gamma = std::abs(run.gamma.back() - ref.gamma.back());
  e.gamma_rel = ratio(e.gamma, ref.gamma.back());
  e.gamma_max = max_difference(run.gamma, ref.gamma, n);
  e.gamma_max_rel = ratio(e.gamma_max, max_abs(ref.gamma, n));
  e.lambda = std::abs(run.lambda.back() - ref.lambda.back());
  e.lambda_rel = ratio(e.lambda, ref.lambda.back());
  e.lambda_max = max_difference(run.lambda, ref.lambda, n);
  e.dissipation_max_rel =
      ratio(max_difference(run.dissipation, ref.dissipation, n), mean_abs(ref.loading_work, n));
  const std::size_t h = std::min<std::size_t>(n, static_cast<std::size_t>(horizon));
  e.gamma_short_rel = ratio(max_difference(run.gamma, ref.gamma, h), max_abs(ref.gamma, h));
  e.dissipation_short_rel =
      ratio(max_difference(run.dissipation, ref.dissipation, h), mean_abs(ref.loading_work, h));
  return e;
}

std::vector<double> parse_list(const std::string& text, const std::string& option) {
  std::vector<double> values;
  std::size_t pos = 0;
  while (true) {
    const std::size_t comma = text.find(',', pos);
    const std::string item = text.substr(pos, comma == std::string::npos ? comma : comma - pos);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    require(!item.empty() && *end == '\0' && std::isfinite(v) && v > 0.0,
            option + ": '" + item + "' is not a positive number (comma-separated list)");
    values.push_back(v);
    if (comma == std::string::npos) return values;
    pos = comma + 1;
  }
}

dem::IntegratorKind parse_integrator(const std::string& name) {
  for (auto k : kIntegrators)
    if (name_of(k) == name) return k;
  throw Error("unknown integrator '" + name + "'; allowed: gear5, velocity_verlet");
}

/// The paper's physics (every scene default) for `disks` disks, on one thread.
dem::Scene paper_scene(int disks, std::uint64_t seed) {
  dem::Scene s;
  s.source = "dem_accuracy";
  s.grains.count = disks;
  s.grains.seed = seed;
  s.integration.threads = 1;
  dem::validate(s);
  return s;
}

/// Loads the cached packing if exactly `scene` prepared it, else prepares and saves it.
dem::Packing cached_packing(const dem::Scene& scene, const std::string& path) {
  std::fflush(stdout);  // keep the table (stdout) and the log (stderr) in order on a terminal
  const std::string wanted = dem::to_toml(scene);
  if (std::filesystem::exists(path)) {
    try {
      const std::string stored = shakedown::io::H5Reader(path).read_text("/meta", "scene");
      if (stored == wanted) {
        dem::Packing packing = dem::load_packing(path, scene);
        std::fprintf(stderr, "dem_accuracy: loaded the packing %s\n", path.c_str());
        return packing;
      }
      std::fprintf(stderr, "dem_accuracy: %s was prepared by another scene; preparing again\n",
                   path.c_str());
    } catch (const Error& e) {
      std::fprintf(stderr, "dem_accuracy: cannot use %s (%s); preparing again\n", path.c_str(),
                   e.what());
    }
  }
  std::fprintf(stderr, "dem_accuracy: preparing a %d-disk sample (paper physics) …\n",
               scene.grains.count);
  const auto start = std::chrono::steady_clock::now();
  dem::Packing packing = dem::prepare_sample(scene);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  dem::save_packing(path, packing, scene);
  std::fprintf(stderr,
               "dem_accuracy: prepared in %.1f s (%.4g t_s): packing fraction %.4f, coordination "
               "%.3f; saved %s\n",
               seconds, packing.report.time, packing.report.packing_fraction,
               packing.report.coordination_number, path.c_str());
  return packing;
}

/// Row of the disk nearest the centre of the wall box.
std::size_t central_disk(const dem::Packing& packing) {
  const auto& p = packing.particles;
  std::size_t best = 0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double dx = p.x[i] - 0.5 * packing.width, dy = p.y[i] - 0.5 * packing.height;
    if (dx * dx + dy * dy < best_d2) {
      best_d2 = dx * dx + dy * dy;
      best = i;
    }
  }
  return best;
}

/// Runs the cyclic test `repeats` times from `packing` (x of disk `shifted` moved by `shift`
/// first) and keeps the fastest wall time; the repeats must reproduce γ_n bit for bit.
Run run_test(const dem::Scene& base, const dem::Packing& packing, double amplitude,
             dem::IntegratorKind integrator, double factor, Role role, int repeats,
             double shift = 0.0, std::size_t shifted = 0) {
  dem::Scene scene = base;
  scene.loading.amplitude = amplitude;
  scene.integration.integrator = integrator;
  scene.integration.time_step_factor = factor;
  dem::validate(scene);
  Run run;
  run.amplitude = amplitude;
  run.integrator = integrator;
  run.role = role;
  run.factor = factor;
  dem::Packing start = packing;
  start.particles.x[shifted] += shift;
  for (int k = 0; k < repeats; ++k) {
    dem::System system = dem::system_from_packing(scene, start);
    const dem::RunResult r = dem::run_cyclic_test(system, scene);
    const std::vector<double>& gamma = r.cycles.values("gamma");
    if (k == 0) {
      run.step = r.time_step;
      run.steps_per_cycle = r.steps_per_cycle;
      run.gamma = gamma;
      run.lambda = r.cycles.values("Lambda");
      run.dissipation = r.cycles.values("loop_dissipation");
      run.loading_work = r.cycles.values("loading_work");
      run.status = r.status;
      run.complete = r.complete;
      run.wall_seconds = r.wall_seconds;
      const auto& ke = r.history.values("kinetic_energy");
      double sum = 0.0;
      for (double v : ke) sum += v;
      run.kinetic_energy_mean = ke.empty() ? kNaN : sum / static_cast<double>(ke.size());
    } else {
      if (gamma != run.gamma)
        std::fprintf(stderr,
                     "dem_accuracy: WARNING: repeat %d of %s factor %g differs from the first "
                     "run (the DEM should be deterministic)\n",
                     k + 1, name_of(integrator).c_str(), factor);
      run.wall_seconds = std::min(run.wall_seconds, r.wall_seconds);
    }
    run.repeats = k + 1;
    if (!r.complete) break;  // a failed run is not timed again
  }
  return run;
}

double seconds_per_cycle(const Run& r) {
  return r.gamma.empty() ? kNaN : r.wall_seconds / static_cast<double>(r.gamma.size());
}

/// Wall time per disk per step [ns].
double ns_per_disk_step(const Run& r, int disks) {
  return seconds_per_cycle(r) / static_cast<double>(r.steps_per_cycle) / disks * 1e9;
}

void log_run(const Run& r, int index, int total) {
  std::fprintf(stderr,
               "dem_accuracy: [%d/%d] Δσ = %g %-15s %-11s factor %-6g dt = %.5g (%lld steps/cycle) "
               "%.3f s/cycle  γ_N = %.6g  Λ_N = %.6g  <KE> = %.3g  %s\n",
               index, total, r.amplitude, name_of(r.integrator).c_str(), name_of(r.role).c_str(),
               r.factor, r.step.dt, static_cast<long long>(r.steps_per_cycle), seconds_per_cycle(r),
               last_or_nan(r.gamma), last_or_nan(r.lambda), r.kinetic_energy_mean,
               r.status.c_str());
}

std::string num(double v) {
  return std::isfinite(v) ? fmt::format("{:.17g}", v) : std::string(std::isnan(v) ? "nan" : "inf");
}

std::string sci(double v) {
  return std::isfinite(v) ? fmt::format("{:.1e}", v) : std::string("n/a");
}

/// Writes `text` to `path` through `<path>.partial` and a rename.
void write_file(const std::string& path, const std::string& text) {
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial, std::ios::binary);
    require(static_cast<bool>(out), "cannot write " + partial);
    out << text;
    require(static_cast<bool>(out), "error while writing " + partial);
  }
  std::filesystem::rename(partial, path);
}

struct Study {
  std::vector<Run> runs;
  std::vector<Errors> errors;               ///< of runs[k] against its amplitude's reference
  std::map<double, Errors> floor;           ///< the perturbed reference's, per amplitude
  std::map<double, std::size_t> reference;  ///< index of the reference run, per amplitude
};

/// Whether a candidate's errors pass the study's criterion (see the file header).
bool passes(const Errors& e, const Errors& floor, double tolerance) {
  const auto within = [](double error, double bound) { return error <= bound; };  // NaN fails
  return within(e.gamma_short_rel, tolerance) && within(e.dissipation_short_rel, tolerance) &&
         within(e.gamma_max_rel, std::max(tolerance, kFloorAllowance * floor.gamma_max_rel)) &&
         within(e.dissipation_max_rel,
                std::max(tolerance, kFloorAllowance * floor.dissipation_max_rel));
}

std::string summary_csv(const Study& st, const Options& o) {
  std::string text =
      "integrator,factor,dt,wall_seconds,gamma_N,gamma_error,lambda_N,lambda_error,"
      "amplitude,role,cycles,horizon,disks,factor_used,steps_per_cycle,seconds_per_cycle,"
      "ns_per_disk_step,repeats,gamma_rel_error,gamma_max_error,gamma_max_rel_error,"
      "lambda_rel_error,lambda_max_error,dissipation_max_rel_error,gamma_short_rel_error,"
      "dissipation_short_rel_error,gamma_ref_N,lambda_ref_N,noise_gamma_error,"
      "noise_gamma_rel_error,noise_gamma_max_rel_error,noise_lambda_error,noise_lambda_rel_error,"
      "noise_dissipation_max_rel_error,noise_gamma_short_rel_error,"
      "noise_dissipation_short_rel_error,kinetic_energy_mean,passes,status\n";
  for (std::size_t k = 0; k < st.runs.size(); ++k) {
    const Run& r = st.runs[k];
    const Errors& e = st.errors[k];
    const Errors& f = st.floor.at(r.amplitude);
    const Run& ref = st.runs[st.reference.at(r.amplitude)];
    std::string status = r.status;
    std::replace(status.begin(), status.end(), '"', '\'');
    const std::vector<std::string> fields = {
        name_of(r.integrator),
        num(r.factor),
        num(r.step.dt),
        num(r.wall_seconds),
        num(last_or_nan(r.gamma)),
        num(e.gamma),
        num(last_or_nan(r.lambda)),
        num(e.lambda),
        num(r.amplitude),
        name_of(r.role),
        std::to_string(o.cycles),
        std::to_string(o.horizon),
        std::to_string(o.disks),
        num(r.step.factor),
        std::to_string(r.steps_per_cycle),
        num(seconds_per_cycle(r)),
        num(ns_per_disk_step(r, o.disks)),
        std::to_string(r.repeats),
        num(e.gamma_rel),
        num(e.gamma_max),
        num(e.gamma_max_rel),
        num(e.lambda_rel),
        num(e.lambda_max),
        num(e.dissipation_max_rel),
        num(e.gamma_short_rel),
        num(e.dissipation_short_rel),
        num(last_or_nan(ref.gamma)),
        num(last_or_nan(ref.lambda)),
        num(f.gamma),
        num(f.gamma_rel),
        num(f.gamma_max_rel),
        num(f.lambda),
        num(f.lambda_rel),
        num(f.dissipation_max_rel),
        num(f.gamma_short_rel),
        num(f.dissipation_short_rel),
        num(r.kinetic_energy_mean),
        r.role == Role::candidate ? std::to_string(passes(e, f, o.tolerance)) : std::string(),
        "\"" + status + "\""};
    for (std::size_t c = 0; c < fields.size(); ++c)
      text += fields[c] + (c + 1 < fields.size() ? "," : "\n");
  }
  return text;
}

std::string cycles_csv(const Study& st) {
  std::string text =
      "amplitude,integrator,role,factor,dt,cycle,gamma,lambda,loop_dissipation,loading_work,"
      "gamma_ref,lambda_ref,gamma_difference,lambda_difference,dissipation_difference\n";
  for (const Run& r : st.runs) {
    const Run& ref = st.runs[st.reference.at(r.amplitude)];
    for (std::size_t n = 0; n < r.gamma.size(); ++n) {
      const bool has_ref = n < ref.gamma.size();
      const double gr = has_ref ? ref.gamma[n] : kNaN, lr = has_ref ? ref.lambda[n] : kNaN;
      const double dr = has_ref ? ref.dissipation[n] : kNaN;
      text += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", num(r.amplitude),
                          name_of(r.integrator), name_of(r.role), num(r.factor), num(r.step.dt),
                          n + 1, num(r.gamma[n]), num(r.lambda[n]), num(r.dissipation[n]),
                          num(r.loading_work[n]), num(gr), num(lr), num(r.gamma[n] - gr),
                          num(r.lambda[n] - lr), num(r.dissipation[n] - dr));
    }
  }
  return text;
}

void print_table(const Study& st, const Options& o) {
  for (const double amplitude : o.amplitudes) {
    const Run& ref = st.runs[st.reference.at(amplitude)];
    const Errors& f = st.floor.at(amplitude);
    fmt::print(
        "\nΔσ = {:g}, {} disks, N_c = {} cycles, short horizon H = {}. Reference: gear5 factor "
        "{:g} (dt = {:.5g}): γ_N = {:.6e}, Λ_N = {:.6f}, <KE> = {:.3g}\n",
        amplitude, o.disks, o.cycles, o.horizon, ref.factor, ref.step.dt, last_or_nan(ref.gamma),
        last_or_nan(ref.lambda), ref.kinetic_energy_mean);
    fmt::print(
        "Noise floor (one disk shifted by {:g} λ): cycles 1..H: γ {}, D {}; at N_c: |Δγ_N| = {} "
        "(rel {}), max_n γ {}; |ΔΛ_N| = {} (rel {}), max_n D {}\n",
        o.perturbation, sci(f.gamma_short_rel), sci(f.dissipation_short_rel), sci(f.gamma),
        sci(f.gamma_rel), sci(f.gamma_max_rel), sci(f.lambda), sci(f.lambda_rel),
        sci(f.dissipation_max_rel));
    fmt::print(
        "{:<15} {:<11} {:>6} {:>7} {:>6} {:>7} | {:>7} {:>7} | {:>10} {:>7} {:>7} {:>9} "
        "{:>7} {:>7} | {:>7} {}\n",
        "integrator", "role", "factor", "dt", "steps", "s/cyc", "γ 1..H", "D 1..H", "γ_N",
        "|Δγ_N|r", "max_n γ", "Λ_N", "|ΔΛ_N|r", "max_n D", "<KE>", "N_c / floor");
    for (std::size_t k = 0; k < st.runs.size(); ++k) {
      const Run& r = st.runs[k];
      if (r.amplitude != amplitude) continue;
      const Errors& e = st.errors[k];
      std::string verdict;
      if (!r.complete)
        verdict = r.status;
      else if (r.role == Role::candidate || r.role == Role::cross_check)
        verdict =
            fmt::format("γ {:.2g}x D {:.2g}x{}", e.gamma_max_rel / f.gamma_max_rel,
                        e.dissipation_max_rel / f.dissipation_max_rel,
                        r.role == Role::candidate && passes(e, f, o.tolerance) ? "  pass" : "");
      fmt::print(
          "{:<15} {:<11} {:>6g} {:>7.4f} {:>6} {:>7.3f} | {:>7} {:>7} | {:>10.3e} {:>7} "
          "{:>7} {:>9.5f} {:>7} {:>7} | {:>7} {}\n",
          name_of(r.integrator), name_of(r.role), r.factor, r.step.dt, r.steps_per_cycle,
          seconds_per_cycle(r), sci(e.gamma_short_rel), sci(e.dissipation_short_rel),
          last_or_nan(r.gamma), sci(e.gamma_rel), sci(e.gamma_max_rel), last_or_nan(r.lambda),
          sci(e.lambda_rel), sci(e.dissipation_max_rel), sci(r.kinetic_energy_mean), verdict);
    }
  }
  fmt::print(
      "\nColumns: γ 1..H, D 1..H = max over cycles 1..H of |Δγ_n| / max|γ_n,ref| and |ΔD_n| / "
      "mean W_ref (D = ∮ q dγ, W = loading work); |Δγ_N|r, |ΔΛ_N|r = error at N_c relative to the "
      "reference; max_n = the same max-over-cycles measures over 1..N_c; <KE> = mean kinetic "
      "energy [k_n λ²]; N_c / floor = max_n errors over the noise floor's.\n");
}

/// The largest tested factor of `integrator` that passes together with every smaller tested
/// factor, at every amplitude (NaN if none), and its mean wall time per cycle.
struct Suggestion {
  double factor = kNaN;
  double seconds_per_cycle = kNaN;
};

Suggestion suggest(const Study& st, dem::IntegratorKind integrator, double tolerance) {
  std::map<double, std::vector<std::size_t>> by_factor;  // ascending factor
  for (std::size_t k = 0; k < st.runs.size(); ++k)
    if (st.runs[k].role == Role::candidate && st.runs[k].integrator == integrator)
      by_factor[st.runs[k].factor].push_back(k);
  Suggestion best;
  for (const auto& [factor, indices] : by_factor) {
    bool pass = indices.size() == st.reference.size();
    double seconds = 0.0;
    for (std::size_t k : indices) {
      pass = pass && st.runs[k].complete &&
             passes(st.errors[k], st.floor.at(st.runs[k].amplitude), tolerance);
      seconds += seconds_per_cycle(st.runs[k]) / static_cast<double>(indices.size());
    }
    if (!pass) break;
    best.factor = factor;
    best.seconds_per_cycle = seconds;
  }
  return best;
}

Study run_study(const Options& o, const dem::Scene& base, const dem::Packing& packing) {
  Study st;
  const std::size_t shifted = central_disk(packing);
  const double shift = o.perturbation * base.grains.mean_radius;
  struct Plan {
    double amplitude;
    dem::IntegratorKind integrator;
    double factor;
    Role role;
  };
  std::vector<Plan> plan;
  for (double a : o.amplitudes) {
    plan.push_back({a, dem::IntegratorKind::gear5, o.reference_factor, Role::reference});
    plan.push_back({a, dem::IntegratorKind::gear5, o.reference_factor, Role::perturbed});
    plan.push_back(
        {a, dem::IntegratorKind::velocity_verlet, o.reference_factor, Role::cross_check});
    for (auto integrator : kIntegrators)
      for (double f : o.factors)
        if (f <= dem::stable_time_step_factor(integrator))
          plan.push_back({a, integrator, f, Role::candidate});
  }
  int index = 0;
  for (const Plan& p : plan) {
    const bool timed = p.role == Role::candidate;
    st.runs.push_back(run_test(base, packing, p.amplitude, p.integrator, p.factor, p.role,
                               timed ? o.repeats : 1, p.role == Role::perturbed ? shift : 0.0,
                               shifted));
    if (p.role == Role::reference) st.reference[p.amplitude] = st.runs.size() - 1;
    log_run(st.runs.back(), ++index, static_cast<int>(plan.size()));
  }
  for (const Run& r : st.runs) {
    const Run& ref = st.runs[st.reference.at(r.amplitude)];
    require(ref.complete, fmt::format("the reference run at Δσ = {:g} did not complete: {}",
                                      r.amplitude, ref.status));
    st.errors.push_back(compare(r, ref, o.horizon));
    if (r.role == Role::perturbed) st.floor[r.amplitude] = st.errors.back();
  }
  return st;
}

/// Times the paper scene (cost_disks disks, cost_amplitude) for each integrator at its factor;
/// prints a table and returns it as CSV.
using CostPlan = std::vector<std::pair<dem::IntegratorKind, double>>;

/// Adds (integrator, factor) to a cost plan unless it is there already.
void add_cost(CostPlan& plan, dem::IntegratorKind integrator, double factor) {
  if (std::find(plan.begin(), plan.end(), std::pair{integrator, factor}) == plan.end())
    plan.emplace_back(integrator, factor);
}

std::string paper_cost(const Options& o, const CostPlan& factors) {
  const dem::Scene scene0 = paper_scene(o.cost_disks, o.seed);
  const std::string path =
      o.cost_disks == o.disks && !o.packing.empty()
          ? o.packing
          : fmt::format("dem_accuracy_packing_n{}_seed{}.h5", o.cost_disks, o.seed);
  const dem::Packing packing = cached_packing(scene0, path);
  dem::Scene scene = scene0;
  scene.loading.cycles = o.cost_cycles;
  fmt::print(
      "\nPaper scene cost: {} disks, Δσ = {:g}, {} cycles per run, fastest of {} run(s), "
      "1 thread, output defaults (energy ledger on, {} samples/cycle)\n",
      o.cost_disks, o.cost_amplitude, o.cost_cycles, o.repeats, scene.output.samples_per_cycle);
  fmt::print("{:<15} {:>6} {:>7} {:>6} {:>9} {:>12} {:>16}\n", "integrator", "factor", "dt",
             "steps", "s/cycle", "ns/disk/step", "1000 cycles [s]");
  std::string csv =
      "integrator,factor,dt,steps_per_cycle,disks,amplitude,cycles,seconds_per_cycle,"
      "ns_per_disk_step,seconds_per_1000_cycles,status\n";
  for (const auto& [integrator, factor] : factors) {
    const Run r =
        run_test(scene, packing, o.cost_amplitude, integrator, factor, Role::candidate, o.repeats);
    const double spc = seconds_per_cycle(r);
    fmt::print("{:<15} {:>6g} {:>7.4f} {:>6} {:>9.4f} {:>12.1f} {:>16.1f}  {}\n",
               name_of(integrator), factor, r.step.dt, r.steps_per_cycle, spc,
               ns_per_disk_step(r, o.cost_disks), 1000.0 * spc, r.status);
    csv += fmt::format("{},{},{},{},{},{},{},{},{},{},\"{}\"\n", name_of(integrator), num(factor),
                       num(r.step.dt), r.steps_per_cycle, o.cost_disks, num(o.cost_amplitude),
                       o.cost_cycles, num(spc), num(ns_per_disk_step(r, o.cost_disks)),
                       num(1000.0 * spc), r.status);
  }
  return csv;
}

std::string cost_csv_path(const std::string& csv) {
  const std::filesystem::path p(csv);
  return (p.parent_path() / (p.stem().string() + "_cost.csv")).string();
}

int run(int argc, char** argv) {
  Options o;
  CLI::App app{
      "dem_accuracy: error against run time of the DEM integrators (gear5, velocity "
      "Verlet) on one prepared sample; see the header of dem_accuracy.cpp"};
  std::string amplitudes, factors;
  app.add_flag("--quick", o.quick,
               "small and short: 100 disks, 2 cycles, H = 1, Δσ = 0.1, factors 0.1,0.05, "
               "reference 0.01, 1 repeat (explicit options still win)");
  auto* disks = app.add_option("--disks", o.disks, "disks of the sample (default 400)")
                    ->check(CLI::Range(2, 100000));
  app.add_option("--seed", o.seed, "grain seed of the sample (default 1)");
  auto* cycles = app.add_option("--cycles", o.cycles, "N_c, load cycles per run (default 12)")
                     ->check(CLI::Range(1, 100000));
  auto* horizon =
      app.add_option("--horizon", o.horizon, "H, cycles of the short-horizon errors (default 3)")
          ->check(CLI::Range(1, 100000));
  auto* amp =
      app.add_option("--amplitudes", amplitudes, "comma-separated Δσ values (default 0.1,1e-3)");
  auto* fac = app.add_option("--factors", factors,
                             "comma-separated time-step factors; each integrator runs those up "
                             "to its stable limit (default 0.25,0.2,0.15,0.12,0.1,0.08,0.07,0.06,"
                             "0.05,0.035,0.025)");
  auto* ref = app.add_option("--reference-factor", o.reference_factor,
                             "factor of the gear5 reference (default 0.005)")
                  ->check(CLI::PositiveNumber);
  app.add_option("--perturbation", o.perturbation,
                 "shift of one disk for the noise floor, in λ (default 1e-12)")
      ->check(CLI::PositiveNumber);
  auto* repeats =
      app.add_option("--repeats", o.repeats,
                     "timed runs per candidate and cost run, the fastest counts (default 2)")
          ->check(CLI::Range(1, 100));
  app.add_option("--tolerance", o.tolerance,
                 "relative error a factor may have to pass (default 0.01)")
      ->check(CLI::PositiveNumber);
  app.add_option("--csv", o.csv,
                 "summary CSV (default dem_accuracy.csv); the paper-scene timing goes to "
                 "<stem>_cost.csv beside it");
  app.add_option("--cycles-csv", o.cycles_csv,
                 "per-cycle γ, Λ, D, W of every run (default dem_accuracy_cycles.csv)");
  app.add_option("--packing", o.packing,
                 "cached sample (default dem_accuracy_packing_n<disks>_seed<seed>.h5)");
  auto* cost_cycles = app.add_option("--cost-cycles", o.cost_cycles,
                                     "cycles of the paper-scene timing, 0 = skip (default 5)")
                          ->check(CLI::Range(0, 100000));
  auto* cost_disks =
      app.add_option("--cost-disks", o.cost_disks, "disks of the paper-scene timing (default 400)")
          ->check(CLI::Range(2, 100000));
  app.add_option("--cost-amplitude", o.cost_amplitude,
                 "Δσ of the paper-scene timing (default 0.01)")
      ->check(CLI::PositiveNumber);
  app.add_option("--cost-factors", o.cost_factors,
                 "integrator=factor pairs of the paper-scene timing, e.g. gear5=0.05 (default: "
                 "the suggested factor of each integrator and the scene default)")
      ->delimiter(',');
  app.add_flag("--cost-only", o.cost_only,
               "skip the accuracy study, only time the paper scene (needs --cost-factors)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (o.quick) {
    if (!disks->count()) o.disks = 100;
    if (!cycles->count()) o.cycles = 2;
    if (!horizon->count()) o.horizon = 1;
    if (!amp->count()) o.amplitudes = {0.1};
    if (!fac->count()) o.factors = {0.1, 0.05};
    if (!ref->count()) o.reference_factor = 0.01;
    if (!repeats->count()) o.repeats = 1;
    if (!cost_cycles->count()) o.cost_cycles = 1;
    if (!cost_disks->count()) o.cost_disks = 100;
  }
  if (amp->count()) o.amplitudes = parse_list(amplitudes, "--amplitudes");
  if (fac->count()) o.factors = parse_list(factors, "--factors");
  std::sort(o.amplitudes.begin(), o.amplitudes.end(), std::greater<>());
  o.amplitudes.erase(std::unique(o.amplitudes.begin(), o.amplitudes.end()), o.amplitudes.end());
  std::sort(o.factors.begin(), o.factors.end(), std::greater<>());
  o.factors.erase(std::unique(o.factors.begin(), o.factors.end()), o.factors.end());
  CostPlan cost_factors;
  for (const std::string& item : o.cost_factors) {
    const auto eq = item.find('=');
    require(eq != std::string::npos,
            "--cost-factors: '" + item + "' is not integrator=factor, e.g. gear5=0.05");
    add_cost(cost_factors, parse_integrator(item.substr(0, eq)),
             parse_list(item.substr(eq + 1), "--cost-factors").front());
  }
  const bool cost_given = !cost_factors.empty();
  require(!o.cost_only || !cost_factors.empty(), "--cost-only needs --cost-factors");

  if (!o.cost_only) {
    dem::Scene base = paper_scene(o.disks, o.seed);
    if (o.packing.empty())
      o.packing = fmt::format("dem_accuracy_packing_n{}_seed{}.h5", o.disks, o.seed);
    const dem::Packing packing = cached_packing(base, o.packing);
    base.loading.cycles = o.cycles;
    const auto start = std::chrono::steady_clock::now();
    const Study st = run_study(o, base, packing);
    print_table(st, o);
    write_file(o.csv, summary_csv(st, o));
    write_file(o.cycles_csv, cycles_csv(st));
    fmt::print(
        "\nSuggested factor per integrator: the largest tested factor that, with every smaller "
        "one, keeps the cycle 1..{} errors of γ and D ≤ {:g} and the cycle 1..{} errors ≤ "
        "max({:g}, {:g} × noise floor) at every Δσ:\n",
        o.horizon, o.tolerance, o.cycles, o.tolerance, kFloorAllowance);
    for (auto integrator : kIntegrators) {
      const Suggestion s = suggest(st, integrator, o.tolerance);
      if (std::isfinite(s.factor)) {
        fmt::print("  {:<15} factor {:g}: {:.4f} s/cycle at {} disks (mean over Δσ)\n",
                   name_of(integrator), s.factor, s.seconds_per_cycle, o.disks);
        if (!cost_given) add_cost(cost_factors, integrator, s.factor);
      } else {
        fmt::print("  {:<15} no tested factor passes\n", name_of(integrator));
      }
    }
    fmt::print("Study wall time {:.0f} s; wrote {} and {}\n",
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
               o.csv, o.cycles_csv);
  }
  if (!cost_given && !cost_factors.empty()) {
    const dem::Scene defaults;  // the scene defaults, for comparison
    add_cost(cost_factors, defaults.integration.integrator, defaults.integration.time_step_factor);
  }
  if (o.cost_cycles > 0 && !cost_factors.empty()) {
    const std::string path = cost_csv_path(o.csv);
    write_file(path, paper_cost(o, cost_factors));
    fmt::print("wrote {}\n", path);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const shakedown::Error& e) {
    std::fprintf(stderr, "dem_accuracy: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dem_accuracy: internal error: %s\n", e.what());
    return 70;
  }
}
