# Test registration.
#   tests/**/test_*.cpp     one process each
#   tests/**/mpitest_*.cpp  run at 1, 2 and 4 MPI ranks (oversubscribed where cores are fewer)
# Every test executable links the shared main in tests/support/gtest_mpi_main.cpp, which
# initialises MPI and prints failures from every rank.
find_package(GTest REQUIRED)

add_library(ddem_test_main STATIC support/gtest_mpi_main.cpp support/paths.cpp)
target_link_libraries(ddem_test_main PUBLIC ddem_core GTest::gtest HDF5::HDF5 PETSc::PETSc)
target_compile_definitions(ddem_test_main PUBLIC
  DDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DDEM_BINARY_DIR="${PROJECT_BINARY_DIR}")
# White-box tests also reach the library's internal headers (src/, e.g. the HDF5 reader).
target_include_directories(ddem_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support
                                                 ${PROJECT_SOURCE_DIR}/src)
# One precompiled header for every test executable (REUSE_FROM below): GoogleTest and the
# standard headers every test includes cost about two seconds per test file otherwise, for some
# fifty files, in each of the Release and sanitizer builds.
target_precompile_headers(ddem_test_main PRIVATE <gtest/gtest.h> <mpi.h> <algorithm> <cmath>
                          <cstdint> <string> <vector>)

# Environment every MPI launch needs here: Open MPI refuses root without these.
set(DDEM_TEST_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
if(DDEM_SANITIZE)
  # Leak checking stays on; Open MPI's exit-time allocations are suppressed by library name.
  # The slow unwinder on malloc: Open MPI has no frame pointers, and with the fast one the stacks
  # stop before the library frames the suppressions match.
  list(APPEND DDEM_TEST_ENV
       "ASAN_OPTIONS=detect_leaks=1:fast_unwind_on_malloc=0:check_initialization_order=1:strict_init_order=1"
       "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/support/lsan.supp:print_suppressions=0"
       "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endif()

# ddem_add_test(<name> <source> [RANKS n...] [LABELS l...] [TIMEOUT s])
function(ddem_add_test name source)
  cmake_parse_arguments(T "" "TIMEOUT" "RANKS;LABELS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ddem_test_main)
  target_precompile_headers(${name} REUSE_FROM ddem_test_main)
  # The sanitizer stage of scripts/run_tests.sh builds only what it runs (target
  # ddem_sanitizer_suite: everything not labelled `long`).
  if(NOT "long" IN_LIST T_LABELS)
    set_property(GLOBAL APPEND PROPERTY DDEM_SANITIZER_SUITE ${name})
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  if(NOT T_RANKS)
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT ${T_TIMEOUT}
                                            LABELS "${T_LABELS}")
    return()
  endif()
  foreach(n IN LISTS T_RANKS)
    add_test(NAME ${name}_np${n}
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${n} --oversubscribe
                     ${MPIEXEC_PREFLAGS} $<TARGET_FILE:${name}> ${MPIEXEC_POSTFLAGS})
    set_tests_properties(${name}_np${n} PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}"
                         TIMEOUT ${T_TIMEOUT} PROCESSORS ${n} LABELS "mpi;${T_LABELS}")
  endforeach()
endfunction()

file(GLOB_RECURSE DDEM_SERIAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(FILTER DDEM_SERIAL_TESTS EXCLUDE REGEX "/support/")
foreach(src IN LISTS DDEM_SERIAL_TESTS)
  get_filename_component(name ${src} NAME_WE)
  # test_compression runs eight small compressions (about a minute in Release): `long` too.
  if(name STREQUAL "test_compression")
    ddem_add_test(${name} ${src} LABELS long)
  else()
    ddem_add_test(${name} ${src})
  endif()
endforeach()

file(GLOB_RECURSE DDEM_MPI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mpitest_*.cpp)
foreach(src IN LISTS DDEM_MPI_TESTS)
  get_filename_component(name ${src} NAME_WE)
  # Label `long`: the Section 5.1 verification runs and the converged-scheme runs take 10-100 s
  # each in Release and many minutes under the sanitizers, which leave them out (-LE long).
  set(labels)
  if(name MATCHES "^mpitest_(simple_cubic|converged)$")
    set(labels long)
  endif()
  # The decomposition-invariance tests also run at 3 ranks (an odd split), the parallel
  # packing among them.
  if(name MATCHES "rank_invariance|migration|mpitest_packing")
    ddem_add_test(${name} ${src} RANKS 1 2 3 4 LABELS ${labels})
  else()
    ddem_add_test(${name} ${src} RANKS 1 2 4 LABELS ${labels})
  endif()
endforeach()

# Command-line tests of the ddem program itself (bad input, overrides, outputs, instability).
add_test(NAME cli_tests
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cli)
set_tests_properties(cli_tests PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 600 LABELS cli)

# Checkpoint, restart and fault tests through mpirun (signals, SIGKILL mid-write, bad files).
add_test(NAME cli_restart
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_restart.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cli_restart)
# Label `long` keeps it out of the sanitizer stage (about 9 minutes there); the checkpoint code
# runs under the sanitizers through mpitest_checkpoint.
set_tests_properties(cli_restart PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 900
                     PROCESSORS 2 LABELS "cli;long")

# Output directories owned by one run: lock, another run's files, --overwrite, foreign
# checkpoints, restarts with nothing left (2 ranks where it matters). About 30 s in Release.
add_test(NAME cli_run_directory
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_run_directory.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cli_run_directory)
set_tests_properties(cli_run_directory PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 600
                     PROCESSORS 2 LABELS cli)

# Bad-input corpus (tests/cli/bad_inputs): each case exits 2 with its one expected message.
add_test(NAME cli_bad_inputs
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_bad_inputs.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/bad_inputs)
set(bad_inputs_env ${DDEM_TEST_ENV})
set(bad_inputs_label cli)
if(DDEM_SANITIZE)
  list(APPEND bad_inputs_env "DDEM_BAD_INPUT_RANKS=1")  # see test_bad_inputs.py
  # The one command-line test of the sanitizer stage: its own label, so that it runs in the
  # same ctest call as the unit and MPI tests (side by side with them) while `-LE cli` keeps
  # the other command-line tests out.
  set(bad_inputs_label errors)
endif()
set_tests_properties(cli_bad_inputs PROPERTIES ENVIRONMENT "${bad_inputs_env}" TIMEOUT 600
                                               PROCESSORS 2 LABELS ${bad_inputs_label})

# A full disk (ENOSPC from the LD_PRELOAD shim full_disk_shim.c, EFBIG from a file size limit) in
# each output: exit 1, one message, no .tmp left, the last checkpoint restarts. About 40 s.
# The shim is built without sanitizers (it is preloaded before their runtime).
add_library(ddem_full_disk_shim MODULE cli/full_disk_shim.c)
target_compile_options(ddem_full_disk_shim PRIVATE -Wall -Wextra)
target_link_libraries(ddem_full_disk_shim PRIVATE ${CMAKE_DL_LIBS})
add_test(NAME cli_full_disk
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_full_disk.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cli_full_disk
                 --shim $<TARGET_FILE:ddem_full_disk_shim>)
set_tests_properties(cli_full_disk PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 300
                     PROCESSORS 2 LABELS cli)

# Provenance in every output: summary.txt, the provenance_* attributes of every .h5 file and
# the resolved scenario of a short 2-rank run of the Section 5.1 example, and of a generated
# specimen; the commit against `git rev-parse HEAD`. About 10 s.
add_test(NAME cli_provenance
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_provenance.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cli_provenance)
set_tests_properties(cli_provenance PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 300
                     PROCESSORS 2 LABELS cli)

# ddem check (estimates, no files written, exit codes) and the JSON Schema of the scenario
# format: `ddem schema` equals docs/scenario.schema.json, every examples/**/*.yaml and a run's
# resolved scenario validate against it, broken documents do not. A few seconds.
add_test(NAME cli_check
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_check.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/cli_check)
set_tests_properties(cli_check PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 300
                     PROCESSORS 2 LABELS cli)
add_test(NAME scenario_schema
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_schema.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/scenario_schema)
set_tests_properties(scenario_schema PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 300
                     LABELS cli)

# `ddem analyze` and the `macro` section through the program (2 ranks).
add_test(NAME cli_analyze
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_analyze.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --work ${CMAKE_CURRENT_BINARY_DIR}/cli_analyze)
set_tests_properties(cli_analyze PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 300
                     PROCESSORS 2 LABELS "cli;long")

# scripts/micro_macro_sweep.py (the Section 5.2 study) on its two built-in ~250-particle
# packings over a minimal grid (19 runs, 2 at once): trends, similarity, results.csv, figures,
# resume and exit status. About 30 s in Release; `long` keeps it out of the sanitizer stage.
add_test(NAME scripts_micro_macro_sweep
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_micro_macro_sweep.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/micro_macro_sweep)
set_tests_properties(scripts_micro_macro_sweep PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}"
                     TIMEOUT 300 PROCESSORS 2 LABELS "cli;long")

# The Python package scripts/ddem (the scripts' readers and helpers) against real run
# directories: three runs of a 36-particle bonded lattice (2 ranks twice into one directory, the
# second with --overwrite, 1 rank into another); every reader checked against the raw CSV, XDMF
# and HDF5 files. About 10 s.
add_test(NAME scripts_ddem_package
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_ddem_package.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/ddem_package)
set_tests_properties(scripts_ddem_package PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}"
                     TIMEOUT 300 PROCESSORS 2 LABELS cli)

# scripts/reproduce/affine.py (the Voigt stiffness of a packing's own bonds, Section 5.2 of
# reproduce_paper.py): its bond search against brute force, an isotropic direction set against
# the closed form, a simple-cubic lattice against its exact stiffness. Under a second.
add_test(NAME scripts_affine
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_affine.py
                 --source ${PROJECT_SOURCE_DIR})
set_tests_properties(scripts_affine PROPERTIES TIMEOUT 120 LABELS cli)

# The layer rule of docs/architecture.md: no include runs back up a layer.
add_test(NAME architecture_layers
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/test_layers.py
                 --source ${PROJECT_SOURCE_DIR})
set_tests_properties(architecture_layers PROPERTIES LABELS architecture TIMEOUT 60)

# No function in src/ or apps/ longer than 80 lines (docs/architecture.md).
add_test(NAME architecture_functions
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/test_function_length.py
                 --source ${PROJECT_SOURCE_DIR})
set_tests_properties(architecture_functions PROPERTIES LABELS architecture TIMEOUT 60)

# Every C++ source formatted as .clang-format says (clang-format 14, scripts/install-deps.sh).
add_test(NAME architecture_format
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/test_format.py
                 --source ${PROJECT_SOURCE_DIR})
set_tests_properties(architecture_format PROPERTIES LABELS architecture TIMEOUT 120)

# scripts/weak_scaling.py --quick (about 20,000 particles per rank on 1 and 2 ranks, 20 steps):
# weak_scaling.csv, the set-up and peak-RSS line of summary.txt and timings.csv, resume, the
# memory refusal and exit statuses. About 20 s in Release.
add_test(NAME scripts_weak_scaling
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_weak_scaling.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/weak_scaling)
set_tests_properties(scripts_weak_scaling PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}"
                     TIMEOUT 300 PROCESSORS 2 LABELS cli)

# scripts/bench_peers.py --quick: LAMMPS (Debian lammps) and ddem_bench alternately on the
# same 12^3 lattice, 2 repeats; the tables it writes and its exit statuses. About 30 s.
add_test(NAME scripts_bench_peers
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_bench_peers.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/bench_peers)
set_tests_properties(scripts_bench_peers PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}"
                     TIMEOUT 300 LABELS cli)

# scripts/bench_packing.py --quick: a 5,000-particle packing on 1 and 2 ranks, bitwise the same;
# its tables and exit statuses. About 10 s.
add_test(NAME scripts_bench_packing
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_bench_packing.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/bench_packing)
set_tests_properties(scripts_bench_packing PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}"
                     TIMEOUT 300 PROCESSORS 2 LABELS cli)

# `cmake --install` of this build tree into a scratch prefix; the installed files; and the
# consumer project tests/install/consumer built against the prefix through
# find_package(ddem CONFIG) and through pkg-config, and run. About a minute in Release.
add_test(NAME install_consumer
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/install/test_install.py
                 --build ${PROJECT_BINARY_DIR} --source ${PROJECT_SOURCE_DIR}
                 --work ${CMAKE_CURRENT_BINARY_DIR}/install --mpiexec ${MPIEXEC_EXECUTABLE}
                 --cmake ${CMAKE_COMMAND} --pkg-config ${PKG_CONFIG_EXECUTABLE}
                 --cxx ${CMAKE_CXX_COMPILER} --c ${CMAKE_C_COMPILER}
                 --libdir ${CMAKE_INSTALL_LIBDIR} --build-type ${CMAKE_BUILD_TYPE}
                 --version ${PROJECT_VERSION})
set_tests_properties(install_consumer PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}" TIMEOUT 300
                                                 LABELS install)

# ParaView reads the XDMF output right (issue 14): a bonded-lattice run with bond breakage and
# one without, opened with pvpython under xvfb-run -a with the Xdmf3 readers and the legacy
# XDMFReader; time steps, point counts, a particle's stress_zz and a broken bond's normal force
# against the HDF5 files. Skipped (77) without pvpython or xvfb-run. About 20 s.
add_test(NAME viz_paraview
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viz/test_paraview.py
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE}
                 --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/viz)
set_tests_properties(viz_paraview PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}"
                     TIMEOUT 120 PROCESSORS 2 SKIP_RETURN_CODE 77 LABELS viz)

# scripts/reproduce_paper.py --quick: the CI-sized subset of every section of the paper
# (docs/validation.md), each section's checks against the paper or a closed form with stated
# tolerances; fails when any check fails. Its output stays in the build tree.
add_test(NAME scripts_reproduce_paper_quick
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/reproduce_paper.py --quick
                 --ddem $<TARGET_FILE:ddem> --mpiexec ${MPIEXEC_EXECUTABLE} --np 2
                 --out ${CMAKE_CURRENT_BINARY_DIR}/reproduce)
set_tests_properties(scripts_reproduce_paper_quick PROPERTIES ENVIRONMENT "${DDEM_TEST_ENV}"
                     TIMEOUT 900 PROCESSORS 2 LABELS "cli;long")

# What the sanitizer stage runs (scripts/run_tests.sh --only asan): ddem and the test
# executables not labelled `long`.
get_property(ddem_sanitizer_suite GLOBAL PROPERTY DDEM_SANITIZER_SUITE)
add_custom_target(ddem_sanitizer_suite DEPENDS ddem ${ddem_sanitizer_suite})
