# The version of this build, into ${DDEM_GENERATED_DIR}/ddem/version.hpp (cmake/version.hpp.in):
# project(ddem VERSION ...), `git describe --always --dirty` of the source tree at configure time
# ("unknown" without git or outside a repository, or -DDDEM_GIT_DESCRIBE=...), the compiler, the build type and the C++
# flags. Re-run CMake to refresh the git description after a commit.
set(DDEM_GENERATED_DIR ${PROJECT_BINARY_DIR}/generated)

# -DDDEM_GIT_DESCRIBE=STRING sets it instead, for sources without git (tarballs, containers).
if(DEFINED CACHE{DDEM_GIT_DESCRIBE})
  set(_ddem_describe_given TRUE)
else()
  set(_ddem_describe_given FALSE)
  set(DDEM_GIT_DESCRIBE unknown)
  find_package(Git QUIET)
endif()
if(NOT _ddem_describe_given AND GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE _ddem_describe OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE _ddem_git_result ERROR_QUIET)
  if(_ddem_git_result EQUAL 0 AND NOT _ddem_describe STREQUAL "")
    set(DDEM_GIT_DESCRIBE ${_ddem_describe})
  endif()
  unset(_ddem_describe)
  unset(_ddem_git_result)
endif()
unset(_ddem_describe_given)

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

configure_file(${CMAKE_CURRENT_LIST_DIR}/version.hpp.in ${DDEM_GENERATED_DIR}/ddem/version.hpp
               @ONLY)
message(STATUS "ddem ${PROJECT_VERSION} (git ${DDEM_GIT_DESCRIBE}), ${DDEM_COMPILER}, "
               "${DDEM_BUILD_TYPE}")
