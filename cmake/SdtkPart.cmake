# How a part is declared, and how the parts become the installed CMake package.
#
#   sdtk_part_packages(<part> "<find_package arguments>"...)
#       finds what the part needs from outside (REQUIRED) and records it, so that
#       find_package(sdtk COMPONENTS <part>) finds the same packages (find_dependency).
#   sdtk_add_part(<part> DEPS <targets...> [PRIVATE_DEPS <targets...>] [EXCLUDE <names...>])
#       the static library of one part, built from <part>/src/*.cpp (and *.c) with public
#       headers in <part>/include/sdtk/<part>/, as the target sdtk::<part> (installed and
#       exported under that name). Parts it needs are named sdtk::<other part> in DEPS.
#       EXCLUDE names sources and headers (file names, e.g. demo.cpp demo.h) this build leaves
#       out: the pieces of a part that need an optional part below it. The headers a build has
#       are listed in the global property SDTK_PART_HEADERS ("sdtk/<part>/<name>.h"), which
#       the program's sources are checked against (apps/CMakeLists.txt).

# -Wall -Wextra for sdtk's own targets only (never for a project that includes sdtk).
add_library(sdtk_warnings INTERFACE)
target_compile_options(sdtk_warnings INTERFACE -Wall -Wextra)

# SDTK_SANITIZE=address,undefined (or thread): sdtk's own targets (parts, program, tests, fuzz
# harnesses) compiled and linked with those sanitizers, through sdtk_warnings, so that neither
# the flags nor the runtime reach a project that uses sdtk. Meant for clang 14 (scripts/test
# --sanitize, docs/testing.md). UBSan stops at the first report (-fno-sanitize-recover); frame
# pointers and line tables keep the reports' stacks whole. SDTK_SANITIZE_OPTIMIZE is the -O
# level: 1 runs faster, 0 compiles up to twice as fast (synthesis/src/h2.cpp under ASan+UBSan:
# 103 s of CPU at -O1, 52 s at -O0, docs/testing.md; the scripts use 0).
set(SDTK_SANITIZE "" CACHE STRING "Sanitizers for sdtk's own targets: address,undefined | thread | empty")
set(SDTK_SANITIZE_OPTIMIZE 1 CACHE STRING "-O level of the sanitizer builds (0, 1 or 2)")
if(SDTK_SANITIZE)
  if(NOT SDTK_SANITIZE MATCHES "^(address|undefined|address,undefined|undefined,address|thread)$")
    message(FATAL_ERROR "SDTK_SANITIZE='${SDTK_SANITIZE}': use address,undefined, address, undefined or thread")
  endif()
  add_library(sdtk_sanitize INTERFACE)
  target_compile_options(sdtk_sanitize INTERFACE -fsanitize=${SDTK_SANITIZE} -fno-omit-frame-pointer -O${SDTK_SANITIZE_OPTIMIZE}
                         -gline-tables-only)
  if(SDTK_SANITIZE MATCHES "undefined")
    target_compile_options(sdtk_sanitize INTERFACE -fno-sanitize-recover=all)
  endif()
  target_link_options(sdtk_sanitize INTERFACE -fsanitize=${SDTK_SANITIZE})
  # The fuzz harnesses are guided by the coverage of sdtk's code, so the parts are
  # instrumented for it (the harnesses alone link libFuzzer, fuzz/CMakeLists.txt).
  if(SDTK_BUILD_FUZZ)
    target_compile_options(sdtk_sanitize INTERFACE -fsanitize=fuzzer-no-link)
  endif()
  target_link_libraries(sdtk_warnings INTERFACE sdtk_sanitize)
endif()

function(sdtk_part_packages part)
  foreach(spec IN LISTS ARGN)
    separate_arguments(args UNIX_COMMAND "${spec}")
    find_package(${args} REQUIRED)
  endforeach()
  set_property(GLOBAL APPEND PROPERTY SDTK_PACKAGES_${part} ${ARGN})
endfunction()

function(sdtk_add_part name)
  cmake_parse_arguments(PART "" "" "DEPS;PRIVATE_DEPS;EXCLUDE" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS
       ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
  file(GLOB headers CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/include
       ${CMAKE_CURRENT_SOURCE_DIR}/include/sdtk/${name}/*.h)
  set(exclude_patterns "")
  foreach(file IN LISTS PART_EXCLUDE)
    list(FILTER sources EXCLUDE REGEX "/${file}$")
    list(FILTER headers EXCLUDE REGEX "/${file}$")
    list(APPEND exclude_patterns PATTERN ${file} EXCLUDE)
  endforeach()
  set_property(GLOBAL APPEND PROPERTY SDTK_PART_HEADERS ${headers})
  add_library(sdtk_${name} STATIC ${sources})
  add_library(sdtk::${name} ALIAS sdtk_${name})
  set_target_properties(sdtk_${name} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  target_compile_features(sdtk_${name} PUBLIC cxx_std_20)
  target_include_directories(sdtk_${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(sdtk_${name} PUBLIC ${PART_DEPS} PRIVATE ${PART_PRIVATE_DEPS} $<BUILD_INTERFACE:sdtk_warnings>)
  set(part_deps "")
  foreach(dep IN LISTS PART_DEPS)
    if(dep MATCHES "^sdtk::(.+)$")
      if(NOT TARGET ${dep})
        string(TOUPPER "${CMAKE_MATCH_1}" upper)
        message(FATAL_ERROR "sdtk part '${name}' needs ${dep}: configure with -DSDTK_BUILD_${upper}=ON")
      endif()
      list(APPEND part_deps ${CMAKE_MATCH_1})
    endif()
  endforeach()
  set_property(GLOBAL APPEND PROPERTY SDTK_BUILT_PARTS ${name})
  set_property(GLOBAL PROPERTY SDTK_PART_DEPS_${name} ${part_deps})
  if(SDTK_INSTALL)
    install(TARGETS sdtk_${name} EXPORT sdtk_${name}Targets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${exclude_patterns})
  endif()
endfunction()

# sdtk::test_support: what the tests and the benchmarks share, and nothing else does: SLICOT
# (Fortran, with LAPACK, BLAS and the gfortran runtime) as the comparator, the C++ declarations
# of its routines and the CAREX / DAREX sweep (tests/support/). Never a dependency of the
# libraries; bench/ reaches tests/support only through this target.
function(sdtk_add_test_support)
  if(NOT TARGET sdtk::test_support)
    find_package(SLICOT REQUIRED)
    add_library(sdtk_test_support INTERFACE)
    target_include_directories(sdtk_test_support INTERFACE ${PROJECT_SOURCE_DIR}/tests/support)
    target_link_libraries(sdtk_test_support INTERFACE SLICOT::SLICOT)
    add_library(sdtk::test_support ALIAS sdtk_test_support)
  endif()
endfunction()

# The package: lib/cmake/sdtk/sdtkConfig.cmake with one component per built part, each
# bringing the packages recorded by sdtk_part_packages and the parts below it.
function(sdtk_install_package)
  include(CMakePackageConfigHelpers)
  set(destination ${CMAKE_INSTALL_LIBDIR}/cmake/sdtk)
  get_property(SDTK_BUILT_PARTS GLOBAL PROPERTY SDTK_BUILT_PARTS)
  set(SDTK_PART_LINES "")
  foreach(part IN LISTS SDTK_BUILT_PARTS)
    install(EXPORT sdtk_${part}Targets NAMESPACE sdtk:: DESTINATION ${destination})
    get_property(deps GLOBAL PROPERTY SDTK_PART_DEPS_${part})
    get_property(packages GLOBAL PROPERTY SDTK_PACKAGES_${part})
    string(APPEND SDTK_PART_LINES "set(_sdtk_part_deps_${part} ${deps})\n")
    set(quoted "")
    foreach(p IN LISTS packages)
      string(APPEND quoted " \"${p}\"")
    endforeach()
    string(APPEND SDTK_PART_LINES "set(_sdtk_packages_${part}${quoted})\n")
  endforeach()
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/sdtkConfig.cmake.in
                                ${PROJECT_BINARY_DIR}/sdtkConfig.cmake INSTALL_DESTINATION ${destination})
  # 0.x: a minor version may break the interface.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/sdtkConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/sdtkConfig.cmake ${PROJECT_BINARY_DIR}/sdtkConfigVersion.cmake
                ${PROJECT_SOURCE_DIR}/cmake/FindLAPACKE.cmake ${PROJECT_SOURCE_DIR}/cmake/FindCSDP.cmake
          DESTINATION ${destination})
endfunction()
