#!/usr/bin/env bash
# Install the dependencies, build ddem in build/ (Release) and run a scenario with mpirun.
#
#   bash scripts/run_example.sh [SCENARIO.yaml [ddem options ...]]
#   NP=4 bash scripts/run_example.sh
#
# Default scenario: the paper's Section 5.1 verification problem (simple-cubic cuboid,
# E_p = 2.0e11 Pa) on NP = 2 ranks; ddem prints the computed shortening and lateral
# displacement beside the Appendix A values. Extra arguments after the scenario go to
# `ddem run` (e.g. --set time.end=1e-4). The run starts in the repository root, so relative
# output directories in the scenario (output.directory) are created there. Running the example
# again replaces the earlier run's files in its output directory (--overwrite, which removes
# only the files ddem writes; not with --restart, which continues the run instead).
set -euo pipefail

prog=run_example

# A scenario given relative to the caller's directory, resolved before leaving it.
scenario=examples/simple_cubic/deformable_E2.0e11.yaml
if [[ $# -gt 0 ]]; then
  if [[ ! -f $1 ]]; then
    echo "$prog: error: no such scenario file: '$1'" >&2
    exit 2
  fi
  scenario="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
  shift
fi

np=${NP:-2}
if ! [[ $np =~ ^[1-9][0-9]*$ ]]; then
  echo "$prog: error: NP must be a positive integer, got '$np'" >&2
  exit 2
fi

cd "$(dirname "${BASH_SOURCE[0]}")/.."

# Dependencies (Debian 12). The installer skips what is present and asks for sudo itself only
# when something is missing and we are not root.
bash scripts/install-deps.sh

# Cores: Open MPI gives one slot per physical core, so take the smaller of the online CPUs and
# the physical cores.
cores=$(nproc 2>/dev/null || echo 1)
if command -v lscpu >/dev/null 2>&1; then
  physical=$(lscpu -p=CORE,SOCKET 2>/dev/null | grep -v '^#' | sort -u | wc -l || true)
  if [[ $physical =~ ^[0-9]+$ ]] && ((physical > 0 && physical < cores)); then
    cores=$physical
  fi
fi
jobs=$((cores < 2 ? cores : 2))
((jobs >= 1)) || jobs=1

echo "$prog: building ddem in build/ (Release, -j$jobs)"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$jobs" --target ddem

mpi_flags=(-n "$np")
if ((cores < np)); then
  mpi_flags+=(--oversubscribe)
fi
if [[ $(id -u) -eq 0 ]]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi

run_args=("$@")
restart=0
for a in "$@"; do
  [[ $a == --restart || $a == --overwrite ]] && restart=1
done
((restart)) || run_args+=(--overwrite)

echo "$prog: mpirun ${mpi_flags[*]} build/ddem run $scenario${run_args[*]:+ ${run_args[*]}}"
mpirun "${mpi_flags[@]}" build/ddem run "$scenario" "${run_args[@]}"
