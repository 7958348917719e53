#!/bin/bash
# A DEM ensemble sweep as a Slurm job array, without MPI: each array task makes one slice
# of the sweep's runs (`dem sweep --shard i/n`: run k, numbered seed-major — seed 1's
# amplitudes, then seed 2's, … — goes to task k mod n), all into one shared folder; a last
# job, started when every task has ended well, merges the slices into sweep_summary.csv and
# sweep_ensemble.csv (`--merge`). A task that was killed (time limit, preemption) continues
# where its runs' checkpoints are when it is requeued: --resume.
#
# Sample runs:
#   sbatch examples/sweep_array.sbatch                        # 8 tasks
#   SHARDS=4 sbatch --array=0-3 examples/sweep_array.sbatch  # another slice count
#   bash examples/sweep_array.sbatch                          # outside Slurm: the shards one
#                                                             # after the other, then the merge
# The ctest test example_sweep_array runs the last form on a small scene.
#
#SBATCH --job-name=shakedown-sweep
#SBATCH --array=0-7
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --output=sweep_%A_%a.log
set -euo pipefail

SHAKEDOWN=${SHAKEDOWN:-shakedown}
SCENE=${SCENE:-examples/quasistatic_biaxial.toml}
SWEEP_ARGS=${SWEEP_ARGS:---seeds 1-4 --amplitudes 1e-4,0.01,0.1,0.3,0.5,0.7}
OUT=${OUT:-sweep_array}
SHARDS=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:-8}}

# One slice; -j 1: the task has one core (--cpus-per-task).
sweep() { "$SHAKEDOWN" dem sweep "$SCENE" $SWEEP_ARGS -o "$OUT" -j 1 -q "$@"; }

if [[ -n "${SLURM_ARRAY_TASK_ID:-}" ]]; then
  sweep --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --resume
  # The merge, once: submitted by task 0, run after every task of this array ended well.
  if [[ "$SLURM_ARRAY_TASK_ID" == 0 ]]; then
    sbatch --dependency="afterok:${SLURM_ARRAY_JOB_ID}" --job-name=shakedown-merge \
      --ntasks=1 --time=00:10:00 --output="sweep_${SLURM_ARRAY_JOB_ID}_merge.log" \
      --wrap="$SHAKEDOWN dem sweep $SCENE $SWEEP_ARGS -o $OUT --merge -q"
  fi
else
  for ((i = 0; i < SHARDS; ++i)); do sweep --shard "$i/$SHARDS" --resume; done
  sweep --merge
fi
