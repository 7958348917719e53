#!/usr/bin/env bash
# Installs every Debian 12 package that shakedown's build, tests and benchmarks need.
# Safe to run again: apt-get skips what is already installed.
#   scripts/install-deps.sh          build + tests
#   scripts/install-deps.sh --peers  also the DEM codes used by bench/peer (LAMMPS, LIGGGHTS)
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config clang-format clang-tidy-14
  libeigen3-dev
  libboost-dev  # Boost.Math (header-only): the F quantile of the validation verdict
  libnlopt-dev libnlopt-cxx-dev
  libsundials-dev
  libhdf5-dev
  libopenmpi-dev openmpi-bin  # MPI sweeps (SHAKEDOWN_WITH_MPI, `mpirun -n K shakedown dem sweep`)
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libtomlplusplus-dev libfmt-dev nlohmann-json3-dev
  gnuplot-nox
  python3 python3-h5py python3-numpy python3-pil
  python3-vtk9 python3-matplotlib  # tests/check_paraview.py (VTK reads the VTU), examples/plot_run.py
  pybind11-dev python3-pybind11 python3-dev python3-pytest  # the Python module (python/) and its tests
  dpkg-dev  # cpack -G DEB: dpkg-shlibdeps computes the package's dependencies
  chromium  # scripts/check_report.py --screenshot
  clang-14 libfuzzer-14-dev libomp-14-dev llvm-14  # scripts/fuzz.sh (libFuzzer; OpenMP under Clang; llvm-symbolizer)
)
if [[ "${1:-}" == "--peers" ]]; then
  packages+=(lammps liggghts)
fi

sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then sudo_cmd=(sudo); fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
