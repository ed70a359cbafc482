# Benchmark programs: bench/<name>.cpp -> bench_<name>, each declaring its links in
# bench/<name>.cmake (set(BENCH_DEPS ...)) when it needs more than the sdtk parts.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src IN LISTS bench_sources)
  get_filename_component(name ${src} NAME_WE)
  set(BENCH_DEPS "")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${name}.cmake)
  endif()
  add_executable(bench_${name} ${src})
  target_link_libraries(bench_${name} PRIVATE benchmark::benchmark fmt::fmt ${BENCH_DEPS})
  target_compile_definitions(bench_${name} PRIVATE SDTK_SHARED_DIR="${SDTK_SHARED_DIR}")
endforeach()
