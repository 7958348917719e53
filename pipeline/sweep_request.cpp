#include "pipeline/sweep_request.hpp"

#include <algorithm>
#include <thread>
#include <utility>
#include <vector>

#include "common/error.hpp"
#include "pipeline/option_values.hpp"

namespace shakedown::pipeline {

SweepSettings sweep_settings(dem::Scene scene, const SweepRequest& r) {
  SweepSettings s;
  s.scene = std::move(scene);
  s.amplitudes = parse_amplitudes(r.amplitudes);
  s.ensemble = !r.seeds.empty();
  s.seeds = s.ensemble ? parse_seeds(r.seeds) : std::vector<std::uint64_t>{s.scene.grains.seed};
  require(!s.ensemble || s.scene.preparation.from_file.empty(),
          s.scene.source +
              ": --seeds prepares one sample per seed, but preparation.from_file = \"" +
              s.scene.preparation.from_file + "\" loads one; remove one of the two");
  s.folder = r.folder.empty() ? "sweep" : r.folder;
  s.jobs =
      r.jobs > 0 ? r.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  s.csv = r.csv;
  s.resume = r.resume;
  const bool refining = r.refine > 0.0;
  require(refining || (r.refine_runs == 0 && r.refine_core_hours == 0.0 && r.refine_rounds < 0 &&
                       r.refine_samples < 0 && r.refine_onsets.empty()),
          "dem sweep: the --refine-… options need --refine RATIO (e.g. --refine 1.5)");
  if (refining) {
    calibration::RefineOptions o;
    o.ratio = r.refine;
    o.max_runs = r.refine_runs;
    o.max_core_seconds = r.refine_core_hours * 3600.0;
    if (r.refine_rounds >= 0) o.max_rounds = r.refine_rounds;
    if (r.refine_samples >= 0) o.samples_per_round = r.refine_samples;
    if (!r.refine_onsets.empty()) o.onsets = parse_onsets(r.refine_onsets);
    s.refine = o;
  }
  s.after_cycle = r.after_cycle;
  return s;
}

SweepOutcome run_sweep_request(dem::Scene scene, const SweepRequest& request,
                               const Console& console, const MpiSweep& mpi) {
  SweepSettings settings = sweep_settings(std::move(scene), request);
  require(!(request.merge && !request.shard.empty()),
          "dem sweep: --merge reads the shards' runs and --shard makes them; give one of the two");
  if (request.merge) {
    require(!request.resume, "dem sweep: --merge runs nothing, so --resume does not apply to it");
    require(!started_by_mpi_launcher(),
            "dem sweep --merge reads files and runs nothing: start it once, without mpirun");
    SweepJob job(std::move(settings), console, {}, SweepRole::merge);
    return job.merge();
  }
  const dem::Shard shard = request.shard.empty() ? dem::Shard{} : dem::parse_shard(request.shard);
  if (started_by_mpi_launcher()) {
    require(request.shard.empty(),
            "dem sweep: --shard is for job arrays without MPI; under mpirun the ranks share the "
            "runs by themselves, so leave --shard out");
    if (!mpi)
      throw Error(
          "dem sweep was started by an MPI launcher with several ranks, but this shakedown was "
          "built without MPI (SHAKEDOWN_WITH_MPI=OFF): each rank would make the whole sweep. "
          "Rebuild with libopenmpi-dev installed, or run the slices with --shard i/n");
    return mpi(settings, console);
  }
  SweepJob job(std::move(settings), console, shard);
  return job.run();
}

}  // namespace shakedown::pipeline
