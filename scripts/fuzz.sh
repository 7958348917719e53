#!/usr/bin/env bash
# Builds the libFuzzer harnesses (fuzz/, preset `fuzz`: Clang 14, ASan + UBSan, packages
# clang-14 and libfuzzer-14-dev from scripts/install-deps.sh) and runs each on its seed
# corpus (fuzz/corpus/<harness>/) for a bounded time.
#   scripts/fuzz.sh                  30 s per harness (5 harnesses)
#   scripts/fuzz.sh --seconds 600    longer
#   JOBS=1 scripts/fuzz.sh           build with one job (default: all cores)
# New interesting inputs go to build/fuzz/corpus/<harness>/ (kept between runs, not
# committed). A harness goes on after a finding (libFuzzer fork mode); each finding — a
# crash, a sanitizer report, an exception other than shakedown::Error, a broken round trip,
# an out-of-memory, a timeout — is kept in build/fuzz/findings/<harness>/ and replayed. One
# in shakedown's code makes the script exit 1 (reproduce it with
#   build/fuzz/<harness> build/fuzz/findings/<harness>/crash-…
# fix it and add the input as a regression test to the normal suite). One inside the HDF5
# library (1.10.8 has memory-safety defects on damaged files, e.g. its global-heap read of
# a damaged variable-length string) is reported and does not fail the run: the run-file
# reader cannot prevent it (docs/guide.md "What is guaranteed").
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=30
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    *) echo "usage: scripts/fuzz.sh [--seconds S]" >&2; exit 2 ;;
  esac
done
harnesses=(fuzz_scene fuzz_model fuzz_path fuzz_fit_file fuzz_run_file)
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "${JOBS:-$(nproc)}" --target "${harnesses[@]}"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"

# Where a finding happened, from a replay of the input: the first stack frame that is
# inside the HDF5 library, or in this repository's code (a source path under it, or a
# function of namespace shakedown or the harness's entry point). Frames of the sanitizer
# and libFuzzer runtimes, the allocator, the C and C++ libraries and the sanitizers'
# interceptors (strdup, memcpy, …: they live in the harness binary) decide nothing. No
# deciding frame: counted as ours. llvm-symbolizer (package llvm-14) gives source paths.
repo=$(pwd)
top_frame() {
  local frames frame
  frames=$(grep -E '^ +#[0-9]+ ' "$1") || true
  frame=$(grep -E "libhdf5|$repo/[^ ]+\.(cpp|hpp):| in (shakedown::|LLVMFuzzerTestOneInput)" \
    <<< "$frames" | head -n 1) || true
  if [[ -n $frame ]]; then echo "$frame"; else head -n 1 <<< "$frames"; fi
}
if [[ -x /usr/lib/llvm-14/bin/llvm-symbolizer ]]; then
  export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-14/bin/llvm-symbolizer
fi

ours=0
for h in "${harnesses[@]}"; do
  corpus=build/fuzz/corpus/$h findings=build/fuzz/findings/$h
  mkdir -p "$corpus" "$findings"
  # HDF5 1.10.8 allocates an object header of the size a (damaged) file claims, up to
  # 4 GiB, before it checks it, and then fails cleanly; the run-file harness allows single
  # allocations up to 5 GiB (the resident memory limit stays 2 GiB).
  malloc_limit=2048
  if [[ $h == fuzz_run_file ]]; then malloc_limit=5120; fi
  echo "== $h: $seconds s"
  before=$(ls "$findings" | wc -l)
  # Fork mode goes on after a finding, so that one defect does not hide the others.
  build/fuzz/$h -fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1 \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=$malloc_limit \
    -max_len=65536 -artifact_prefix="$findings/" "$corpus" "fuzz/corpus/${h#fuzz_}" \
    > "build/fuzz/$h.log" 2>&1 || true
  grep -E '^#[0-9]+: cov' "build/fuzz/$h.log" | tail -n 1 || true
  # Each new finding is replayed and judged by where it happened: inside the HDF5 library
  # (a known class of defects of HDF5 1.10.8 on damaged files, outside this code: reported,
  # not fatal) or in shakedown's code (fatal: fix it and add a regression test).
  for input in $(ls -t "$findings" | head -n $(( $(ls "$findings" | wc -l) - before ))); do
    replay=build/fuzz/$h.replay.log
    # -timeout makes a hang print its stack; `timeout` is the backstop.
    timeout 120 build/fuzz/$h -timeout=10 -malloc_limit_mb=$malloc_limit -rss_limit_mb=2048 \
      "$findings/$input" > "$replay" 2>&1 && continue
    frame=$(top_frame "$replay")
    if [[ $frame == *libhdf5* ]]; then
      echo "fuzz: $h: $input: a defect inside HDF5 (${frame##* in }); not ours"
    else
      tail -n 40 "$replay"
      echo "fuzz: $h: $input: a finding in shakedown's code: $frame"
      ours=1
    fi
  done
done
if (( ours )); then
  echo "fuzz: findings in shakedown's code; the inputs are in build/fuzz/findings/"
  exit 1
fi
echo "fuzz: no finding in shakedown's code in ${#harnesses[@]} harnesses × $seconds s"
