#pragma once
/// @file
/// Several load amplitudes Δσ from one prepared sample, run in parallel (one run per
/// core), as in the paper's sweeps.

#include <string>
#include <vector>

#include "common/table.hpp"
#include "dem/biaxial.hpp"

namespace shakedown::dem {

/// One amplitude of a sweep.
struct SweepRun {
  double amplitude = 0.0;
  std::string output;  ///< HDF5 file written
  RunResult result;
};

/// Runs `scene` at each amplitude from `packing`, `jobs` runs at a time (each run with
/// one thread), writing `<folder>/dem_amp_<Δσ>.h5` (and CSV if `csv`). `progress` is
/// called from worker threads (it must be thread-safe) with the amplitude's index.
std::vector<SweepRun> run_sweep(
    const Scene& scene, const Packing& packing, const std::vector<double>& amplitudes,
    const std::string& folder, int jobs, bool csv,
    const std::function<void(std::size_t, const CycleProgress&)>& progress = {},
    const std::atomic<bool>* interrupt = nullptr);

/// One row per amplitude: final γ, mean ratcheting rate over the last quarter of the
/// cycles, final Λ, max n_s, status flags.
Table sweep_summary(const std::vector<SweepRun>& runs);

}  // namespace shakedown::dem
