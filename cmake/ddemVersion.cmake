# The version of this build, into ${DDEM_GENERATED_DIR}/ddem/version.hpp (cmake/version.hpp.in):
# project(ddem VERSION ...), `git describe --always --dirty`, the full commit and the dirty flag
# of the source tree ("unknown" without git or outside a repository, or with
# -DDDEM_GIT_DESCRIBE=...), the compiler, the build type and the C++ flags. The git part is
# refreshed on every build (target ddem_version, cmake/ddemGitVersion.cmake).
set(DDEM_GENERATED_DIR ${PROJECT_BINARY_DIR}/generated)

# -DDDEM_GIT_DESCRIBE=STRING sets it instead, for sources without git (tarballs, containers);
# the commit and the dirty flag are then "unknown".
set(DDEM_GIT_GIVEN "")
if(DEFINED CACHE{DDEM_GIT_DESCRIBE})
  set(DDEM_GIT_GIVEN "${DDEM_GIT_DESCRIBE}")
else()
  find_package(Git QUIET)
endif()
set(DDEM_GIT "")
if(DDEM_GIT_GIVEN STREQUAL "" AND GIT_FOUND)
  set(DDEM_GIT "${GIT_EXECUTABLE}")
endif()

set(DDEM_COMPILER "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
set(DDEM_BUILD_TYPE "${CMAKE_BUILD_TYPE}")
if(DDEM_BUILD_TYPE STREQUAL "")
  set(DDEM_BUILD_TYPE none)
endif()
string(TOUPPER "${CMAKE_BUILD_TYPE}" _ddem_bt)
set(DDEM_CXX_FLAGS "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_ddem_bt}} -std=c++${CMAKE_CXX_STANDARD}")
unset(_ddem_bt)
if(DDEM_SANITIZE)
  string(JOIN " " _ddem_san ${DDEM_SANITIZE_FLAGS})
  string(APPEND DDEM_CXX_FLAGS " ${_ddem_san}")
  unset(_ddem_san)
endif()
string(STRIP "${DDEM_CXX_FLAGS}" DDEM_CXX_FLAGS)
string(REGEX REPLACE " +" " " DDEM_CXX_FLAGS "${DDEM_CXX_FLAGS}")
string(REPLACE "\"" "\\\"" DDEM_CXX_FLAGS "${DDEM_CXX_FLAGS}")

set(DDEM_SOURCE_DIR ${PROJECT_SOURCE_DIR})
set(DDEM_VERSION_IN ${CMAKE_CURRENT_LIST_DIR}/version.hpp.in)
set(DDEM_VERSION_OUT ${DDEM_GENERATED_DIR}/ddem/version.hpp)
include(${CMAKE_CURRENT_LIST_DIR}/ddemGitVersion.cmake)
message(STATUS "ddem ${PROJECT_VERSION} (git ${DDEM_GIT_DESCRIBE}), ${DDEM_COMPILER}, "
               "${DDEM_BUILD_TYPE}")
# The same on every build, so that the commit in version.hpp (and in every result's provenance)
# is the one built, not the one of the last configure.
add_custom_target(ddem_version
  COMMAND ${CMAKE_COMMAND} -DDDEM_SOURCE_DIR=${DDEM_SOURCE_DIR} -DDDEM_VERSION_IN=${DDEM_VERSION_IN}
          -DDDEM_VERSION_OUT=${DDEM_VERSION_OUT} -DDDEM_GIT=${DDEM_GIT}
          "-DDDEM_GIT_GIVEN=${DDEM_GIT_GIVEN}" -DPROJECT_VERSION=${PROJECT_VERSION}
          -DPROJECT_VERSION_MAJOR=${PROJECT_VERSION_MAJOR}
          -DPROJECT_VERSION_MINOR=${PROJECT_VERSION_MINOR}
          -DPROJECT_VERSION_PATCH=${PROJECT_VERSION_PATCH} "-DDDEM_COMPILER=${DDEM_COMPILER}"
          "-DDDEM_BUILD_TYPE=${DDEM_BUILD_TYPE}" "-DDDEM_CXX_FLAGS=${DDEM_CXX_FLAGS}"
          -P ${CMAKE_CURRENT_LIST_DIR}/ddemGitVersion.cmake
  BYPRODUCTS ${DDEM_VERSION_OUT}
  COMMENT "git state of the source tree into ddem/version.hpp" VERBATIM)
