# sdtk_add_part(<name> DEPS <targets...>): the library of one part, built from
# <name>/src/*.cpp (and *.c) with public headers in <name>/include/sdtk/<name>/,
# exported as sdtk::<name>.
function(sdtk_add_part name)
  cmake_parse_arguments(PART "" "" "DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS
       ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
  add_library(sdtk_${name} STATIC ${sources})
  add_library(sdtk::${name} ALIAS sdtk_${name})
  target_include_directories(sdtk_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(sdtk_${name} PUBLIC ${PART_DEPS} PRIVATE ${PART_PRIVATE_DEPS})
endfunction()
