#!/usr/bin/env bash
# The loading-period convergence study of the default scene (examples/paper_biaxial.toml)
# at a small and a large amplitude and the demo's two largest (AMPLITUDES="…" runs a subset): `shakedown dem converge` from one packing at periods
# t0, 2 t0, 4 t0, … (15 cycles each) until gamma_K, Lambda and the resilient strain change
# by less than 5 %, then the converged period again at half the time-step factor.
# Results: bench/quasistatic/results/dsigma_<A>/ (converge.csv, converge.svg, log) and
# results/ensemble_t0_8000_15cycles*.csv.
#   bench/quasistatic/run_study.sh            the committed study (~10 min on 2 cores)
#   bench/quasistatic/run_study.sh --quick    100 disks, 4 cycles (CI, ~20 s)
set -euo pipefail
cd "$(dirname "$0")/../.."
S=${SHAKEDOWN:-build/release/shakedown}
if [[ "${1:-}" == "--quick" ]]; then
  out=$(mktemp -d)
  "$S" dem converge examples/quick_biaxial.toml --amplitude 0.1 --cycles 4 --max-doublings 4 \
    -o "$out/quick" -q
  rm -rf "$out"
  exit 0
fi
amplitudes=${AMPLITUDES:-0.01 0.3 0.5 0.7}
for amplitude in $amplitudes; do
  out=bench/quasistatic/results/dsigma_$amplitude
  rm -rf "$out"
  mkdir -p "$out"
  /usr/bin/time -f "wall %e s" "$S" dem converge examples/paper_biaxial.toml \
    --amplitude "$amplitude" --cycles 15 --max-doublings 6 --time-step-factors 0.05 \
    -o "$out/runs" -q 2>&1 | tee "$out/study.log" || true  # exit 1: not converged (a result)
  mv "$out/runs/converge.csv" "$out/runs/converge.svg" "$out/runs/converge.svg.gp" "$out/"
  rm -rf "$out/runs"  # the run files are large; the table holds the figures
done
# The spread between samples at the quasi-static period, to judge the changes above against:
# seeds 1-4 of examples/quasistatic_biaxial.toml, 15 cycles, the same amplitudes.
if [[ -z "${AMPLITUDES:-}" ]]; then
  out=$(mktemp -d)
  "$S" dem sweep examples/quasistatic_biaxial.toml --amplitudes 0.01,0.3,0.5,0.7 --seeds 1-4 \
    --set loading.cycles=15 -o "$out/ensemble" -q 2>&1 | tee bench/quasistatic/results/ensemble.log
  cp "$out/ensemble/sweep_ensemble.csv" bench/quasistatic/results/ensemble_t0_8000_15cycles.csv
  cp "$out/ensemble/sweep_summary.csv" bench/quasistatic/results/ensemble_t0_8000_15cycles_runs.csv
  rm -rf "$out"
fi
