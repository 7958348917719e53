#pragma once
/// @file
/// A sweep's runs spread over MPI ranks with dynamic load balancing (target
/// `shakedown::dem_mpi`, built only with SHAKEDOWN_WITH_MPI; nothing else in shakedown
/// includes MPI).
///
/// Rank 0 hands out run indices 0, 1, … in order to whichever rank asks for one — a rank asks
/// when it has finished its previous run — and makes runs itself on a second thread meanwhile
/// (only rank 0's main thread calls MPI: MPI_THREAD_FUNNELED). Runs differ in length (a
/// collapse ends early), so a fixed split would leave ranks idle. Which rank makes a run does
/// not change its result: a run depends only on its scene and its sample, and every rank
/// prepares the samples it needs itself (deterministically).
///
/// A rank that dies takes the job down (mpirun's default), but every run file is written
/// atomically, so the runs finished by then stay intact and `--resume` finishes the sweep.

#include <atomic>
#include <cstddef>
#include <functional>
#include <vector>

namespace shakedown::dem::mpi {

/// MPI for the lifetime of the object: MPI_Init_thread (FUNNELED) and MPI_Finalize.
class Session {
 public:
  Session(int* argc = nullptr, char*** argv = nullptr);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  [[nodiscard]] int rank() const noexcept { return rank_; }
  [[nodiscard]] int size() const noexcept { return size_; }

  /// Ends every rank of the job with `status` (MPI_Abort): for an error on one rank, which
  /// the others would otherwise wait for forever.
  [[noreturn]] static void abort(int status);

 private:
  int rank_ = 0;
  int size_ = 1;
};

/// Makes the value rank 0 holds the value of every rank (MPI_Bcast); collective.
int broadcast_from_root(int value);

/// Makes the values rank 0 holds the values of every rank (their count, then the values);
/// collective. The other ranks wait with a short sleep, not spinning.
std::vector<double> broadcast_from_root(std::vector<double> values);

/// The sum of `value` over the ranks, on every rank (MPI_Allreduce); collective.
int count_over_ranks(int value);

/// What one run reports back to rank 0: a row of numbers (empty: the run was not made, e.g.
/// interrupted before it started).
using RunRow = std::vector<double>;

/// Makes `run(k)` for every k in 0 … n−1 exactly once over the ranks of the session, one run
/// at a time per rank, handed out dynamically by rank 0 (file comment); collective. No run
/// starts once `*interrupt` is set on rank 0. On rank 0 returns the n rows (row k from
/// whichever rank made run k); on the other ranks, an empty vector. An exception from `run`
/// on rank 0's worker thread is rethrown on rank 0 after the other ranks have finished their
/// current run; elsewhere it propagates to the caller (who should Session::abort).
std::vector<RunRow> distribute_runs(const Session& session, std::size_t n,
                                    const std::function<RunRow(std::size_t)>& run,
                                    const std::atomic<bool>* interrupt = nullptr);

}  // namespace shakedown::dem::mpi
