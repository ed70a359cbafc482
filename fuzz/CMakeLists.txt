# libFuzzer harnesses, one per reader of user files (fuzz_<name>.cpp, docs/testing.md).
#
# SDTK_BUILD_FUZZ=ON (clang 14, with SDTK_SANITIZE=address,undefined): fuzz_<name> programs
# linked with -fsanitize=fuzzer, the parts instrumented for coverage (cmake/SdtkPart.cmake);
# scripts/fuzz runs them. Otherwise (any compiler, with the tests): replay_<name> programs,
# the same harness under a plain main (replay_main.cpp). Either way ctest replays each
# harness's seeds (fuzz/corpus/<name>/ and the examples/ files listed below), and with them
# every input that once was a finding, as "fuzz: replay <name>".
#
# A harness links the parts its sdtk includes name; it is left out when one is not built.
if(SDTK_BUILD_FUZZ AND NOT SDTK_SANITIZE MATCHES "address")
  message(FATAL_ERROR "SDTK_BUILD_FUZZ needs clang and -DSDTK_SANITIZE=address,undefined (scripts/fuzz)")
endif()
get_property(built_parts GLOBAL PROPERTY SDTK_BUILT_PARTS)
file(GLOB harnesses CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)

# Seeds from examples/ per harness (configure time copies into the build tree: libFuzzer
# takes folders, and the checked-in corpus keeps only files written for it).
set(seeds_plant plant.yaml)
set(seeds_generalized_plant h2_plant.yaml)
set(seeds_riccati_problem riccati_problem.yaml)
set(seeds_controller controller.yaml)
set(seeds_model qball_x4.yaml)
set(seeds_yaml_matrices weights.yaml noise.yaml)
set(seeds_log motor_log.csv)
set(seeds_csv_table motor_log.csv)
set(seeds_log_spec motor_log.yaml)
set(seeds_runtime_config runtime.yaml)

set(SDTK_FUZZ_HARNESSES "" CACHE INTERNAL "the harnesses built (scripts/fuzz)")
set(names "")
foreach(src IN LISTS harnesses)
  get_filename_component(stem ${src} NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" name ${stem})
  file(STRINGS ${src} includes REGEX "^#include \"sdtk/[a-z_]+/")
  # The parts come from the includes: an edited harness re-runs the configure (session 11: a
  # harness that gained a lab include failed to compile in an existing build tree).
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${src})
  set(parts "")
  set(usable TRUE)
  foreach(line IN LISTS includes)
    string(REGEX MATCH "sdtk/([a-z_]+)/" _ "${line}")
    if(NOT CMAKE_MATCH_1 IN_LIST built_parts)
      set(usable FALSE)
    endif()
    list(APPEND parts sdtk::${CMAKE_MATCH_1})
  endforeach()
  if(NOT usable)
    continue()
  endif()
  list(APPEND names ${name})
  set(seed_dir ${CMAKE_CURRENT_BINARY_DIR}/seeds/${name})
  file(MAKE_DIRECTORY ${seed_dir})
  foreach(example IN LISTS seeds_${name})
    file(COPY ${PROJECT_SOURCE_DIR}/examples/${example} DESTINATION ${seed_dir})
  endforeach()
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(SDTK_BUILD_FUZZ)
    set(target fuzz_${name})
    add_executable(${target} ${src})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    # -runs=0: each input once, no mutation.
    set(replay_args -runs=0 ${corpus} ${seed_dir})
  else()
    set(target replay_${name})
    add_executable(${target} ${src} replay_main.cpp)
    set(replay_args ${corpus} ${seed_dir})
  endif()
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE sdtk_warnings ${parts})
  if(SDTK_BUILD_TESTS)
    add_test(NAME "fuzz: replay ${name}" COMMAND ${target} ${replay_args})
    set_tests_properties("fuzz: replay ${name}" PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endforeach()
set(SDTK_FUZZ_HARNESSES "${names}" CACHE INTERNAL "the harnesses built (scripts/fuzz)")
