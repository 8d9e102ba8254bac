#!/usr/bin/env bash
# Install ddem's build and run-time dependencies from Debian 12 packages.
# Idempotent: packages already present are skipped. Must run as root (or via sudo).
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  clang clang-format libclang-rt-14-dev valgrind
  openmpi-bin libopenmpi-dev
  petsc-dev
  libmetis-dev
  libqhull-dev
  libhdf5-openmpi-dev hdf5-tools
  libeigen3-dev
  libyaml-cpp-dev
  googletest libgtest-dev libbenchmark-dev
  python3 python3-numpy python3-h5py python3-matplotlib python3-yaml python3-jsonschema
  python3-paraview xvfb xauth
  lammps
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "install-deps: need root (or sudo) to install: ${missing[*]}" >&2; exit 1
  fi
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
