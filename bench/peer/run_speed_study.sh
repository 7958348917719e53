#!/usr/bin/env bash
# The speed study (bench/peer/README.md, "The speed study"), written to bench/peer/results/
# (README's "Speed" table is the shorter run_peer.sh run of "The AVX-512 kernel and
# LIGGGHTS", results/peer_default_liggghts.*):
#   peer_native.csv    run_peer.sh in the -march=native build (N = 400 … 160 000, best of 2)
#   peer_default.csv   the same in the default build (x86-64 baseline, what users get)
#   threads_laws.csv   our step alone: 1 and 2 threads (with the digest that shows the
#                      states are bit-identical), the linear and the overlap-area law
#   options_1.txt, options_2.txt   bench_options on the 400-disk quasi-static scene
#   cpu_speed.txt      one 4000-disk run on each CPU, before and after: two threads are only as
#                      fast as the slower CPU (on a virtual machine they can differ by 1.5×)
# Run it on an idle machine (it times things); ~12 minutes on the development machine with
# LAMMPS as the only peer (run_peer.sh also times LIGGGHTS when it is installed; PEERS=lammps
# leaves it out).
#   bench/peer/run_speed_study.sh
# Environment: NATIVE_BUILD (default build/bench), DEFAULT_BUILD (default build/bench-default;
# configured here if absent), OUT (default bench/peer/results), REPEAT (default 2).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
native=${NATIVE_BUILD:-$repo/build/bench}
default=${DEFAULT_BUILD:-$repo/build/bench-default}
out=${OUT:-$here/results}
repeat=${REPEAT:-2}
mkdir -p "$out"
[[ -f $native/build.ninja ]] || cmake --preset bench -S "$repo" >/dev/null
[[ -f $default/build.ninja ]] ||
  cmake -S "$repo" -B "$default" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DSHAKEDOWN_BUILD_BENCHMARKS=ON -DSHAKEDOWN_NATIVE=OFF >/dev/null
for b in "$native" "$default"; do
  cmake --build "$b" --target shakedown_peer_run bench_options >/dev/null
done

# cpu_speed LABEL: seconds of the same single-thread run pinned to each CPU.
cpu_speed() {
  local c
  for c in $(seq 0 $(($(nproc) - 1))); do
    echo "$1 cpu $c $(taskset -c "$c" "$default/shakedown_peer_run" --disks 4000 --steps 5000 |
      awk '/^loop/ {print $2}') s"
  done
}
cpu_speed before | tee "$out/cpu_speed.txt"

rm -f "$out/peer_native.csv" "$out/peer_default.csv"
CSV=$out/peer_native.csv BUILD_DIR=$native REPEAT=$repeat SIZES="400 4000 40000 160000" \
  "$here/run_peer.sh"
CSV=$out/peer_default.csv BUILD_DIR=$default REPEAT=$repeat CHECK=0 \
  SIZES="400 4000 40000 160000" "$here/run_peer.sh"

# best_of BINARY ARGS…: prints "<ns per particle-step> <digest>" of the fastest of $repeat runs.
best_of() {
  local best="" digest="" line t d
  for ((r = 1; r <= repeat; ++r)); do
    line=$("$@" | awk '/^loop/ {t = $2 / ($3 * $4) * 1e9} /^digest/ {d = $2} END {print t, d}')
    read -r t d <<<"$line"
    if [[ -z $best ]] || awk -v a="$t" -v b="$best" 'BEGIN { exit !(a < b) }'; then
      best=$t
      digest=$d
    fi
  done
  echo "$best $digest"
}
csv=$out/threads_laws.csv
echo "build,law,n,threads,steps,ns_per_particle_step,state_digest" >"$csv"
for b in "$native" "$default"; do
  for law in linear area; do
    for n in 400 4000 40000; do
      steps=$((80000000 / n))
      for t in 1 2; do
        # One thread on CPU 0, as run_peer.sh; two threads take both CPUs.
        launch=()
        [[ $t == 2 ]] || launch=(taskset -c 0)
        read -r ns d < <(best_of "${launch[@]}" "$b/shakedown_peer_run" --disks "$n" \
          --steps "$steps" --law "$law" --threads "$t")
        echo "$(basename "$b"),$law,$n,$t,$steps,$ns,$d" | tee -a "$csv"
      done
    done
  done
done
taskset -c 0 "$native/bench_options" "$repo/examples/quasistatic_biaxial.toml" --cycles 3 \
  --threads 1 | tee "$out/options_1.txt"
"$native/bench_options" "$repo/examples/quasistatic_biaxial.toml" --cycles 3 --threads 2 |
  tee "$out/options_2.txt"
cpu_speed after | tee -a "$out/cpu_speed.txt"
