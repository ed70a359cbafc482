# The Python module `sdtk` (docs/python.md): the compiled extension sdtk._sdtk (pybind11) and
# the pure-Python package around it, assembled in <build>/python/sdtk so that
# PYTHONPATH=<build>/python imports it; installed into SDTK_PYTHON_INSTALL_DIR.
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE numpy_missing OUTPUT_QUIET ERROR_QUIET)
if(numpy_missing)
  message(FATAL_ERROR "${Python3_EXECUTABLE} cannot import numpy (Debian: python3-numpy; or -DPython3_EXECUTABLE=...)")
endif()
set(SDTK_PYTHON_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages CACHE PATH
    "where `sdtk/` is installed, relative to the prefix (Debian's dist-packages by default)")

set(package_dir ${PROJECT_BINARY_DIR}/python/sdtk)
file(GLOB binding_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no link-time optimization (minutes of link time for a thin binding layer).
pybind11_add_module(sdtk_python MODULE NO_EXTRAS ${binding_sources})
set(python_parts "")
get_property(built_parts GLOBAL PROPERTY SDTK_BUILT_PARTS)
foreach(part IN ITEMS model synthesis discretize identify runtime lab)
  if(part IN_LIST built_parts)
    list(APPEND python_parts sdtk::${part})
  endif()
endforeach()
target_link_libraries(sdtk_python PRIVATE ${python_parts} sdtk_warnings)
target_compile_definitions(sdtk_python PRIVATE SDTK_PYTHON_WITH_IDENTIFY=$<BOOL:${SDTK_BUILD_IDENTIFY}>
                                               SDTK_PYTHON_WITH_RUNTIME=$<BOOL:${SDTK_BUILD_RUNTIME}>)
set_target_properties(sdtk_python PROPERTIES OUTPUT_NAME _sdtk LIBRARY_OUTPUT_DIRECTORY ${package_dir})

file(GLOB package_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sdtk/*.py)
foreach(f IN LISTS package_files)
  get_filename_component(fname ${f} NAME)
  configure_file(${f} ${package_dir}/${fname} COPYONLY)
endforeach()

if(SDTK_INSTALL)
  install(FILES ${package_files} DESTINATION ${SDTK_PYTHON_INSTALL_DIR}/sdtk)
  install(TARGETS sdtk_python LIBRARY DESTINATION ${SDTK_PYTHON_INSTALL_DIR}/sdtk)
endif()

if(SDTK_BUILD_TESTS)
  # One ctest entry per test file; pytest's exit 5 (nothing collected) fails like any other.
  file(GLOB test_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(t IN LISTS test_files)
    get_filename_component(tname ${t} NAME_WE)
    add_test(NAME "python: ${tname}"
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties("python: ${tname}" PROPERTIES LABELS python
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SDTK_SHARED_DIR=${SDTK_SHARED_DIR};SDTK_SOURCE_DIR=${PROJECT_SOURCE_DIR};SDTK_CLI=$<TARGET_FILE:sdtk>;MPLBACKEND=Agg")
  endforeach()
endif()
