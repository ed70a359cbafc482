# SLICOT (Debian libslicot-dev, Fortran 77) as the target SLICOT::SLICOT: the library, LAPACK,
# BLAS and the gfortran runtime it was compiled against. Tests and benchmarks only.
find_library(SLICOT_LIBRARY slicot)
# The gfortran runtime lives in GCC's own library folder (Debian: gfortran / libgfortran-NN-dev).
execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libgfortran.so
                OUTPUT_VARIABLE _slicot_gfortran OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
get_filename_component(_slicot_gfortran_dir "${_slicot_gfortran}" DIRECTORY)
find_library(SLICOT_GFORTRAN_LIBRARY NAMES gfortran HINTS ${_slicot_gfortran_dir})
find_package(LAPACK QUIET)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(SLICOT REQUIRED_VARS SLICOT_LIBRARY SLICOT_GFORTRAN_LIBRARY LAPACK_FOUND)
if(SLICOT_FOUND AND NOT TARGET SLICOT::SLICOT)
  add_library(SLICOT::SLICOT UNKNOWN IMPORTED)
  set_target_properties(SLICOT::SLICOT PROPERTIES IMPORTED_LOCATION ${SLICOT_LIBRARY})
  target_link_libraries(SLICOT::SLICOT INTERFACE LAPACK::LAPACK ${SLICOT_GFORTRAN_LIBRARY})
endif()
mark_as_advanced(SLICOT_LIBRARY SLICOT_GFORTRAN_LIBRARY)
