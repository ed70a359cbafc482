# The sdtk command-line program. Every apps/*.cpp is compiled in; each command group
# registers itself with SDTK_REGISTER_COMMANDS (apps/command_registry.h).
file(GLOB sdtk_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(sdtk ${sdtk_cli_sources})
target_include_directories(sdtk PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
set(sdtk_cli_deps CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
foreach(part IN LISTS SDTK_PARTS)
  if(TARGET sdtk::${part})
    list(APPEND sdtk_cli_deps sdtk::${part})
  endif()
endforeach()
target_link_libraries(sdtk PRIVATE ${sdtk_cli_deps})
