#pragma once
/// @file
/// `mpirun -n K shakedown dem sweep …`: a SweepJob whose runs are spread over the ranks,
/// handed out by rank 0 (dem/protocols/sweep_mpi.hpp), round after round. Rank 0 claims the
/// outputs, plans each refinement round from the files and sends it to the others; each rank
/// prepares the samples of the runs it is given. Target `shakedown::pipeline_mpi`, built only with
/// SHAKEDOWN_WITH_MPI (nothing else in the pipeline links MPI).

#include "pipeline/sweep_job.hpp"

namespace shakedown::pipeline {

/// The sweep over the ranks of this MPI job; collective. On rank 0 the outcome of the job
/// (its tables written as SweepJob::run writes them); elsewhere an outcome with nothing
/// written. An error on any rank ends every rank with exit status 2 (MPI_Abort): the runs
/// finished by then stay intact and --resume finishes the sweep.
SweepOutcome run_sweep_mpi(const SweepSettings& settings, const Console& console);

}  // namespace shakedown::pipeline
