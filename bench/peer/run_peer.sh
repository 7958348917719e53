#!/usr/bin/env bash
# Step cost of shakedown against its peers, LAMMPS and LIGGGHTS, on the same 2D system
# (bench/peer/README.md).
#
# For each N it writes the shared packing as a LAMMPS data file, runs LAMMPS (in.peer),
# shakedown_peer_run and LIGGGHTS (in.liggghts, same data file) for the same number of steps,
# one thread each, and prints
#   N, steps, LAMMPS s, shakedown s, ns per particle-step of each, speed-up (LAMMPS / ours)
# and, as a check that both ran the same physics, the disk-disk contacts, kinetic energy and
# neighbour-list builds each code reports at the end; then the same group for LIGGGHTS
# (LIGGGHTS s and ns, speed-up LIGGGHTS / ours, contacts, kinetic energy, builds). First, a
# short run at N = 4000 compares kinetic energy and contacts every 20 steps with each peer.
#
# Sample runs:
#   bench/peer/run_peer.sh                          # build/bench (preset "bench"), 1 run each
#   BUILD_DIR=build/benchwork REPEAT=3 bench/peer/run_peer.sh    # best of 3 per code
#   SIZES="4000" PARTICLE_STEPS=4e8 bench/peer/run_peer.sh
#   PEERS=lammps bench/peer/run_peer.sh             # LAMMPS only, the table as before LIGGGHTS
# Environment: BUILD_DIR (default <repo>/build/bench, configured with the preset if absent),
#   SIZES (default "400 4000 40000"), PARTICLE_STEPS (N × steps per run, default 2e8, which
#   is > 5 s for either code on the development machine), REPEAT (default 1; times are the
#   best of REPEAT; within a repeat the codes run one after the other), LMP (default lmp),
#   LIGGGHTS (default liggghts), PEERS (default "lammps liggghts"; a LAMMPS that is not found
#   is an error, a LIGGGHTS that is not found is skipped with a note), CHECK (1 = run the
#   equivalence check, default 1), PIN (the CPU every code runs on, default 0; "none" =
#   wherever the scheduler puts them), CSV (append one row per N to this file).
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
liggghts=${LIGGGHTS:-liggghts}
peers=${PEERS:-lammps liggghts}
check=${CHECK:-1}
csv=${CSV:-}
pin=${PIN:-0}
# on_cpu COMMAND…: runs COMMAND on CPU $pin.
on_cpu() {
  if [[ $pin == none ]]; then "$@"; else taskset -c "$pin" "$@"; fi
}

with_lammps=0 with_liggghts=0
for peer in $peers; do
  case $peer in
    lammps)
      command -v "$lmp" >/dev/null || { echo "run_peer.sh: LAMMPS ('$lmp') not found" >&2; exit 1; }
      with_lammps=1 ;;
    liggghts)
      if command -v "$liggghts" >/dev/null; then
        with_liggghts=1
      else
        echo "run_peer.sh: LIGGGHTS ('$liggghts') not found, skipped" \
          "(scripts/install-deps.sh --peers installs it)" >&2
      fi ;;
    *) echo "run_peer.sh: unknown peer '$peer' in PEERS (known: lammps liggghts)" >&2; exit 1 ;;
  esac
done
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
export OMP_NUM_THREADS=1  # the peers: one MPI task, one thread; ours runs threads = 1 anyway

# Writes the data file of N disks; prints the -var arguments of in.peer and in.liggghts.
peer_vars() {
  "$ours" --disks "$1" --write-data "$work/peer_$1.data" | sed -n 's/^vars //p'
}

# run_peer NAME PROGRAM DECK N STEPS EVERY LOG: one run of a peer (LAMMPS or LIGGGHTS).
run_peer() {
  # shellcheck disable=SC2046
  if ! on_cpu "$2" -in "$here/$3" -screen none -log "$7" $(peer_vars "$4") \
    -var steps "$5" -var every "$6" >/dev/null; then
    echo "run_peer.sh: $1 failed, end of $7:" >&2
    tail -5 "$7" >&2
    exit 1
  fi
}
run_lammps() { run_peer LAMMPS "$lmp" in.peer "$@"; }
run_liggghts() { run_peer LIGGGHTS "$liggghts" in.liggghts "$@"; }

# Thermo rows (step ke_translation ke_rotation contacts) of a LAMMPS or LIGGGHTS log (LIGGGHTS
# indents its header).
thermo_rows() {
  awk '/^ *Step /{on=1; next} /^Loop time/{on=0}
       on && $1 ~ /^[0-9]+$/ {printf "%d %s %s %d\n", $1, $2, $3, $4}' "$1"
}

# check_table NAME LOG: the peer's thermo rows beside ours (check_ours.txt), step by step.
check_table() {
  local w=$((${#1} + 7 > 13 ? ${#1} + 7 : 13))
  printf "%6s %${w}s %13s %7s %${w}s %13s %7s %9s %9s\n" step "KE_tr $1" "KE_tr ours" "diff" \
    "KE_rot $1" "KE_rot ours" "diff" "contacts" "contacts"
  join <(thermo_rows "$2") "$work/check_ours.txt" |
    awk -v w="$w" '{d1 = ($2 != 0) ? ($5 - $2) / $2 * 100 : 0; d2 = ($3 != 0) ? ($6 - $3) / $3 * 100 : 0;
          printf "%6d %" w ".5e %13.5e %6.1f%% %" w ".5e %13.5e %6.1f%% %9d %9d\n",
                 $1, $2, $5, d1, $3, $6, d2, $4, $7}'
}

# best_time BEST T: the smaller of BEST (empty = none yet) and T.
best_time() {
  if [[ -z $1 ]]; then echo "$2"; else awk -v a="$2" -v b="$1" 'BEGIN { print (a < b) ? a : b }'; fi
}

if [[ $check == 1 ]]; then
  n=4000 steps=200 every=20
  "$ours" --disks $n --steps $steps --report-every $every | sed -n 's/^state //p' \
    >"$work/check_ours.txt"
  if [[ $with_lammps == 1 ]]; then
    echo "== Equivalence check: N = $n, $steps steps from the same state (KE = kinetic energy)"
    run_lammps $n $steps $every "$work/check_lammps.log"
    check_table LAMMPS "$work/check_lammps.log"
    echo
  fi
  if [[ $with_liggghts == 1 ]]; then
    echo "== Equivalence check with LIGGGHTS: N = $n, $steps steps from the same state"
    run_liggghts $n $steps $every "$work/check_liggghts.log"
    check_table LIGGGHTS "$work/check_liggghts.log"
    echo
  fi
fi

csv_header="build,native,n,steps,lammps_s,ours_s,lammps_ns_per_particle_step,ours_ns_per_particle_step,speedup,lammps_contacts,ours_contacts,lammps_builds,ours_builds,liggghts_s,liggghts_ns_per_particle_step,speedup_liggghts,liggghts_contacts,liggghts_builds"
if [[ -n $csv && -s $csv && $(head -1 "$csv") != "$csv_header" ]]; then
  echo "run_peer.sh: $csv has other columns than this script writes; use a new file" >&2
  exit 1
fi
echo "== Step cost, one thread each, best of $repeat run(s) per code, CPU $pin"
header=$(printf "%7s %8s %10s %12s %11s %11s %8s | %15s %21s %11s" N steps "LAMMPS s" \
  "shakedown s" "LAMMPS ns" "ours ns" speedup "contacts L/S" "KE L/S" "builds L/S")
[[ $with_liggghts == 0 ]] || header+=$(printf " || %10s %11s %8s | %15s %21s %11s" \
  "LIGGGHTS s" "LIGGGHTS ns" speedup "contacts G/S" "KE G/S" "builds G/S")
echo "$header"
for n in $sizes; do
  steps=$(awk -v p="$particle_steps" -v n="$n" 'BEGIN { printf "%d", p / n }')
  best_l="" best_s="" best_g=""
  for ((r = 1; r <= repeat; ++r)); do
    if [[ $with_lammps == 1 ]]; then
      log_l=$work/lammps_${n}.log
      run_lammps "$n" "$steps" "$steps" "$log_l"
      best_l=$(best_time "$best_l" "$(awk '/^Loop time of/ {print $4}' "$log_l")")
    fi
    out=$(on_cpu "$ours" --disks "$n" --steps "$steps")
    echo "$out" >"$work/ours_${n}.txt"
    best_s=$(best_time "$best_s" "$(echo "$out" | awk '/^loop / {print $2}')")
    if [[ $with_liggghts == 1 ]]; then
      log_g=$work/liggghts_${n}.log
      run_liggghts "$n" "$steps" "$steps" "$log_g"
      best_g=$(best_time "$best_g" "$(awk '/^Loop time of/ {print $4}' "$log_g")")
    fi
  done
  l_ke="" l_rot="" l_contacts="" l_builds="" g_ke="" g_rot="" g_contacts="" g_builds=""
  if [[ $with_lammps == 1 ]]; then
    read -r _ l_ke l_rot l_contacts < <(thermo_rows "$log_l" | tail -1)
    l_builds=$(awk '/^Neighbor list builds/ {print $5}' "$log_l")
  fi
  if [[ $with_liggghts == 1 ]]; then
    read -r _ g_ke g_rot g_contacts < <(thermo_rows "$log_g" | tail -1)
    g_builds=$(awk '/^Neighbor list builds/ {print $5}' "$log_g")
  fi
  read -r _ _ s_ke s_rot s_contacts < <(grep '^state ' "$work/ours_${n}.txt")
  # ours counts the build at construction; LAMMPS's and LIGGGHTS's counts exclude their setup
  # build.
  s_builds=$(awk '/^# list builds/ {print $4 - 1}' "$work/ours_${n}.txt")
  # A peer that did not run leaves its fields empty (CSV) or "-" (table).
  figures=(-v n="$n" -v s="$steps" -v ts="$best_s" -v sc="$s_contacts" -v sk="$s_ke" -v sr="$s_rot"
    -v sb="$s_builds" -v tl="$best_l" -v lc="$l_contacts" -v lk="$l_ke" -v lr="$l_rot"
    -v lb="$l_builds" -v tg="$best_g" -v gc="$g_contacts" -v gk="$g_ke" -v gr="$g_rot"
    -v gb="$g_builds")
  # ns per particle-step, speed-up against ours, total KE of each peer ("" if it did not run).
  derived='function ns(t) { return (t == "") ? "" : t / (n * s) * 1e9 }
    function speedup(t) { return (t == "") ? "" : t / ts }
    function ke(k, r) { return (k == "") ? "" : k + r }'
  if [[ -n $csv ]]; then
    [[ -s $csv ]] || echo "$csv_header" >"$csv"
    native=$(awk -F= '/^SHAKEDOWN_NATIVE:BOOL=/ {print $2}' "$build/CMakeCache.txt")
    awk "${figures[@]}" -v b="$(basename "$build")" -v nat="$native" "$derived"'
      function f(format, v) { return (v == "") ? "" : sprintf(format, v) }
      BEGIN {
        printf "%s,%s,%d,%d,%s,%.4f,%s,%.2f,%s,%s,%d,%s,%d,%s,%s,%s,%s,%s\n", b, nat, n, s,
               f("%.4f", tl), ts, f("%.2f", ns(tl)), ns(ts), f("%.3f", speedup(tl)),
               f("%d", lc), sc, f("%d", lb), sb, f("%.4f", tg), f("%.2f", ns(tg)),
               f("%.3f", speedup(tg)), f("%d", gc), f("%d", gb) }' >>"$csv"
  fi
  awk "${figures[@]}" -v with_g="$with_liggghts" "$derived"'
    # f(format, width, v): v formatted, or "-" in the same width.
    function f(format, width, v) { return (v == "") ? sprintf("%" width "s", "-") : sprintf(format, v) }
    BEGIN {
      row = sprintf("%7d %8d %s %12.3f %s %11.1f %s | %s/%-7d %s/%-10.3e %s/%-5d", n, s,
                    f("%10.3f", 10, tl), ts, f("%11.1f", 11, ns(tl)), ns(ts),
                    f("%7.2fx", 8, speedup(tl)), f("%7d", 7, lc), sc, f("%10.3e", 10, ke(lk, lr)),
                    sk + sr, f("%5d", 5, lb), sb)
      if (with_g == 1)
        row = row sprintf(" || %10.3f %11.1f %7.2fx | %7d/%-7d %10.3e/%-10.3e %5d/%-5d", tg,
                          ns(tg), speedup(tg), gc, sc, ke(gk, gr), sk + sr, gb, sb)
      print row
    }'
done
echo "ns = nanoseconds per particle-step; speedup = peer's time / shakedown's time;"
echo "KE = translational + rotational kinetic energy of the disks at the end; L = LAMMPS,"
[[ $with_liggghts == 0 ]] || echo "G = LIGGGHTS, S = shakedown; logs in $work"
[[ $with_liggghts == 1 ]] || echo "S = shakedown; logs in $work"
