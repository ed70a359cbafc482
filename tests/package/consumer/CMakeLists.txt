# A project outside sdtk that uses the installed package, as a user's flight stack would.
cmake_minimum_required(VERSION 3.25)
project(sdtk_consumer LANGUAGES CXX)
find_package(sdtk 0.1 REQUIRED COMPONENTS synthesis discretize)
# Only what was asked for is loaded: identify (Ceres) and runtime (Cyclone DDS) are not.
foreach(unwanted IN ITEMS identify runtime)
  if(TARGET sdtk::${unwanted})
    message(FATAL_ERROR "find_package(sdtk COMPONENTS synthesis discretize) also defined sdtk::${unwanted}")
  endif()
endforeach()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE sdtk::discretize)
