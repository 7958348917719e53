#!/usr/bin/env bash
# What the DEM's onsets do not depend on: the ratcheting and collapse onsets of the main job's
# scene (examples/quasistatic_biaxial.toml, 400 disks, t0 = 8000) judged
#   length   from the first 100 and from all 300 cycles of the same runs (`dem limits --cycles`),
#   period   at twice the period (t0 = 16000, 100 cycles),
#   size     from 1600 disks (the same scene scaled, t0 = 16000, 100 cycles),
# each an ensemble of SEEDS at AMPLITUDES around the onsets, and
#   ensemble the main job's scene at 300 cycles over every regime (ENSEMBLE_AMPLITUDES),
#            refined (`dem sweep --refine`) until the ratcheting and collapse onsets' 90 %
#            intervals span at most REFINE or REFINE_RUNS runs are made; its runs are kept
#            in KEEP (default: not kept) for the calibration study to fit. Results (the onset tables and the
# sweeps' summaries; the run files are large and are not kept): bench/onsets/results/.
#   bench/onsets/run_study.sh                    every stage
#   STAGES="length" bench/onsets/run_study.sh    some of them
#   bench/onsets/run_study.sh --quick            CI: 40 disks, 9 cycles, every stage (~30 s)
# Environment: SHAKEDOWN (the program), SEEDS (1-3), AMPLITUDES (0.2,0.3,0.4,0.5), JOBS (2),
# STAGES (length period size; ensemble only when named), ENSEMBLE_AMPLITUDES
# (1e-4 … 0.7: 15), REFINE (1.5), REFINE_RUNS (180), KEEP, KEEP_STAGES (a folder in which the
# other stages' sweeps are kept as NAME/, for `dem limits` later; default: not kept).
set -euo pipefail
cd "$(dirname "$0")/../.."
S=${SHAKEDOWN:-build/release/shakedown}
seeds=${SEEDS:-1-3}
amplitudes=${AMPLITUDES:-0.2,0.3,0.4,0.5}
jobs=${JOBS:-2}
stages=${STAGES:-length period size}
scene=examples/quasistatic_biaxial.toml
long=300 short=100 period=8000 count=1600
# The ensemble's first pass: every regime, with the amplitudes between 0.1 and 0.7 as fine as
# the samples' spread of ln(onset) (0.29) needs, so that its refinement adds samples.
ensemble_amplitudes=${ENSEMBLE_AMPLITUDES:-1e-4,1e-3,0.01,0.1,0.141,0.168,0.2,0.245,0.3,0.346,0.4,0.447,0.5,0.592,0.7}
refine=${REFINE:-1.5} refine_runs=${REFINE_RUNS:-180}
results=bench/onsets/results
out=  # a stage's sweep folder when it is kept (ensemble), else under $work
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
stage_dir=${KEEP_STAGES:-$work}
if [[ "${1:-}" == "--quick" ]]; then
  scene=tests/data/sweep_report.toml long=9 short=3 count=80 results=$work/results
  period=$(sed -n 's/^period *= *\([0-9.e+]*\).*/\1/p' "$scene" | head -n 1)
  amplitudes=0.1,0.5 ensemble_amplitudes=0.01,0.1,0.5
  seeds=1-2 refine_runs=8 stages=${STAGES:-length period size ensemble}
fi
mkdir -p "$results"
# sweep NAME CYCLES [--set …]: the ensemble, its tables kept as NAME_*.csv.
sweep() {
  local name=$1 cycles=$2
  shift 2
  /usr/bin/time -f "$name: wall %e s" "$S" dem sweep "$scene" --seeds "$seeds" \
    --amplitudes "$amplitudes" --set loading.cycles="$cycles" "$@" -j "$jobs" -q \
    -o "${out:-$stage_dir/$name}" > "$results/${name}_sweep.log" 2>&1 || {
    tail -n 20 "$results/${name}_sweep.log"; echo "$name: the sweep failed"; exit 1; }
  tail -n 1 "$results/${name}_sweep.log"
  for table in summary ensemble limits; do
    cp "${out:-$stage_dir/$name}/sweep_$table.csv" "$results/${name}_$table.csv"
  done
}
for stage in $stages; do
  case $stage in
    length)
      sweep length "$long"
      "$S" dem limits "$stage_dir/length" --cycles "$short" \
        -o "$results/length_first_${short}_limits.csv" | tee "$results/length_first_${short}.txt"
      "$S" dem limits "$stage_dir/length" | tee "$results/length_all_${long}.txt" ;;
    period)
      sweep period "$short" --set loading.period="$(echo "2 * $period" | bc)" ;;
    size)
      # A larger sample settles more slowly, and its drift is judged per (doubled) period.
      sweep size "$short" --set grains.count="$count" --set loading.period="$(echo "2 * $period" | bc)" \
        --set preparation.max_time=8e6 ;;
    ensemble)
      # --resume: a kept sweep interrupted (or one whose runs are already there) goes on.
      out=${KEEP:-$work/ensemble} amplitudes=$ensemble_amplitudes sweep ensemble "$long" \
        --resume --refine "$refine" --refine-runs "$refine_runs" \
        --refine-onsets ratcheting,incremental_collapse
      kept=${KEEP:-$work/ensemble}
      cp "$kept/sweep_refinement.json" "$results/ensemble_refinement.json"
      cp "$kept/sweep_design.csv" "$results/ensemble_design.csv"
      "$S" dem limits "$kept" | tee "$results/ensemble_limits.txt"
      "$S" dem limits "$kept" --cycles "$short" -o "$results/ensemble_first_${short}_limits.csv" \
        | tee "$results/ensemble_first_${short}.txt" ;;
    *) echo "unknown stage $stage (length, period, size, ensemble)"; exit 2 ;;
  esac
done
