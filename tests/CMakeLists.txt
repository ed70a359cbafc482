# One Catch2 executable per part: tests/<part>/*.cpp -> test_<part>, registered with ctest;
# then the package, Python and documentation tests.
if(NOT TARGET sdtk)
  message(FATAL_ERROR "SDTK_BUILD_TESTS needs SDTK_BUILD_APPS (the tests run the sdtk program)")
endif()
find_package(Catch2 2 REQUIRED)
sdtk_add_test_support()
include(Catch)
add_library(sdtk_catch_main OBJECT catch_main.cpp)
target_link_libraries(sdtk_catch_main PUBLIC Catch2::Catch2)

# sdtk_add_test(<name> DEPS <targets...>): builds tests/<name>/*.cpp into test_<name>.
function(sdtk_add_test name)
  cmake_parse_arguments(T "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.c)
  add_executable(test_${name} ${sources} $<TARGET_OBJECTS:sdtk_catch_main>)
  target_link_libraries(test_${name} PRIVATE Catch2::Catch2 sdtk_warnings ${T_DEPS})
  target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_${name} PRIVATE
    SDTK_SHARED_DIR="${SDTK_SHARED_DIR}" SDTK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SDTK_CLI="$<TARGET_FILE:sdtk>")
  add_dependencies(test_${name} sdtk)
  # --warn NoTests: a ctest entry whose name does not select its test case (a ';' in a
  # TEST_CASE name splits it into two entries) fails instead of passing with no test run.
  if(name STREQUAL "runtime")
    # The fault matrix ([faults]): real-time flights, one at a time (label faults, RUN_SERIAL).
    catch_discover_tests(test_${name} TEST_PREFIX "${name}: " TEST_SPEC "~[faults]" EXTRA_ARGS --warn NoTests
                         PROPERTIES LABELS ${name})
    catch_discover_tests(test_${name} TEST_PREFIX "${name}: " TEST_SPEC "[faults]" EXTRA_ARGS --warn NoTests
                         TEST_LIST test_${name}_faults_TESTS PROPERTIES LABELS faults RUN_SERIAL TRUE TIMEOUT 300)
  else()
    # [heavy]: cases that fly the nonlinear vehicle or a fine-step simulation for minutes under
    # the sanitizers (seconds in Release); also labelled heavy, which CI's ASan step leaves out.
    catch_discover_tests(test_${name} TEST_PREFIX "${name}: " TEST_SPEC "~[heavy]" EXTRA_ARGS --warn NoTests
                         PROPERTIES LABELS ${name})
    catch_discover_tests(test_${name} TEST_PREFIX "${name}: " TEST_SPEC "[heavy]" EXTRA_ARGS --warn NoTests
                         TEST_LIST test_${name}_heavy_TESTS PROPERTIES LABELS ${name})
    file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/${name}_heavy_labels.cmake
         "foreach(t IN LISTS test_${name}_heavy_TESTS)\n"
         "  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${name};heavy\")\n"
         "endforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/${name}_heavy_labels.cmake)
  endif()
  # tests/<name>/labels.cmake, if present, runs in ctest after the discovered tests are defined
  # (their names are in test_<name>_TESTS): extra labels and RUN_SERIAL for real-time flights.
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/labels.cmake)
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/${name}/labels.cmake)
  endif()
endfunction()

# Each tests/<part>/ folder of a built part declares its dependencies in deps.cmake (one
# line: set(TEST_DEPS sdtk::<part> ...)); the glob picks up every .cpp in it.
get_property(built_parts GLOBAL PROPERTY SDTK_BUILT_PARTS)
foreach(dir IN LISTS built_parts ITEMS apps)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/deps.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${dir}/deps.cmake)
    sdtk_add_test(${dir} DEPS ${TEST_DEPS})
  endif()
endforeach()

# The doubling kernel's heap allocations on its bounded stack-storage path: its own executable,
# since it replaces malloc and its kin to count them (forwarding to glibc's); not under a
# sanitizer, which replaces them itself. It includes the kernel's private header.
if(TARGET sdtk::synthesis AND NOT SDTK_SANITIZE)
  add_executable(test_synthesis_allocations synthesis/allocations/test_doubling_allocations.cpp
                                            $<TARGET_OBJECTS:sdtk_catch_main>)
  target_link_libraries(test_synthesis_allocations PRIVATE Catch2::Catch2 sdtk_warnings sdtk::synthesis)
  target_include_directories(test_synthesis_allocations PRIVATE ${PROJECT_SOURCE_DIR}/synthesis/src)
  catch_discover_tests(test_synthesis_allocations TEST_PREFIX "synthesis: " EXTRA_ARGS --warn NoTests
                       PROPERTIES LABELS synthesis)
endif()

add_subdirectory(package)
add_subdirectory(docs)

# No function in the libraries longer than about 120 lines (STANDARDS.md: stages with names),
# counted as clang-tidy's readability-function-size counts them, without a compile database
# (scripts/function_sizes.py, under a second); its self-test checks the scanner.
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter)
add_test(NAME "style: function sizes"
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/function_sizes.py --max 120
                 model synthesis discretize identify runtime lab
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME "style: function sizes self-test"
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/function_sizes.py --self-test)
# Every C and C++ source formatted by .clang-format (clang-format-14, one call over the tree).
add_test(NAME "style: clang-format"
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_format.py
                 model synthesis discretize identify runtime lab apps tests bench fuzz python
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties("style: function sizes" "style: function sizes self-test" "style: clang-format"
                     PROPERTIES LABELS style)
