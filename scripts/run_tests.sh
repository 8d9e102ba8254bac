#!/usr/bin/env bash
# Install the dependencies, then build and test ddem in four stages, each in its own build tree:
#
#   release   build/       Release build, the whole ctest suite
#   asan      build-asan/  AddressSanitizer + UndefinedBehaviorSanitizer build (-O1 -g1): the unit
#                          tests and the 2-rank MPI runs but the `long` ones, and cli_bad_inputs
#   valgrind  build/       valgrind memcheck on a few serial unit tests of the Release build
#   fuzz      build-fuzz/  clang libFuzzer targets of the input readers: replay of the seed and
#                          regression corpora, then a short bounded fuzzing run per target
#
#   bash scripts/run_tests.sh                          all four stages
#   bash scripts/run_tests.sh --only STAGE [ctest options ...]
#   bash scripts/run_tests.sh [ctest options ...]      e.g. -L mpi, -R scenario: release only
#
# ctest options go to the release stage, or with --only release|asan to that stage. The exit
# status is 0 when every stage that ran passed, and 1 otherwise. Each stage prints a header and
# its wall time, and a summary comes at the end. DDEM_FUZZ_SECONDS (default 60) bounds each
# fuzzing run.
set -euo pipefail

prog=run_tests
cd "$(dirname "${BASH_SOURCE[0]}")/.."
root=$(pwd)

stages=(release asan valgrind fuzz)
if [[ ${1:-} == --only ]]; then
  [[ $# -ge 2 ]] || { echo "$prog: --only needs a stage: ${stages[*]}" >&2; exit 2; }
  case $2 in
    release | asan | valgrind | fuzz) stages=("$2") ;;
    *) echo "$prog: unknown stage '$2' (expected one of: release asan valgrind fuzz)" >&2; exit 2 ;;
  esac
  shift 2
elif [[ $# -gt 0 ]]; then
  stages=(release)  # ctest filters: the quick developer loop, as before the other stages existed
fi
if [[ $# -gt 0 && ${stages[0]} != release && ${stages[0]} != asan ]]; then
  echo "$prog: ctest options are only for the release and asan stages" >&2
  exit 2
fi

# Dependencies (Debian 12). The installer skips what is present and asks for sudo itself only
# when something is missing and we are not root.
bash scripts/install-deps.sh

# Build parallelism: at most 2, never more than the CPUs present.
cores=$(nproc 2>/dev/null || echo 1)
jobs=$((cores < 2 ? cores : 2))
((jobs >= 1)) || jobs=1

# The tests set these themselves (tests/CMakeLists.txt); exported too for anything launched
# outside ddem_add_test (valgrind below).
if [[ $(id -u) -eq 0 ]]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
# Tests run side by side up to the core count (MPI tests declare their rank count as PROCESSORS,
# so ctest never runs more processes than that at once).
export CTEST_PARALLEL_LEVEL="${CTEST_PARALLEL_LEVEL:-$jobs}"

section() {
  echo
  echo "=================================================================="
  echo " $prog: $*"
  echo "=================================================================="
}

# ---- stages (each returns non-zero on failure) ----

configure_release() {
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DDDEM_BUILD_TESTS=ON &&
    cmake --build build -j "$jobs"
}

stage_release() {
  echo "$prog: building ddem and tests in build/ (Release, -j$jobs)"
  configure_release || return 1
  echo "$prog: ctest --output-on-failure $* (CTEST_PARALLEL_LEVEL=$CTEST_PARALLEL_LEVEL)"
  (cd build && ctest --output-on-failure "$@")
}

# The sanitizer stage runs what the sanitizers can find that the Release suite cannot: every
# unit test, the MPI tests at 2 ranks (the 1-rank runs take a subset of the 2-rank runs' code
# paths, the ghost-free branches aside; the 3- and 4-rank runs check the bits of other
# decompositions, which the Release stage does, through the same code, and take minutes under
# the sanitizers), and of the command-line tests only cli_bad_inputs
# (the error paths of the ddem program, which no library test reaches; at 1 rank there). Left out:
# tests labelled `long`; the other command-line and script tests (`cli`, `install`, `viz`), which
# drive the same library code as the MPI tests through Python and take most of the stage's time
# under the sanitizers. Line tables only (-g1): enough for symbolised stack traces, and a
# quicker build than full debug information.
asan_flags="-O1 -g1"
stage_asan() {
  echo "$prog: building in build-asan/ (DDEM_SANITIZE=ON: ASan + UBSan, RelWithDebInfo $asan_flags)"
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDDEM_SANITIZE=ON \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$asan_flags" -DCMAKE_C_FLAGS_RELWITHDEBINFO="$asan_flags" &&
    cmake --build build-asan -j "$jobs" --target ddem_sanitizer_suite || return 1
  # ASAN_OPTIONS, LSAN_OPTIONS (Open MPI suppressions) and UBSAN_OPTIONS come from the tests'
  # ENVIRONMENT property.
  if [[ $# -gt 0 ]]; then  # a developer's own selection, still without the long and 4-rank runs
    echo "$prog: ctest --output-on-failure -LE long -E '_np4\$' $*"
    (cd build-asan && ctest --output-on-failure -LE long -E '_np4$' "$@")
    return
  fi
  # cli_bad_inputs carries the label `errors` in this build, so it runs in the same call, side
  # by side with the rest (the other command-line tests are labelled `cli`).
  echo "$prog: ctest --output-on-failure -LE 'long|cli|install|viz' -E '_np[134]\$'"
  (cd build-asan && ctest --output-on-failure -LE 'long|cli|install|viz' -E '_np[134]$')
}

# Serial unit tests under valgrind memcheck. Open MPI's allocations from MPI_Init that it keeps
# until exit are suppressed (tests/support/valgrind.supp and Open MPI's own file); any other
# invalid access, use of uninitialised memory or definite leak fails.
valgrind_tests=(test_contact_laws test_deformation test_scenario test_specimen test_neighbor
                test_contacts test_sets test_timestep)
stage_valgrind() {
  echo "$prog: valgrind memcheck on ${valgrind_tests[*]} (Release build in build/)"
  configure_release || return 1
  local supp=(--suppressions="$root/tests/support/valgrind.supp")
  [[ -f /usr/share/openmpi/openmpi-valgrind.supp ]] &&
    supp+=(--suppressions=/usr/share/openmpi/openmpi-valgrind.supp)
  local failed=() t log
  mkdir -p build/valgrind
  for t in "${valgrind_tests[@]}"; do
    log=build/valgrind/$t.log
    local t0=$SECONDS
    if valgrind --error-exitcode=1 --leak-check=full --show-leak-kinds=definite \
      --errors-for-leak-kinds=definite --num-callers=30 "${supp[@]}" --log-file="$log" \
      "build/tests/$t" >"build/valgrind/$t.out" 2>&1; then
      echo "$prog:   $t: clean ($((SECONDS - t0)) s)"
    else
      echo "$prog:   $t: FAILED ($((SECONDS - t0)) s), valgrind log $log:"
      tail -n 60 "$log"
      tail -n 20 "build/valgrind/$t.out"
      failed+=("$t")
    fi
  done
  [[ ${#failed[@]} -eq 0 ]] || { echo "$prog: valgrind failures: ${failed[*]}"; return 1; }
}

fuzz_seconds=${DDEM_FUZZ_SECONDS:-60}
stage_fuzz() {
  echo "$prog: building the fuzz targets in build-fuzz/ (clang, -fsanitize=fuzzer,address,undefined)"
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -DDDEM_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" &&
    cmake --build build-fuzz -j "$jobs" || return 1
  echo "$prog: replaying the seed and regression corpora"
  (cd build-fuzz && ctest --output-on-failure -L fuzz) || return 1

  # Working corpora live in the build tree, so fuzzing never changes the repository. Both
  # targets run at once, one per core, each for fuzz_seconds.
  local f=tests/fuzz c=tests/fuzz/corpus target pids=() rc=0
  local -A seeds=(
    [fuzz_scenario]="$c/scenario $c/regressions/scenario examples/simple_cubic examples/scaling examples/stability tests/cli/bad_inputs"
    [fuzz_particle_csv]="$c/particle_csv $c/regressions/particle_csv tests/cli/bad_inputs"
  )
  local -A extra=([fuzz_scenario]="-dict=$root/$f/scenario.dict" [fuzz_particle_csv]="")
  echo "$prog: fuzzing each target for $fuzz_seconds s (-timeout=10 -rss_limit_mb=2048)"
  for target in fuzz_scenario fuzz_particle_csv; do
    local work=build-fuzz/run/$target
    rm -rf "$work" && mkdir -p "$work/corpus" "$work/artifacts"
    # shellcheck disable=SC2086  # seeds and extra are word lists
    (cd "$work" && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      "$root/build-fuzz/tests/fuzz/$target" -max_total_time="$fuzz_seconds" -timeout=10 \
      -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix=artifacts/ ${extra[$target]} \
      corpus $(printf "$root/%s " ${seeds[$target]}) >fuzz.log 2>&1) &
    pids+=($!)
  done
  local i=0
  for target in fuzz_scenario fuzz_particle_csv; do
    local work=build-fuzz/run/$target
    if wait "${pids[$i]}"; then
      echo "$prog:   $target: no finding ($(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$work/fuzz.log" | grep -o '[0-9]*$') runs)"
    else
      echo "$prog:   $target: FINDING; inputs in $work/artifacts/ (add a fixed one to $c/regressions/):"
      tail -n 60 "$work/fuzz.log"
      rc=1
    fi
    i=$((i + 1))
  done
  return "$rc"
}

# ---- run ----

declare -A took result
overall=0
for stage in "${stages[@]}"; do
  section "stage $stage"
  t0=$SECONDS
  if "stage_$stage" "$@"; then result[$stage]=passed; else result[$stage]=FAILED; overall=1; fi
  took[$stage]=$((SECONDS - t0))
  echo "$prog: stage $stage ${result[$stage]} in ${took[$stage]} s"
done

section "summary"
total=0
for stage in "${stages[@]}"; do
  printf '%s:   %-9s %-7s %5d s\n' "$prog" "$stage" "${result[$stage]}" "${took[$stage]}"
  total=$((total + took[$stage]))
done
echo "$prog: total ${total} s, exit status $overall"
exit "$overall"
