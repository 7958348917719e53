#!/usr/bin/env bash
# Configures and builds the release preset; the program is build/release/shakedown.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
