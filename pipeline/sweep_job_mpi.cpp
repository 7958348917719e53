#include "pipeline/sweep_job_mpi.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>

#include <fmt/format.h>

#include "common/error.hpp"
#include "dem/protocols/sweep_mpi.hpp"

namespace shakedown::pipeline {

namespace {

namespace cal = shakedown::calibration;

/// A seed as two doubles (its high and low 32 bits): a double holds 53 bits, a seed 63.
void put_seed(std::vector<double>& message, std::uint64_t seed) {
  message.push_back(static_cast<double>(seed >> 32));
  message.push_back(static_cast<double>(seed & 0xffffffffu));
}
std::uint64_t get_seed(const std::vector<double>& message, std::size_t& at) {
  const auto high = static_cast<std::uint64_t>(message.at(at));
  const auto low = static_cast<std::uint64_t>(message.at(at + 1));
  at += 2;
  return (high << 32) | low;
}

/// The next round as rank 0 sends it: [new samples, their seeds…, runs, (seed, Δσ)…]; an
/// empty message: no next round.
std::vector<double> encode_round(const SweepJob& job, std::size_t begin) {
  std::vector<double> message;
  const std::vector<std::uint64_t>& seeds = job.seeds();
  const std::vector<DesignRun>& design = job.design();
  std::vector<std::uint64_t> new_seeds;
  for (std::uint64_t seed : seeds)
    if (std::none_of(design.begin(), design.begin() + static_cast<std::ptrdiff_t>(begin),
                     [&](const DesignRun& r) { return r.seed == seed; }))
      new_seeds.push_back(seed);
  message.push_back(static_cast<double>(new_seeds.size()));
  for (std::uint64_t seed : new_seeds) put_seed(message, seed);
  message.push_back(static_cast<double>(design.size() - begin));
  for (std::size_t k = begin; k < design.size(); ++k) {
    put_seed(message, design[k].seed);
    message.push_back(design[k].amplitude);
  }
  return message;
}

void decode_round(SweepJob& job, const std::vector<double>& message) {
  std::size_t at = 0;
  std::vector<std::uint64_t> new_seeds(static_cast<std::size_t>(message.at(at++)));
  for (std::uint64_t& seed : new_seeds) seed = get_seed(message, at);
  std::vector<cal::PlannedRun> runs(static_cast<std::size_t>(message.at(at++)));
  for (cal::PlannedRun& r : runs) {
    r.seed = get_seed(message, at);
    r.amplitude = message.at(at++);
  }
  job.add_round(runs, new_seeds);
}

SweepOutcome sweep_on_rank(const SweepSettings& settings, const Console& console,
                           const dem::mpi::Session& session) {
  const bool root = session.rank() == 0;
  // Rank 0 claims and holds the folder's lock for the whole job; the others start once it
  // has it.
  // Rank 0 checks the settings and claims; the others start once it has (one message for
  // bad settings, not one per rank).
  std::unique_ptr<SweepJob> job;
  int claimed = 1;
  if (root) try {
      job = std::make_unique<SweepJob>(settings, console, dem::Shard{}, SweepRole::make);
    } catch (const Error& e) {
      std::fprintf(stderr, "shakedown: error: %s\n", e.what());
      claimed = 0;
    }
  SweepOutcome out;
  if (!dem::mpi::broadcast_from_root(claimed)) {
    out.refused = true;  // rank 0 said why
    return out;
  }
  if (!root)
    job = std::make_unique<SweepJob>(settings, console, dem::Shard{}, SweepRole::mpi_worker);
  if (root)
    console.tell(fmt::format(
        "sweeping {} amplitudes on {} sample(s) over {} MPI ranks (one run per rank at a time, "
        "handed out by rank 0){}",
        settings.amplitudes.size(), settings.seeds.size(), session.size(),
        settings.refine ? fmt::format(", then refining to a factor {:g}", settings.refine->ratio)
                        : std::string()));
  std::mutex hdf5_mutex;  // one run at a time here; HDF5 is not thread-safe
  for (int round = 0;; ++round) {
    const std::size_t begin = job->round_begin(round), end = job->design().size();
    if (root && round > 0) job->claim_runs(begin, end);
    const auto rows = dem::mpi::distribute_runs(
        session, end - begin,
        [&](std::size_t i) -> dem::mpi::RunRow {
          return dem::sweep_summary_row(job->make_run(begin + i, hdf5_mutex));
        },
        console.interrupt);
    // Every rank learns whether any was interrupted (Ctrl-C reaches all of them, but a run
    // may have stopped on one only) or made a run that stopped early.
    out.interrupted = dem::mpi::count_over_ranks(console.interrupted() ? 1 : 0) > 0;
    out.stopped_early = dem::mpi::count_over_ranks(job->stopped_early() ? 1 : 0) > 0;
    std::vector<double> next;  // rank 0's plan of the next round (empty: none)
    if (root) {
      for (std::size_t i = 0; i < rows.size(); ++i)
        if (rows[i].empty()) {
          console.tell(fmt::format("{}: not started (interrupted)", job->run_path(begin + i)));
          out.interrupted = true;
        }
      if (!out.interrupted && settings.refine) {
        const std::vector<std::size_t> left = job->unfinished(begin, end);
        if (!left.empty()) {
          console.tell(fmt::format(
              "the refinement stops: {} run(s) of round {} did not finish under their names "
              "({} first; see its status)",
              left.size(), round, job->run_path(left.front())));
          out.stopped_early = true;
        } else if (job->plan_next_round()) {
          next = encode_round(*job, end);
        }
      }
    }
    next = dem::mpi::broadcast_from_root(std::move(next));
    if (next.empty()) break;
    if (!root) decode_round(*job, next);
  }
  if (!root) return out;
  out.rounds = job->rounds();
  out.stop = job->last_plan();
  out.stopped_early = out.stopped_early || job->stopped_early();
  job->write_tables(out.interrupted);
  out.written = true;
  return out;
}

}  // namespace

SweepOutcome run_sweep_mpi(const SweepSettings& settings, const Console& console) {
  dem::mpi::Session session;
  try {
    return sweep_on_rank(settings, console, session);
  } catch (const std::exception& e) {
    // One rank's error: the others would wait for it forever. The run files written so far
    // are complete (atomic); --resume continues.
    std::fprintf(stderr, "shakedown: error on MPI rank %d of %d: %s\n", session.rank(),
                 session.size(), e.what());
    dem::mpi::Session::abort(2);
  }
}

}  // namespace shakedown::pipeline
