#!/usr/bin/env bash
# Do the DEM and the calibrated model agree? The calibration study: the main job's scene
# (examples/quasistatic_biaxial.toml: 400 disks, t0 = 8000 t_s, P0 = 6e-4) judged on 300
# cycles, with an ensemble refined where the onsets are, the model fitted on amplitudes on
# both sides of every onset and validated on the others and at a confining pressure not
# fitted.
#   stage dem       the refined ensemble (bench/onsets/run_study.sh's ensemble stage)
#   stage pressure  3 samples prepared and run at P0 × PRESSURE_FACTOR (not fitted)
#   stage fit       the fit file (fit and validation runs from both sweeps) and `shakedown fit`
# Results (the fit file, the report, the sweeps' tables): bench/calibration/results/.
#   bench/calibration/run_study.sh            every stage (about 75 minutes on 2 idle cores)
#   STAGES=fit bench/calibration/run_study.sh the fit again on the kept runs
#   bench/calibration/run_study.sh --quick    CI: 40-disk samples, a few cycles (~1 min)
# Environment: SHAKEDOWN (the program), RUNS (where the DEM runs are kept: bench/calibration/
# runs, not committed), JOBS (2), STAGES (dem pressure fit), PRESSURE_FACTOR (2),
# FIT_AMPLITUDES, PRESSURE_AMPLITUDES (0.1,0.3,0.5,0.7).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
S=${SHAKEDOWN:-$root/build/release/shakedown}
S=$(realpath "$S")
jobs=${JOBS:-2}
stages=${STAGES:-dem pressure fit}
runs=${RUNS:-$root/bench/calibration/runs}
results=$root/bench/calibration/results
scene=examples/quasistatic_biaxial.toml
settings=examples/demo.toml
cycles=300 seeds=1-3 factor=${PRESSURE_FACTOR:-2}
pressure_amplitudes=${PRESSURE_AMPLITUDES:-0.1,0.3,0.5,0.7}
# Two amplitudes on each side of every onset of the refined 300-cycle ensemble
# (bench/onsets/README.md: plastic shakedown (1e-4, 1e-3], ratcheting 0.26 (0.15 … 0.48),
# collapse between 0.447 and 0.592): 1e-4 and 1e-3 at the first, 0.01 and 0.1 below
# ratcheting, 0.447 and 0.5 below collapse, 0.592 and 0.7 beyond it; the amplitudes around
# the ratcheting onset (0.141 … 0.4) validate.
fit_amplitudes=${FIT_AMPLITUDES:-1e-4,1e-3,0.01,0.1,0.447,0.5,0.592,0.7}
quick=()
if [[ "${1:-}" == "--quick" ]]; then
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
  runs=$work/runs results=$work/results scene=tests/data/sweep_report.toml cycles=9
  pressure_amplitudes=0.1,0.5 fit_amplitudes=0.01,0.5 seeds=1-2 quick=(--quick)
fi
mkdir -p "$runs" "$results"
p0=$(sed -n 's/^p0 *= *\([0-9.e+-]*\).*/\1/p' "$scene" | head -n 1)
p0=${p0:-6e-4}  # loading.p0 unset: its default (docs/reference.md)
for stage in $stages; do
  case $stage in
    dem)
      if [[ ${#quick[@]} -gt 0 ]]; then
        STAGES=ensemble KEEP="$runs/ensemble" SHAKEDOWN="$S" bench/onsets/run_study.sh --quick
      else
        STAGES=ensemble KEEP="$runs/ensemble" SHAKEDOWN="$S" JOBS="$jobs" bench/onsets/run_study.sh
        # The main job compares its onsets with these (examples/demo.toml reference_limits).
        cp bench/onsets/results/ensemble_limits.csv examples/study_limits.csv
      fi ;;
    pressure)
      /usr/bin/time -f "pressure: wall %e s" "$S" dem sweep "$scene" --seeds "$seeds" \
        --amplitudes "$pressure_amplitudes" --set loading.cycles="$cycles" \
        --set loading.p0="$(python3 -c "print($p0 * $factor)")" -j "$jobs" -q \
        -o "$runs/pressure" > "$results/pressure_sweep.log" 2>&1 || {
        tail -n 20 "$results/pressure_sweep.log"; echo "pressure: the sweep failed"; exit 1; }
      tail -n 1 "$results/pressure_sweep.log"
      for table in summary ensemble limits; do
        cp "$runs/pressure/sweep_$table.csv" "$results/pressure_$table.csv"
      done
      "$S" dem limits "$runs/pressure" | tee "$results/pressure_limits.txt" ;;
    fit)
      # The fit file: the main job's fit part (examples/demo.toml without [demo] and
      # [quick]) with the study's runs, named relative to it.
      python3 - "$settings" "$runs" "$results/fit.toml" "$fit_amplitudes" <<'PY'
import csv, os, re, sys
settings, runs, out, fitted = sys.argv[1:]
fitted = [float(a) for a in fitted.split(",")]
keep, text = True, []
for line in open(settings):
    if line.startswith("["):
        keep = not re.match(r"\[(demo|quick)[.\]]", line)
    if keep and not line.startswith("#"):  # the settings' own comments describe the main job
        text.append(line)
def design(sweep):
    """The sweep's runs as its design names them (not whatever else lies in the folder),
    each (amplitude, path), sorted; a run not finished there is an error."""
    rows = []
    with open(f"{runs}/{sweep}/sweep_design.csv") as f:
        for row in csv.DictReader(f):
            path = f"{runs}/{sweep}/{row['file [-]']}"
            if not os.path.exists(path):
                sys.exit(f"{path}: the sweep's design names it, but it is not there (finished)")
            rows.append((float(row["amplitude [1]"]), path))
    return sorted(rows)
near = lambda a, b: abs(a - b) <= 1e-9 * b
ensemble = design("ensemble")
for a in fitted:
    if not any(near(x, a) for x, _ in ensemble):
        sys.exit(f"FIT_AMPLITUDES: {a:g} is no amplitude of the ensemble's design")
fit = [p for x, p in ensemble if any(near(x, a) for a in fitted)]
validation = [p for x, p in ensemble if not any(near(x, a) for a in fitted)]
rel = lambda ps: ", ".join(f'"{os.path.relpath(p, os.path.dirname(out))}"' for p in ps)
def write(out, fit, validation, why):
    body = "".join(text).replace(
        "[fit]\n", f"[fit]\nruns = [{rel(fit)}]\nvalidation = [{rel(validation)}]\n", 1)
    open(out, "w").write(f"# written by bench/calibration/run_study.sh from {settings}: {why}\n"
                         + body)
    print(f"{out}: {len(fit)} fitting runs, {len(validation)} validation runs")
write(out, fit, validation, "the fit at P0")
# At P0 x factor nothing is fitted: the fit starts from the P0 fit and stops at its start
# point (one evaluation), so its "fitting" runs, the lowest amplitude's, are compared only.
if not os.path.exists(f"{runs}/pressure/sweep_design.csv"):
    print("no runs at the other pressure (stage pressure): no prediction")
    sys.exit(0)
pressure = design("pressure")
lowest = [p for x, p in pressure if near(x, pressure[0][0])]
write(out.replace("fit.toml", "predict.toml"), lowest, [p for _, p in pressure if p not in lowest],
      "the prediction at another P0")
PY
      # The budget in evaluations only: a time limit would make the fit depend on the machine's
      # speed and load.
      budget=(--set optimizer.max_seconds=86400)
      [[ ${#quick[@]} -gt 0 ]] && budget=(--set optimizer.max_evaluations=200 --limit-samples 2)
      # The stress form (the main job's), and the stress-ratio form, whose surfaces scale
      # with p and so predict another confining pressure (bounds: the stress form's / P0).
      /usr/bin/time -f "fit stress: wall %e s" "$S" fit "$results/fit.toml" "${budget[@]}" \
        -o "$runs/fit_stress" > "$results/fit_stress.log" 2>&1 || {
        tail -n 20 "$results/fit_stress.log"; echo "fit: the stress form failed"; exit 1; }
      ratio=(--set fit.form=stress_ratio --set "parameters.radius_min.bounds=[1.7e-6, 0.017]"
             --set "parameters.radius_max.bounds=[0.05, 0.99]"
             --set "parameters.modulus_max.bounds=[8.3, 1667]"
             --set "parameters.modulus_min.bounds=[0.017, 6.7]")
      /usr/bin/time -f "fit stress_ratio: wall %e s" "$S" fit "$results/fit.toml" "${ratio[@]}" \
        "${budget[@]}" -o "$runs/fit_ratio" > "$results/fit_ratio.log" 2>&1 || {
        tail -n 20 "$results/fit_ratio.log"; echo "fit: the stress-ratio form failed"; exit 1; }
      # Each fitted model at P0 x factor: the prediction (one evaluation from its fit; its
      # parameter spread is not computed: a Jacobian on the lowest amplitude's runs alone
      # says nothing of it).
      for form in stress ratio; do
        [[ -f "$runs/pressure/sweep_design.csv" ]] || break
        form_set=()
        [[ $form == ratio ]] && form_set=("${ratio[@]}")
        /usr/bin/time -f "predict $form: wall %e s" "$S" fit "$results/predict.toml" \
          "${form_set[@]}" --start-from "$runs/fit_$form" \
          --set optimizer.max_evaluations=1 --limit-samples 0 -o "$runs/predict_$form" \
          > "$results/predict_$form.log" 2>&1 || {
          tail -n 20 "$results/predict_$form.log"; echo "predict: the $form form failed"; exit 1; }
      done
      for report in fit_stress fit_ratio predict_stress predict_ratio; do
        rm -rf "${results:?}/$report"
        [[ -d "$runs/$report" ]] || continue
        mkdir -p "$results/$report"
        # The answer, every number and the fitted model; the HTML (4 MB, its plots inlined) and
        # the per-amplitude plots stay with the runs.
        cp "$runs/$report"/{report.md,report.json,regime_map.svg,model.toml} "$results/$report/"
        tail -n 2 "$results/$report.log"
      done ;;
    *) echo "unknown stage $stage (dem, pressure, fit)"; exit 2 ;;
  esac
done
