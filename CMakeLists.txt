cmake_minimum_required(VERSION 3.25)
project(sdtk VERSION 0.1.0 DESCRIPTION "Sampled-data control toolkit" LANGUAGES C CXX)

# What to build. The libraries model, synthesis and discretize are always built; each option
# below turns a part on or off together with the dependencies only it needs (docs/package.md).
option(SDTK_BUILD_IDENTIFY "identify (Ceres) and the identify/simulate-log commands" ON)
option(SDTK_BUILD_RUNTIME "runtime (Cyclone DDS) and the run/bench commands" ON)
option(SDTK_BUILD_APPS "the sdtk command-line program" ${PROJECT_IS_TOP_LEVEL})
option(SDTK_BUILD_TESTS "Catch2 tests, SLICOT/Octave comparisons, package and doc tests" ${PROJECT_IS_TOP_LEVEL})
option(SDTK_BUILD_BENCH "Google Benchmark programs in bench/" ${PROJECT_IS_TOP_LEVEL})
option(SDTK_BUILD_PYTHON "the Python module (pybind11)" ${PROJECT_IS_TOP_LEVEL})
option(SDTK_INSTALL "install rules and the CMake package" ON)
# The libFuzzer harnesses (clang with SDTK_SANITIZE=address,undefined; docs/testing.md). Without
# it, the tests still replay their corpora through the same harness code.
option(SDTK_BUILD_FUZZ "libFuzzer harnesses of the file readers in fuzz/ (clang)" OFF)

if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  find_program(CCACHE_PROGRAM ccache)
  if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
    set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  endif()
endif()
# Directory-scoped, so a parent project that uses add_subdirectory(sdtk) keeps its own settings.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Imported targets found by one part (Eigen3::Eigen in model/) are used by the others.
set(CMAKE_FIND_PACKAGE_TARGETS_GLOBAL ON)
list(PREPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)

# Debian's interpreter, the one python3-numpy, -scipy and -pytest are installed for (a python3
# earlier on PATH, such as pyenv's or a venv's, may lack them); -DPython3_EXECUTABLE=... overrides.
if((SDTK_BUILD_PYTHON OR SDTK_BUILD_TESTS) AND NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the module and its tests")
endif()

# Where the tests find ../shared (reference data, SLICOT benchmark files, real logs).
set(SDTK_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the project")

include(cmake/SdtkPart.cmake)

# The parts, bottom up (a part depends only on parts before it). Adding a part is one entry
# here plus its folder; SDTK_BUILD_<PART> (if that option exists) switches it off.
set(SDTK_PARTS model synthesis discretize identify runtime lab)
foreach(part IN LISTS SDTK_PARTS)
  string(TOUPPER "SDTK_BUILD_${part}" part_option)
  if(DEFINED ${part_option} AND NOT ${${part_option}})
    continue()
  endif()
  add_subdirectory(${part})
endforeach()

# Before any folder that adds tests (python/ registers its pytest files).
if(SDTK_BUILD_TESTS)
  enable_testing()
endif()
if(SDTK_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(SDTK_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(SDTK_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(SDTK_BUILD_FUZZ OR SDTK_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()
if(SDTK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SDTK_INSTALL)
  sdtk_install_package()
endif()

# `cpack -G DEB` in the build tree: a Debian package of what `cmake --install` installs
# (libraries, headers, the CMake package, the program, the Python module when built).
if(PROJECT_IS_TOP_LEVEL AND SDTK_INSTALL)
  set(CPACK_PACKAGE_NAME sdtk)
  set(CPACK_PACKAGE_CONTACT "sdtk developers")
  set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}: LQR/H2 design, discretization, identification, DDS runtime")
  set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
  set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
  set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
  # The headers include these; the static libraries need them at link time.
  set(CPACK_DEBIAN_PACKAGE_DEPENDS "libeigen3-dev, libyaml-cpp-dev, nlohmann-json3-dev, libfmt-dev, libboost-dev, liblapacke-dev, libsdp-dev")
  set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libceres-dev, cyclonedds-dev, gnuplot-nox, python3-numpy")
  include(CPack)
endif()
