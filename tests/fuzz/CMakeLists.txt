# libFuzzer targets for the input readers (configure with -DDDEM_FUZZ=ON, CC=clang CXX=clang++).
# Only the reader sources are compiled (the specimen builder reaches the packing generator,
# which runs on the parallel infrastructure's halo, migration, cell partition and exact sums,
# and the HDF5 specimen reader), plus what the run-start checks need (particle store, neighbor
# search, solver/start_checks.cpp), so no PETSc is built with clang; MPI, HDF5 and METIS are
# linked as C libraries.
#
# Each target is also a CTest test that replays its seed corpus and the saved regressions once
# (no mutation), so a fixed finding stays fixed.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DDEM_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++")
endif()
find_package(yaml-cpp REQUIRED)
find_package(MPI REQUIRED COMPONENTS C)
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(METIS REQUIRED)

set(DDEM_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                    -fno-omit-frame-pointer)
add_library(ddem_readers STATIC ${PROJECT_SOURCE_DIR}/src/io/scenario.cpp
                                ${PROJECT_SOURCE_DIR}/src/specimen/specimen.cpp
                                ${PROJECT_SOURCE_DIR}/src/specimen/packing.cpp
                                ${PROJECT_SOURCE_DIR}/src/specimen/packing_relaxer.cpp
                                ${PROJECT_SOURCE_DIR}/src/parallel/cell_partition.cpp
                                ${PROJECT_SOURCE_DIR}/src/parallel/exact_sum.cpp
                                ${PROJECT_SOURCE_DIR}/src/parallel/exchange.cpp
                                ${PROJECT_SOURCE_DIR}/src/parallel/halo.cpp
                                ${PROJECT_SOURCE_DIR}/src/parallel/messages.cpp
                                ${PROJECT_SOURCE_DIR}/src/parallel/migration.cpp
                                ${PROJECT_SOURCE_DIR}/src/specimen/specimen_io.cpp
                                ${PROJECT_SOURCE_DIR}/src/specimen/sets.cpp
                                ${PROJECT_SOURCE_DIR}/src/core/particles.cpp
                                ${PROJECT_SOURCE_DIR}/src/neighbor/neighbor.cpp
                                ${PROJECT_SOURCE_DIR}/src/solver/start_checks.cpp)
target_include_directories(ddem_readers PUBLIC ${PROJECT_SOURCE_DIR}/include
                                        PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(ddem_readers PRIVATE -Wall -Wextra -Wpedantic
                       -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                       -fno-omit-frame-pointer)
target_link_libraries(ddem_readers PUBLIC yaml-cpp HDF5::HDF5 MPI::MPI_C METIS::METIS)

set(DDEM_FUZZ_ENV "ASAN_OPTIONS=detect_leaks=1" "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
foreach(target fuzz_scenario fuzz_particle_csv)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic ${DDEM_FUZZ_FLAGS})
  target_link_options(${target} PRIVATE ${DDEM_FUZZ_FLAGS})
  target_link_libraries(${target} PRIVATE ddem_readers)
endforeach()

# Seeds: the shipped scenarios, the bad-input corpus and the hand-written extras; CSVs from the
# corpus folders. Directories that do not exist yet are skipped by libFuzzer.
set(C ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
add_test(NAME fuzz_scenario_replay
         COMMAND fuzz_scenario -runs=0 -timeout=10 -rss_limit_mb=2048 ${C}/scenario ${C}/regressions/scenario
                 ${PROJECT_SOURCE_DIR}/examples/simple_cubic ${PROJECT_SOURCE_DIR}/examples/scaling
                 ${PROJECT_SOURCE_DIR}/examples/stability ${PROJECT_SOURCE_DIR}/tests/cli/bad_inputs)
add_test(NAME fuzz_particle_csv_replay
         COMMAND fuzz_particle_csv -runs=0 -timeout=10 -rss_limit_mb=2048 ${C}/particle_csv ${C}/regressions/particle_csv
                 ${PROJECT_SOURCE_DIR}/tests/cli/bad_inputs)
set_tests_properties(fuzz_scenario_replay fuzz_particle_csv_replay
                     PROPERTIES ENVIRONMENT "${DDEM_FUZZ_ENV}" TIMEOUT 300 LABELS fuzz)
