# cmake -DBUILD_DIR=... -DCONSUMER_DIR=... -DWORK_DIR=... -DGENERATOR=... [-DPYTHON=...] -P run_consumer.cmake
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  message("${what}:\n${out}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (exit ${rc})")
  endif()
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
run("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(f include/sdtk/discretize/c2d.h include/sdtk/runtime/sdtk_messages.h lib/cmake/sdtk/sdtkConfig.cmake
          lib/cmake/sdtk/sdtkConfigVersion.cmake bin/sdtk)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
# The consumer must not see the build tree: only the prefix is on its search path.
run("configure consumer" ${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
run("build consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run("run consumer" ${WORK_DIR}/build/consumer)
run("installed sdtk program" ${prefix}/bin/sdtk --version)
# A component that is not in the package is refused by find_package, with the reason.
file(WRITE ${WORK_DIR}/bad/CMakeLists.txt
     "cmake_minimum_required(VERSION 3.25)\nproject(bad LANGUAGES CXX)\nfind_package(sdtk REQUIRED COMPONENTS nonexistent)\n")
execute_process(COMMAND ${CMAKE_COMMAND} -S ${WORK_DIR}/bad -B ${WORK_DIR}/bad/build -G ${GENERATOR}
                -DCMAKE_PREFIX_PATH=${prefix} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc EQUAL 0 OR NOT out MATCHES "component 'nonexistent' is not in this installation")
  message(FATAL_ERROR "find_package(sdtk COMPONENTS nonexistent) was not refused as expected:\n${out}")
endif()
if(PYTHON)
  file(GLOB_RECURSE modules ${prefix}/*.py)
  list(FILTER modules INCLUDE REGEX "/sdtk/__init__\\.py$")
  if(NOT modules)
    message(FATAL_ERROR "the Python module is not installed under ${prefix}")
  endif()
  list(GET modules 0 init)
  get_filename_component(package_dir ${init} DIRECTORY)
  get_filename_component(site_dir ${package_dir} DIRECTORY)
  run("installed Python module" ${CMAKE_COMMAND} -E env PYTHONPATH=${site_dir} ${PYTHON} -c
      "import sdtk, numpy as np; s = sdtk.dlqr([[1, 1], [0, 1]], [[0], [1]], np.eye(2), 1.0); print(sdtk.__file__, s.K)")
endif()
file(REMOVE_RECURSE ${WORK_DIR})
