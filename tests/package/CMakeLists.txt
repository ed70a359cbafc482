# The installed package as a user sees it (run_consumer.cmake): install this build into a
# temporary prefix, build tests/package/consumer against it with find_package(sdtk COMPONENTS
# synthesis discretize), run it, and import the installed Python module. A second test
# configures a project that includes sdtk with add_subdirectory (configure only: it would
# otherwise compile sdtk a second time).
add_test(NAME "package: install and find_package"
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work -DGENERATOR=${CMAKE_GENERATOR}
                 -DPYTHON=$<IF:$<BOOL:${SDTK_BUILD_PYTHON}>,${Python3_EXECUTABLE},>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
add_test(NAME "package: add_subdirectory"
         COMMAND ${CMAKE_COMMAND} -DSDTK_SOURCE=${PROJECT_SOURCE_DIR} -DSHARED_DIR=${SDTK_SHARED_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/subdirectory_work -DGENERATOR=${CMAKE_GENERATOR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_subdirectory.cmake)
set_tests_properties("package: install and find_package" "package: add_subdirectory" PROPERTIES LABELS package)
