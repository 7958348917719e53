#!/usr/bin/env bash
# Step cost of shakedown against LAMMPS on the same 2D system (bench/peer/README.md).
#
# For each N it writes the shared packing as a LAMMPS data file, runs LAMMPS (in.peer) and
# shakedown_peer_run for the same number of steps, one thread each, and prints
#   N, steps, LAMMPS s, shakedown s, ns per particle-step of each, speed-up (LAMMPS / ours)
# and, as a check that both ran the same physics, the disk-disk contacts, kinetic energy and
# neighbour-list builds each code reports at the end. First, a short run at N = 4000
# compares kinetic energy and contacts every 20 steps.
#
# Sample runs:
#   bench/peer/run_peer.sh                          # build/bench (preset "bench"), 1 run each
#   BUILD_DIR=build/benchwork REPEAT=3 bench/peer/run_peer.sh    # best of 3 per code
#   SIZES="4000" PARTICLE_STEPS=4e8 bench/peer/run_peer.sh
# Environment: BUILD_DIR (default <repo>/build/bench, configured with the preset if absent),
#   SIZES (default "400 4000 40000"), PARTICLE_STEPS (N × steps per run, default 2e8, which
#   is > 5 s for either code on the development machine), REPEAT (default 1; times are the
#   best of REPEAT), LMP (default lmp), CHECK (1 = run the equivalence check, default 1),
#   PIN (the CPU both codes run on, default 0; "none" = wherever the scheduler puts them).
# Why pin: on the development machine (a virtual machine) one virtual CPU was at times 1.5×
# slower than the other (another guest on its host core); unpinned, the two codes of a pair
# could land on different ones.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
build=${BUILD_DIR:-$repo/build/bench}
[[ $build = /* ]] || build=$repo/$build
sizes=${SIZES:-400 4000 40000}
particle_steps=${PARTICLE_STEPS:-2e8}
repeat=${REPEAT:-1}
lmp=${LMP:-lmp}
check=${CHECK:-1}
csv=${CSV:-}
pin=${PIN:-0}
# on_cpu COMMAND…: runs COMMAND on CPU $pin.
on_cpu() {
  if [[ $pin == none ]]; then "$@"; else taskset -c "$pin" "$@"; fi
}

command -v "$lmp" >/dev/null || { echo "run_peer.sh: LAMMPS ('$lmp') not found" >&2; exit 1; }
if [[ ! -f $build/build.ninja && ! -f $build/Makefile ]]; then
  if [[ $build == "$repo/build/bench" ]]; then
    cmake --preset bench -S "$repo" >/dev/null
  else
    cmake -S "$repo" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DSHAKEDOWN_BUILD_BENCHMARKS=ON -DSHAKEDOWN_NATIVE=ON >/dev/null
  fi
fi
if ! out=$(cmake --build "$build" --target shakedown_peer_run 2>&1); then
  echo "$out" >&2
  exit 1
fi
ours=$build/shakedown_peer_run
work=$build/peer_runs
mkdir -p "$work"
export OMP_NUM_THREADS=1  # LAMMPS: one MPI task, one thread; ours runs threads = 1 anyway

# Writes the data file of N disks; prints the -var arguments of in.peer.
lammps_vars() {
  "$ours" --disks "$1" --write-data "$work/peer_$1.data" | sed -n 's/^vars //p'
}

# run_lammps N STEPS EVERY LOG
run_lammps() {
  # shellcheck disable=SC2046
  if ! on_cpu "$lmp" -in "$here/in.peer" -screen none -log "$4" $(lammps_vars "$1") \
    -var steps "$2" -var every "$3" >/dev/null; then
    echo "run_peer.sh: LAMMPS failed, end of $4:" >&2
    tail -5 "$4" >&2
    exit 1
  fi
}

# Thermo rows (step ke_translation ke_rotation contacts) of a LAMMPS log.
lammps_rows() {
  awk '/^Step /{on=1; next} /^Loop time/{on=0}
       on && $1 ~ /^[0-9]+$/ {printf "%d %s %s %d\n", $1, $2, $3, $4}' "$1"
}

if [[ $check == 1 ]]; then
  n=4000 steps=200 every=20
  echo "== Equivalence check: N = $n, $steps steps from the same state (KE = kinetic energy)"
  run_lammps $n $steps $every "$work/check_lammps.log"
  "$ours" --disks $n --steps $steps --report-every $every | sed -n 's/^state //p' \
    >"$work/check_ours.txt"
  printf "%6s %13s %13s %7s %13s %13s %7s %9s %9s\n" step "KE_tr LAMMPS" "KE_tr ours" "diff" \
    "KE_rot LAMMPS" "KE_rot ours" "diff" "contacts" "contacts"
  join <(lammps_rows "$work/check_lammps.log") "$work/check_ours.txt" |
    awk '{d1 = ($2 != 0) ? ($5 - $2) / $2 * 100 : 0; d2 = ($3 != 0) ? ($6 - $3) / $3 * 100 : 0;
          printf "%6d %13.5e %13.5e %6.1f%% %13.5e %13.5e %6.1f%% %9d %9d\n",
                 $1, $2, $5, d1, $3, $6, d2, $4, $7}'
  echo
fi

echo "== Step cost, one thread each, best of $repeat run(s) per code, CPU $pin"
printf "%7s %8s %10s %12s %11s %11s %8s | %15s %21s %11s\n" N steps "LAMMPS s" "shakedown s" \
  "LAMMPS ns" "ours ns" speedup "contacts L/S" "KE L/S" "builds L/S"
for n in $sizes; do
  steps=$(awk -v p="$particle_steps" -v n="$n" 'BEGIN { printf "%d", p / n }')
  best_l="" best_s=""
  for ((r = 1; r <= repeat; ++r)); do
    log=$work/lammps_${n}.log
    run_lammps "$n" "$steps" "$steps" "$log"
    t=$(awk '/^Loop time of/ {print $4}' "$log")
    [[ -z $best_l ]] || t=$(awk -v a="$t" -v b="$best_l" 'BEGIN { print (a < b) ? a : b }')
    best_l=$t
    out=$(on_cpu "$ours" --disks "$n" --steps "$steps")
    echo "$out" >"$work/ours_${n}.txt"
    t=$(echo "$out" | awk '/^loop / {print $2}')
    [[ -z $best_s ]] || t=$(awk -v a="$t" -v b="$best_s" 'BEGIN { print (a < b) ? a : b }')
    best_s=$t
  done
  read -r _ l_ke l_rot l_contacts < <(lammps_rows "$log" | tail -1)
  l_builds=$(awk '/^Neighbor list builds/ {print $5}' "$log")
  read -r _ _ s_ke s_rot s_contacts < <(grep '^state ' "$work/ours_${n}.txt")
  # ours counts the build at construction; LAMMPS's count excludes its setup build.
  s_builds=$(awk '/^# list builds/ {print $4 - 1}' "$work/ours_${n}.txt")
  if [[ -n $csv ]]; then
    [[ -s $csv ]] || echo "build,native,n,steps,lammps_s,ours_s,lammps_ns_per_particle_step,ours_ns_per_particle_step,speedup,lammps_contacts,ours_contacts,lammps_builds,ours_builds" >"$csv"
    native=$(awk -F= '/^SHAKEDOWN_NATIVE:BOOL=/ {print $2}' "$build/CMakeCache.txt")
    awk -v b="$(basename "$build")" -v nat="$native" -v n="$n" -v s="$steps" -v tl="$best_l" \
      -v ts="$best_s" -v lc="$l_contacts" -v sc="$s_contacts" -v lb="$l_builds" -v sb="$s_builds" \
      'BEGIN { printf "%s,%s,%d,%d,%.4f,%.4f,%.2f,%.2f,%.3f,%d,%d,%d,%d\n", b, nat, n, s, tl, ts,
               tl / (n * s) * 1e9, ts / (n * s) * 1e9, tl / ts, lc, sc, lb, sb }' >>"$csv"
  fi
  awk -v n="$n" -v s="$steps" -v tl="$best_l" -v ts="$best_s" -v lc="$l_contacts" \
    -v sc="$s_contacts" -v lk="$l_ke" -v lr="$l_rot" -v sk="$s_ke" -v sr="$s_rot" \
    -v lb="$l_builds" -v sb="$s_builds" 'BEGIN {
      printf "%7d %8d %10.3f %12.3f %11.1f %11.1f %7.2fx | %7d/%-7d %10.3e/%-10.3e %5d/%-5d\n",
             n, s, tl, ts, tl / (n * s) * 1e9, ts / (n * s) * 1e9, tl / ts, lc, sc, lk + lr,
             sk + sr, lb, sb }'
done
echo "ns = nanoseconds per particle-step; speedup = LAMMPS time / shakedown time;"
echo "KE = translational + rotational kinetic energy of the disks at the end; logs in $work"
