# LAPACKE (the C interface of LAPACK) through pkg-config, as the target LAPACKE::LAPACKE
# (which also links LAPACK::LAPACK, since lapacke.pc lists lapack only as private).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(PC_LAPACKE QUIET IMPORTED_TARGET lapacke)
endif()
find_package(LAPACK QUIET)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(LAPACKE REQUIRED_VARS PC_LAPACKE_FOUND LAPACK_FOUND VERSION_VAR PC_LAPACKE_VERSION)
if(LAPACKE_FOUND AND NOT TARGET LAPACKE::LAPACKE)
  add_library(LAPACKE::LAPACKE INTERFACE IMPORTED)
  target_link_libraries(LAPACKE::LAPACKE INTERFACE PkgConfig::PC_LAPACKE LAPACK::LAPACK)
endif()
