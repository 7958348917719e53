#!/usr/bin/env bash
# The threaded tests under ThreadSanitizer (preset tsan): the worker threads of
# common/parallel_for — amplitude sweeps, seed ensembles (in the library and through the
# program, whose own TSan report would fail the test's exit status), two writers of one
# output, the convergence study, the fit's parallel evaluation.
#   scripts/tsan.sh          configure, build the four targets, run the tests
#   JOBS=1 scripts/tsan.sh   build with one job (default: all cores)
# It takes about 8 minutes on one core, most of it the build, so it is not part of .ci/run.
#
# Not covered: the OpenMP step (integration.threads > 1). GCC's libgomp is not built with
# TSan, so TSan cannot see its barriers and reports every access across a parallel region
# as a race, with the worker's stack not even recoverable, e.g.
#   build/tsan/test_dem_physics --gtest_filter=PreparedSample.TwoThreadsGiveTheSameTrajectory
# reports System::advance / internal_stress against "[failed to restore the stack]" in a
# libgomp thread. Checking it needs an instrumented OpenMP runtime (LLVM's libomp with
# Archer). Its thread safety is covered by the test that 1 and 2 threads give the same
# trajectory bit for bit (PreparedSample.TwoThreadsGiveTheSameTrajectory).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset tsan >/dev/null
cmake --build --preset tsan -j "${JOBS:-$(nproc)}" \
  --target shakedown test_dem_run test_dem_quasi_static test_calibration_fit
export TSAN_OPTIONS="halt_on_error=1 history_size=7"
build/tsan/test_dem_run \
  --gtest_filter='DemRun.Sweep*:DemRun.InterruptedSweep*:DemCli.SweepWithSeeds*:DemCli.ConcurrentWriter*'
build/tsan/test_dem_quasi_static --gtest_filter='QuasiStatic.ConvergenceFindsTheSmallestConvergedPeriod'
# The fit's groups of runs on threads (exact integrator and CVODE; threads = the cores).
build/tsan/test_calibration_fit \
  --gtest_filter='Parallel.*:Ensemble.*:Identifiability.FlagsParametersTheDataCannotSee'
echo "tsan: no data race in the threaded tests"
