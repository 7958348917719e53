#!/usr/bin/env bash
# clang-tidy (Clang 14, package clang-tidy-14) with the project's checks (.clang-tidy: bugs
# and performance, not style) on the libraries and the program; exits 1 on any finding.
#   scripts/tidy.sh                 every source of common/ dem/ plasticity/ calibration/ pipeline/ cli/
#   scripts/tidy.sh dem/io/*.cpp    some files
#   scripts/tidy.sh --changed N     the sources among those the last N commits changed (CI: 5;
#                                   the whole tree costs ~10 s per file on this machine)
#   JOBS=1 scripts/tidy.sh          one job (default: all cores)
# It needs a compile database without GCC's precompiled headers (Clang cannot read them):
# build/tidy is configured for that (configured only, never built).
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/tidy
# Configured each time (a few seconds), so that new and removed files are in it.
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSHAKEDOWN_PCH=OFF \
  -DSHAKEDOWN_BUILD_TESTS=OFF >/dev/null
if [[ ${1:-} == --changed ]]; then
  mapfile -t files < <(git diff --name-only "HEAD~${2:-10}" -- 'common/*.cpp' 'dem/*.cpp' \
    'plasticity/*.cpp' 'calibration/*.cpp' 'pipeline/*.cpp' 'cli/*.cpp' |
    while read -r f; do [[ -f $f ]] && echo "$f"; done)
  if [[ ${#files[@]} -eq 0 ]]; then
    echo "tidy: no source changed in the last ${2:-10} commits"
    exit 0
  fi
elif [[ $# -gt 0 ]]; then
  files=("$@")
else
  mapfile -t files < <(git ls-files 'common/*.cpp' 'dem/*.cpp' 'plasticity/*.cpp' \
    'calibration/*.cpp' 'pipeline/*.cpp' 'cli/*.cpp')
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! run-clang-tidy-14 -quiet -p "$build" -j "${JOBS:-$(nproc)}" "${files[@]}" >"$log" 2>&1; then
  grep -E "(warning|error):" "$log" | sort -u
  echo "tidy: clang-tidy found the above in ${#files[@]} files (checks: .clang-tidy)"
  exit 1
fi
echo "tidy: no finding in ${#files[@]} files"
