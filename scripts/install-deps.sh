#!/usr/bin/env bash
# Installs the Debian packages bodyshape builds and runs with. Idempotent; needs root (or sudo).
# One package per find_package() / pkg_check_modules() / find_path() of CMakeLists.txt (OpenMP
# and the sanitizer runtimes come with build-essential's GCC), plus ca-certificates for the
# HTTPS asset download, python3-numpy for the helper scripts, chromium for the test that opens
# the report page in a browser and slurm-wlm for the test of `bodyshape batch --slurm`.
set -euo pipefail
PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libnanoflann-dev liblbfgspp-dev libembree-dev libopenvdb-dev libtbb-dev libmeshoptimizer-dev
  libsuitesparse-dev  # CHOLMOD: the sparse Cholesky of step 4's scan term
  libboost-iostreams-dev  # OpenVDB 10 headers include Boost; Debian's libopenvdb-dev omits the dependency
  libboost-dev  # Boost.Math (header only): the χ² quantile of the shape bound
  nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcurl4-openssl-dev libssl-dev zlib1g-dev libstb-dev libzip-dev libcsv-dev python3-numpy ca-certificates
  chromium  # headless, for the report page's browser test (tests/report)
  pybind11-dev python3-dev python3-pytest  # the Python module (python/, docs/PYTHON.md) and its tests
  # Slurm and munge for the single-node cluster of tests/slurm, which starts its own daemons with
  # its own configuration; the packaged services stay down (slurmctld and slurmd have no
  # /etc/slurm/slurm.conf; in a container policy-rc.d keeps munge down too).
  slurm-wlm
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
