# Installation: `cmake --install build --prefix PREFIX` gives
#   bin/ddem, bin/ddem_bench
#   lib/libddem_core.a                                 the library, as CMake target ddem::ddem
#   include/ddem/**.hpp, include/ddem/version.hpp      public headers (version.hpp generated)
#   lib/cmake/ddem/ddemConfig.cmake, ddemConfigVersion.cmake, ddemTargets*.cmake, modules/
#                                                      find_package(ddem CONFIG)
#   lib/pkgconfig/ddem.pc                              pkg-config --cflags --libs ddem
include(CMakePackageConfigHelpers)

set(DDEM_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/ddem CACHE STRING
    "Where the CMake package files of ddem are installed (relative to the prefix)")
mark_as_advanced(DDEM_INSTALL_CMAKEDIR)

install(TARGETS ddem ddem_bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS ddem_core EXPORT ddemTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
# Consumers compile the headers as C++20 too.
target_compile_features(ddem_core PUBLIC cxx_std_20)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/ddem DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp")
install(FILES ${DDEM_GENERATED_DIR}/ddem/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/ddem)

# ---- CMake package ----
install(EXPORT ddemTargets NAMESPACE ddem:: FILE ddemTargets.cmake
        DESTINATION ${DDEM_INSTALL_CMAKEDIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/ddemConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/package/ddemConfig.cmake
                              INSTALL_DESTINATION ${DDEM_INSTALL_CMAKEDIR})
# 0.x: a minor release may change the interface.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/package/ddemConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/package/ddemConfig.cmake
              ${PROJECT_BINARY_DIR}/package/ddemConfigVersion.cmake
        DESTINATION ${DDEM_INSTALL_CMAKEDIR})
# The Find modules the package config uses for the private dependencies of the static library.
install(FILES ${CMAKE_CURRENT_LIST_DIR}/FindMETIS.cmake ${CMAKE_CURRENT_LIST_DIR}/FindQhull.cmake
              ${CMAKE_CURRENT_LIST_DIR}/FindPETSc.cmake
        DESTINATION ${DDEM_INSTALL_CMAKEDIR}/modules)

# ---- pkg-config ----
# Relocatable: the prefix is found from the .pc file's own place. libddem_core is static, so
# Libs names every dependency, with the full paths found for this build.
file(RELATIVE_PATH DDEM_PC_RELATIVE_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
string(REGEX REPLACE "/$" "" DDEM_PC_RELATIVE_PREFIX "${DDEM_PC_RELATIVE_PREFIX}")
set(_ddem_pc_includes ${MPI_CXX_INCLUDE_DIRS})
list(REMOVE_DUPLICATES _ddem_pc_includes)
set(DDEM_PC_CFLAGS "")
foreach(dir IN LISTS _ddem_pc_includes)
  string(APPEND DDEM_PC_CFLAGS " -I${dir}")
endforeach()
# Eigen's include directory from its target, at generate time.
string(APPEND DDEM_PC_CFLAGS
       " $<$<BOOL:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>>:-I$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>, -I>>")
set(_ddem_pc_libs ${PETSC_PC_LINK_LIBRARIES} ${HDF5_C_LIBRARIES} ${METIS_LIBRARY}
                  ${Qhull_LIBRARY} ${MPI_CXX_LIBRARIES})
set(DDEM_PC_LIBS "$<TARGET_LINKER_FILE:yaml-cpp>")
foreach(lib IN LISTS _ddem_pc_libs)
  string(APPEND DDEM_PC_LIBS " ${lib}")
endforeach()
if(DDEM_SANITIZE)
  string(JOIN " " _ddem_san ${DDEM_SANITIZE_FLAGS})
  string(APPEND DDEM_PC_LIBS " ${_ddem_san}")
endif()
string(STRIP "${DDEM_PC_CFLAGS}" DDEM_PC_CFLAGS)
configure_file(${CMAKE_CURRENT_LIST_DIR}/ddem.pc.in ${PROJECT_BINARY_DIR}/package/ddem.pc.in
               @ONLY)
file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/package/ddem.pc
     INPUT ${PROJECT_BINARY_DIR}/package/ddem.pc.in)
install(FILES ${PROJECT_BINARY_DIR}/package/ddem.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
