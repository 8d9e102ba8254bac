# Writes ddem/version.hpp from cmake/version.hpp.in with the git state of the source tree:
# `git describe --always --dirty`, the full commit (`git rev-parse HEAD`) and the dirty flag
# (tracked files modified). Runs at configure time (included by ddemVersion.cmake) and again
# on every build (cmake -P, the target ddem_version), so the header follows commits without a
# re-configure; configure_file leaves the header untouched when nothing changed, so only the
# files that include it recompile after a commit or an edit.
# Inputs: DDEM_SOURCE_DIR, DDEM_VERSION_IN, DDEM_VERSION_OUT, DDEM_GIT (git executable or empty),
# DDEM_GIT_GIVEN (a description given with -DDDEM_GIT_DESCRIBE, or empty), PROJECT_VERSION*,
# DDEM_COMPILER, DDEM_BUILD_TYPE, DDEM_CXX_FLAGS.
set(DDEM_GIT_DESCRIBE unknown)
set(DDEM_GIT_COMMIT unknown)
set(DDEM_GIT_DIRTY unknown)
if(NOT DDEM_GIT_GIVEN STREQUAL "")
  set(DDEM_GIT_DESCRIBE "${DDEM_GIT_GIVEN}")
elseif(DDEM_GIT)
  execute_process(COMMAND ${DDEM_GIT} describe --always --dirty
                  WORKING_DIRECTORY ${DDEM_SOURCE_DIR}
                  OUTPUT_VARIABLE _describe OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE _result ERROR_QUIET)
  if(_result EQUAL 0 AND NOT _describe STREQUAL "")
    set(DDEM_GIT_DESCRIBE ${_describe})
    execute_process(COMMAND ${DDEM_GIT} rev-parse HEAD
                    WORKING_DIRECTORY ${DDEM_SOURCE_DIR}
                    OUTPUT_VARIABLE _commit OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE _result ERROR_QUIET)
    if(_result EQUAL 0 AND NOT _commit STREQUAL "")
      set(DDEM_GIT_COMMIT ${_commit})
    endif()
    if(_describe MATCHES "-dirty$")
      set(DDEM_GIT_DIRTY yes)
    else()
      set(DDEM_GIT_DIRTY no)
    endif()
  endif()
endif()
configure_file(${DDEM_VERSION_IN} ${DDEM_VERSION_OUT} @ONLY)
