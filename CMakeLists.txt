cmake_minimum_required(VERSION 3.25)
project(sdtk VERSION 0.1.0 LANGUAGES C CXX Fortran)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Where the tests find ../shared (reference data, SLICOT benchmark files, real logs).
set(SDTK_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the project")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(CycloneDDS 0.10 REQUIRED)
find_package(Catch2 2 REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)

# Fortran reference libraries: SLICOT for the benchmark tests, LAPACK/BLAS beneath it.
find_library(SLICOT_LIBRARY slicot REQUIRED)
find_library(LAPACK_LIBRARY lapack REQUIRED)
find_library(BLAS_LIBRARY blas REQUIRED)
find_library(SDP_LIBRARY sdp REQUIRED)
add_library(sdtk_slicot INTERFACE)
target_link_libraries(sdtk_slicot INTERFACE ${SLICOT_LIBRARY} ${LAPACK_LIBRARY} ${BLAS_LIBRARY} gfortran)
add_library(sdtk::slicot ALIAS sdtk_slicot)

add_compile_options(-Wall -Wextra)
include(cmake/SdtkPart.cmake)

# The parts, bottom up: model <- synthesis <- discretize; identify and runtime use model
# and synthesis; lab (the cascade designs) uses discretize; apps (the sdtk CLI) uses all.
set(SDTK_PARTS model synthesis discretize identify runtime lab)
foreach(part IN LISTS SDTK_PARTS)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
add_subdirectory(apps)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
add_subdirectory(bench)
