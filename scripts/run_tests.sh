#!/usr/bin/env bash
# Install the dependencies, build ddem and its tests in build/ (Release) and run the suite.
#
#   bash scripts/run_tests.sh [ctest options ...]     e.g. -L mpi, -R scenario, -j 2
#
# The exit status is ctest's.
set -euo pipefail

prog=run_tests
cd "$(dirname "${BASH_SOURCE[0]}")/.."

# Dependencies (Debian 12). The installer skips what is present and asks for sudo itself only
# when something is missing and we are not root.
bash scripts/install-deps.sh

# Build parallelism: at most 2, never more than the CPUs present.
cores=$(nproc 2>/dev/null || echo 1)
jobs=$((cores < 2 ? cores : 2))
((jobs >= 1)) || jobs=1

echo "$prog: building ddem and tests in build/ (Release, -j$jobs)"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DDDEM_BUILD_TESTS=ON
cmake --build build -j "$jobs"

# The tests set these themselves (tests/CMakeLists.txt); exported too for anything launched
# outside ddem_add_test.
if [[ $(id -u) -eq 0 ]]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi

# Tests run side by side up to the core count (MPI tests declare their rank count as PROCESSORS,
# so ctest never runs more processes than that at once).
export CTEST_PARALLEL_LEVEL="${CTEST_PARALLEL_LEVEL:-$jobs}"

echo "$prog: ctest --output-on-failure $* (CTEST_PARALLEL_LEVEL=$CTEST_PARALLEL_LEVEL)"
cd build
rc=0
ctest --output-on-failure "$@" || rc=$?
echo "$prog: ctest exit status $rc"
exit "$rc"
