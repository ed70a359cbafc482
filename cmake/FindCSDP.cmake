# CSDP (Debian libsdp-dev), the SDP solver of synthesis's LMI route, as the target CSDP::CSDP.
# Its header declares BLAS/LAPACK prototypes that clash with LAPACKE's: include it only in
# its own C file (synthesis/src/csdp_*.c).
find_path(CSDP_INCLUDE_DIR csdp/declarations.h)
find_library(CSDP_LIBRARY sdp)
find_package(LAPACK QUIET)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CSDP REQUIRED_VARS CSDP_LIBRARY CSDP_INCLUDE_DIR LAPACK_FOUND)
if(CSDP_FOUND AND NOT TARGET CSDP::CSDP)
  add_library(CSDP::CSDP UNKNOWN IMPORTED)
  set_target_properties(CSDP::CSDP PROPERTIES IMPORTED_LOCATION ${CSDP_LIBRARY}
                        INTERFACE_INCLUDE_DIRECTORIES ${CSDP_INCLUDE_DIR})
  target_link_libraries(CSDP::CSDP INTERFACE LAPACK::LAPACK)
endif()
mark_as_advanced(CSDP_INCLUDE_DIR CSDP_LIBRARY)
