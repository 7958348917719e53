#!/usr/bin/env bash
# Configures, builds and runs the test suite with a CMake preset (default: release).
#   scripts/test.sh            release build, all tests
#   scripts/test.sh asan       address/undefined-behaviour sanitizer build, all tests
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-release}
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset" -j "$(nproc)"
ctest --preset "$preset"
