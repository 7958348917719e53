#!/usr/bin/env bash
# Checks the install tree: `cmake --install` of a build into a temporary prefix; that it
# holds only the public headers (no <module>/detail/ header, and every project header an
# installed one includes is installed); then from another working directory the installed
# `shakedown --version` (it must find its bundled examples under the prefix) and the
# consumer project examples/consumer, as installed, configured with find_package(shakedown)
# against the prefix, built and run (ten cycles of the quick scene, γ_N printed for
# N = 1 … 10), and, when the build has the Python module, `import shakedown` from
# PREFIX/lib/python3/dist-packages under Debian's python3.
#   scripts/check_install.sh [BUILD_DIR]     default build/release (already built)
# JOBS=N limits the consumer's build to N jobs (default: all cores).
set -euo pipefail
cd "$(dirname "$0")/.."
build=$(realpath "${1:-build/release}")
jobs=${JOBS:-$(nproc)}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix

cmake --install "$build" --prefix "$prefix" > "$work/install.log"
for f in bin/shakedown include/shakedown/dem/scene/scene.hpp \
         lib/cmake/shakedown/shakedownConfig.cmake \
         lib/cmake/shakedown/shakedownConfigVersion.cmake share/shakedown/examples/demo.toml; do
  [[ -e "$prefix/$f" ]] || { echo "check_install: $prefix/$f was not installed"; exit 1; }
done

# Only the public headers: none of a module's detail/ headers (there are some, so the check
# is not empty), and every project header an installed header includes is installed.
internal=$(find common dem plasticity calibration pipeline -path '*/detail/*.hpp' -print -quit)
[[ -n $internal ]] || { echo "check_install: no <module>/detail/*.hpp in the repository"; exit 1; }
[[ ! -e $prefix/include/shakedown/$internal ]] || {
  echo "check_install: the internal header $internal was installed"; exit 1; }
installed=$(find "$prefix/include/shakedown" -path '*/detail*' -print -quit)
[[ -z $installed ]] || { echo "check_install: an internal header was installed: $installed"; exit 1; }
missing=$(grep -rhoE '^#include "[a-z_]+/[a-z_/]+\.hpp"' "$prefix/include/shakedown" |
  sed -E 's/^#include "(.*)"$/\1/' | sort -u |
  while read -r h; do [[ -e $prefix/include/shakedown/$h ]] || echo "$h"; done)
[[ -z $missing ]] || {
  echo "check_install: installed headers include headers that are not installed:" $missing; exit 1; }

cd "$work"  # not the repository: the program must find its examples by itself
version=$("$prefix/bin/shakedown" --version)
echo "$version"
grep -q "^examples: $prefix/share/shakedown/examples$" <<< "$version" || {
  echo "check_install: the installed shakedown does not find $prefix/share/shakedown/examples"
  exit 1
}

cmake -S "$prefix/share/shakedown/examples/consumer" -B "$work/consumer" -G Ninja \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" > "$work/configure.log" || {
  cat "$work/configure.log"; echo "check_install: the consumer does not configure"; exit 1; }
cmake --build "$work/consumer" -j "$jobs" > "$work/build.log" || {
  cat "$work/build.log"; echo "check_install: the consumer does not build"; exit 1; }
"$work/consumer/ten_cycles" "$prefix/share/shakedown/examples/quick_biaxial.toml" \
  grains.count=60 > "$work/run.log"
cat "$work/run.log"
# Ten rows "N gamma_N", N = 1 … 10, every γ_N a finite number.
rows=$(awk '!/^#/ && $1 ~ /^[0-9]+$/ && $2 ~ /^-?[0-9.]+e[-+][0-9]+$/ { n++; if ($1 != n) bad = 1 }
            END { print bad ? -1 : n }' "$work/run.log")
[[ "$rows" == 10 ]] || { echo "check_install: expected gamma_N for N = 1 … 10, got: $rows"; exit 1; }
python_dir=$prefix/lib/python3/dist-packages
if [[ -e "$build/python/shakedown/__init__.py" ]]; then
  [[ -e "$python_dir/shakedown/__init__.py" ]] || {
    echo "check_install: the Python module was built but not installed in $python_dir"; exit 1; }
  PYTHONPATH=$python_dir /usr/bin/python3 -c "
import shakedown, sys
assert shakedown.__file__.startswith('$python_dir'), shakedown.__file__
model = shakedown.read_model('$prefix/share/shakedown/examples/iwan_3_surfaces.toml')
r = shakedown.run_model(model, shakedown.dem_path(1.0, 2.0, 1.0, 3))
assert r['complete'] and r['cycles']['gamma'].size == 3, r['message']
print('check_install: import shakedown', shakedown.__version__, 'from', shakedown.__file__)
" || { echo "check_install: the installed Python module does not work"; exit 1; }
fi
echo "check_install: the install tree works (program, examples, find_package(shakedown), Python)"
