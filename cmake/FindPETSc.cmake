# FindPETSc: PETSc through its pkg-config file (PETSc.pc), as one imported target.
# Defines PETSc::PETSc and PETSc_FOUND. Honors PKG_CONFIG_PATH (and CMAKE_PREFIX_PATH, which
# pkg_check_modules searches too).
# Only include dirs and libraries are taken: PETSc 3.18's pkg-config file carries -std=c++11
# among its flags.
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(PETSC_PC QUIET PETSc)
endif()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(PETSc REQUIRED_VARS PETSC_PC_LINK_LIBRARIES
                                  VERSION_VAR PETSC_PC_VERSION)
if(PETSc_FOUND AND NOT TARGET PETSc::PETSc)
  add_library(PETSc::PETSc INTERFACE IMPORTED)
  set_target_properties(PETSc::PETSc PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${PETSC_PC_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${PETSC_PC_LINK_LIBRARIES}")
endif()
