cmake_minimum_required(VERSION 3.20)
# C is enabled because CMake's FindHDF5 needs it.
project(ddem VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DDEM_BUILD_TESTS "Build the test suite" ON)
option(DDEM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DDEM_FUZZ "Build only the libFuzzer targets of the input readers (clang)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

# The fuzz build is a separate, self-contained tree: the readers need only yaml-cpp.
if(DDEM_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
  return()
endif()

include(GNUInstallDirs)

# ---- dependencies (imported targets only) ----
find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
# PETSc::PETSc from PETSc's pkg-config file (cmake/FindPETSc.cmake: include dirs and libraries
# only; PETSc 3.18's flags carry -std=c++11).
find_package(PETSc REQUIRED)

set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "ddem needs a parallel (MPI) HDF5; found a serial one at ${HDF5_INCLUDE_DIRS}. "
                      "On Debian install libhdf5-openmpi-dev (scripts/install-deps.sh).")
endif()
find_package(METIS REQUIRED)
find_package(Qhull REQUIRED)

# ---- warnings and sanitizers ----
add_library(ddem_warnings INTERFACE)
target_compile_options(ddem_warnings INTERFACE -Wall -Wextra -Wpedantic)
# ddem never reads errno after a math call nor the floating-point exception flags. Without these
# flags every std::sqrt carries a branch to the library (for errno on a negative argument) and a
# loop that selects a divisor or a square root is not vectorised (it might raise a flag the
# scalar code would not). Results are unchanged: no rounding is altered.
target_compile_options(ddem_warnings INTERFACE -fno-math-errno -fno-trapping-math)
if(DDEM_SANITIZE)
  # No recovery: undefined behaviour aborts the test instead of printing and passing. GCC leaves
  # float-cast-overflow out of "undefined"; clang has it in.
  set(DDEM_SANITIZE_FLAGS -fsanitize=address,undefined,float-cast-overflow
                          -fno-sanitize-recover=undefined,float-cast-overflow)
  target_compile_options(ddem_warnings INTERFACE ${DDEM_SANITIZE_FLAGS} -fno-omit-frame-pointer)
  target_link_options(ddem_warnings INTERFACE ${DDEM_SANITIZE_FLAGS})
endif()

# ---- version: build/generated/ddem/version.hpp (cmake/ddemVersion.cmake) ----
include(cmake/ddemVersion.cmake)

# ---- library ----
file(GLOB_RECURSE DDEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ddem_core STATIC ${DDEM_SOURCES})
add_library(ddem::ddem ALIAS ddem_core)
add_dependencies(ddem_core ddem_version)
# Installed as ddem::ddem (lib/cmake/ddem). The generated headers (ddem/version.hpp) sit in
# build/generated and are installed beside include/ddem.
set_target_properties(ddem_core PROPERTIES EXPORT_NAME ddem)
target_include_directories(ddem_core
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${DDEM_GENERATED_DIR}>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(ddem_core
  PUBLIC MPI::MPI_CXX Eigen3::Eigen
  PRIVATE yaml-cpp PETSc::PETSc HDF5::HDF5 METIS::METIS Qhull::qhull_r)
# Warnings (and sanitizers) for everything built here, not for the library's consumers; a
# sanitized library still needs the sanitizer runtimes where it is linked.
target_link_libraries(ddem_core PUBLIC $<BUILD_INTERFACE:ddem_warnings>)
if(DDEM_SANITIZE)
  target_link_options(ddem_core INTERFACE $<INSTALL_INTERFACE:${DDEM_SANITIZE_FLAGS}>)
endif()

# ---- programs ----
add_executable(ddem apps/ddem.cpp apps/cli_common.cpp apps/cmd_run.cpp apps/cmd_stability.cpp
                    apps/cmd_partition.cpp apps/cmd_check.cpp
                    apps/cmd_generate.cpp apps/cmd_analyze.cpp)
target_link_libraries(ddem PRIVATE ddem_core PETSc::PETSc)
add_dependencies(ddem ddem_version)

find_package(benchmark QUIET)
add_executable(ddem_bench apps/ddem_bench.cpp)
target_link_libraries(ddem_bench PRIVATE ddem_core)

include(cmake/ddemInstall.cmake)

if(DDEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
