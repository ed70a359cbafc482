# The Cyclone DDS runtime: message types (idlc), the RAII DDS layer, the controller and
# plant nodes, the flight file, the step log, the benchmark's process and statistics
# machinery. It flies controller files: above model only (the lab's designs are in lab/).
sdtk_part_packages(runtime "CycloneDDS 0.10" Threads)
idlc_generate(TARGET sdtk_runtime_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/sdtk_messages.idl
              DEFAULT_EXTENSIBILITY final)
set(runtime_deps sdtk::model CycloneDDS::ddsc Eigen3::Eigen fmt::fmt
    nlohmann_json::nlohmann_json Threads::Threads)
# The generated .c is compiled into the library (PRIVATE, and build-only: its interface sources
# must not be compiled again by every consumer); the generated header is public and installed
# beside messages.h, which includes it.
sdtk_add_part(runtime DEPS ${runtime_deps} PRIVATE_DEPS $<BUILD_INTERFACE:sdtk_runtime_idl>)
target_include_directories(sdtk_runtime PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
# The scalar flop baseline of `bench runtime` must stay scalar under either compiler.
set_source_files_properties(src/scalar_flops.cpp PROPERTIES COMPILE_OPTIONS
  "$<IF:$<CXX_COMPILER_ID:Clang>,-fno-vectorize;-fno-slp-vectorize,-fno-tree-vectorize>")
if(SDTK_INSTALL)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/sdtk_messages.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/sdtk/runtime)
endif()
