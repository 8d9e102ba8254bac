# FindQhull: the reentrant Qhull C library (libqhull_r), from Debian's libqhull-dev.
# Defines Qhull::qhull_r (imported, unless Qhull's own CMake package already did) and
# Qhull_FOUND. Honors Qhull_ROOT.
find_path(Qhull_INCLUDE_DIR libqhull_r/qhull_ra.h HINTS ${Qhull_ROOT} ENV Qhull_ROOT
          PATH_SUFFIXES include)
find_library(Qhull_LIBRARY qhull_r HINTS ${Qhull_ROOT} ENV Qhull_ROOT PATH_SUFFIXES lib lib64)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(Qhull REQUIRED_VARS Qhull_LIBRARY Qhull_INCLUDE_DIR)
if(Qhull_FOUND AND NOT TARGET Qhull::qhull_r)
  add_library(Qhull::qhull_r UNKNOWN IMPORTED)
  set_target_properties(Qhull::qhull_r PROPERTIES
    IMPORTED_LOCATION "${Qhull_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${Qhull_INCLUDE_DIR}")
endif()
mark_as_advanced(Qhull_INCLUDE_DIR Qhull_LIBRARY)
