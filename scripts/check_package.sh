#!/usr/bin/env bash
# Checks the Debian package without installing it: `cpack -G DEB` of a build into a
# temporary folder, then shakedown_<version>_<arch>.deb's name, its Depends (the shared
# libraries it links, from dpkg-shlibdeps), its file list (program, examples, libraries,
# headers, CMake package, Python module, manual), and the tree `dpkg-deb -x` unpacks into a
# temporary root: from an empty folder its `shakedown --version` finds its own examples,
# `shakedown calibrate --quick` writes a complete report, and its Python module imports.
#   scripts/check_package.sh [BUILD_DIR]     default build/release (already built)
set -euo pipefail
cd "$(dirname "$0")/.."
build=$(realpath "${1:-build/release}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "check_package: $*"; exit 1; }

version=$(sed -n 's/^set(CPACK_PACKAGE_VERSION "\(.*\)")$/\1/p' "$build/CPackConfig.cmake")
[[ -n "$version" ]] || fail "no CPACK_PACKAGE_VERSION in $build/CPackConfig.cmake"
(cd "$build" && cpack -G DEB -B "$work/cpack" > "$work/cpack.log") || {
  cat "$work/cpack.log"; fail "cpack -G DEB failed"; }
deb=$work/cpack/shakedown_${version}_$(dpkg --print-architecture).deb
[[ -f "$deb" ]] || fail "cpack did not write $(basename "$deb"): $(ls "$work/cpack")"
echo "check_package: $(basename "$deb"), $(du -h "$deb" | cut -f1)"

depends=$(dpkg-deb -f "$deb" Depends)
echo "check_package: Depends: $depends"
for lib in libhdf5-cpp libsundials-cvode libnlopt libtomlplusplus libgomp1 libstdc++6; do
  grep -q "$lib" <<< "$depends" || fail "Depends does not name $lib (dpkg-shlibdeps)"
done

dpkg-deb -c "$deb" | awk '{print $6}' | sed 's|^\./|/|' > "$work/files"
python_dir=/usr/lib/python3/dist-packages/shakedown
for f in /usr/bin/shakedown /usr/share/shakedown/examples/demo.toml \
         /usr/share/shakedown/examples/python/regime_map.py \
         /usr/lib/libshakedown_dem.a /usr/lib/libshakedown_plasticity.a \
         /usr/lib/libshakedown_calibration.a /usr/include/shakedown/dem/scene/scene.hpp \
         /usr/lib/cmake/shakedown/shakedownConfig.cmake "$python_dir/__init__.py" \
         /usr/share/doc/shakedown/guide.md /usr/share/doc/shakedown/reference.md \
         /usr/share/doc/shakedown/README.md /usr/share/doc/shakedown/CHANGELOG.md \
         /usr/share/doc/shakedown/LICENSE; do
  grep -qx "$f" "$work/files" || fail "the package lacks $f"
done
grep -q "^$python_dir/_shakedown\..*\.so$" "$work/files" || fail "the package lacks the extension"
if grep -v '^/usr/' "$work/files" | grep -qv '^/$'; then
  fail "files outside /usr: $(grep -v '^/usr/' "$work/files" | grep -v '^/$' | head -3)"
fi
echo "check_package: $(grep -cv '/$' "$work/files") files, all under /usr"

root=$work/root
dpkg-deb -x "$deb" "$root"
mkdir "$work/empty" && cd "$work/empty"  # nothing of the repository or the build around
version_text=$("$root/usr/bin/shakedown" --version)
echo "$version_text"
grep -q "^examples: $root/usr/share/shakedown/examples$" <<< "$version_text" ||
  fail "the unpacked shakedown does not find its examples in $root/usr/share/shakedown/examples"
"$root/usr/bin/shakedown" calibrate --quick -j 2 -q > "$work/demo.log" 2>&1 || {
  tail -20 "$work/demo.log"; fail "shakedown calibrate --quick failed"; }
[[ -f demo_quick/report.json && -f demo_quick/report.html ]] || fail "calibrate --quick wrote no report"
/usr/bin/python3 - "$root/usr/share/shakedown/examples/iwan_3_surfaces.toml" <<PYTHON ||
import sys
sys.path.insert(0, "$root$python_dir/..")
import shakedown
assert shakedown.__file__.startswith("$root"), shakedown.__file__
report = shakedown.read_report("demo_quick")
assert report["parameters"] and report["status"] == "complete", report["status"]
model = shakedown.read_model(sys.argv[1])
print("check_package: import shakedown", shakedown.__version__, "; calibrate --quick fitted",
      len(report["parameters"]), "parameters")
PYTHON
  fail "the unpacked Python module does not work"
echo "check_package: the package works (unpacked, not installed)"
