# Every marked command block of README.md and docs/*.md runs (run_doc_commands.py), one ctest
# entry per file, so the documentation cannot drift from the program.
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter)
file(GLOB doc_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/*.md)
foreach(doc IN LISTS doc_files)
  file(RELATIVE_PATH name ${PROJECT_SOURCE_DIR} ${doc})
  file(STRINGS ${doc} marked REGEX "^<!-- doc-test")
  if(NOT marked)
    continue()
  endif()
  add_test(NAME "docs: ${name}"
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_doc_commands.py --source ${PROJECT_SOURCE_DIR}
                   --shared ${SDTK_SHARED_DIR} --bin $<TARGET_FILE_DIR:sdtk> --build ${PROJECT_BINARY_DIR}
                   --python-path ${PROJECT_BINARY_DIR}/python --python ${Python3_EXECUTABLE}
                   --scratch ${CMAKE_CURRENT_BINARY_DIR}/scratch ${doc})
  # The pages fly `sdtk run demo` and the nodes on the default DDS domain and partition; the
  # runner gives each page's run a loopback port range of its own (by its process id), so
  # neither another page nor another checkout's suite on this host is met. Serial all the same:
  # their real-time flights (the demos, the security session, the short soak) were seen to miss
  # their timing beside another flight or a CPU-heavy test on two cores (tests/runtime/labels.cmake).
  # A page that imports the Python module is also labelled python: the sanitizer builds have no
  # module (scripts/test --sanitize leaves the python label out).
  file(STRINGS ${doc} imports REGEX "import sdtk")
  set(labels docs)
  if(imports)
    list(APPEND labels python)
  endif()
  set_tests_properties("docs: ${name}" PROPERTIES LABELS "${labels}" TIMEOUT 900 RUN_SERIAL TRUE)
endforeach()
add_test(NAME "docs: marker parser" COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_doc_commands.py --self-test)
set_tests_properties("docs: marker parser" PROPERTIES LABELS docs)
# No ```sh block of the pages escapes the test unmarked (run, written to a file or skipped with
# its reason), but for the project's own scripts (scripts/test runs this suite).
add_test(NAME "docs: every command block is marked"
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_doc_commands.py --check-marked
                 --source ${PROJECT_SOURCE_DIR} ${doc_files})
set_tests_properties("docs: every command block is marked" PROPERTIES LABELS docs)
# The headers cite docs/references.md by key, thesis equations as [Thesis, (5.81)].
add_test(NAME "docs: citations" COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_citations.py
         --source ${PROJECT_SOURCE_DIR})
set_tests_properties("docs: citations" PROPERTIES LABELS docs)
# examples/flight/ is what `sdtk run demo --save-flight` composes now (a short lockstep flight
# on the runner's private DDS ports; serial as every flight of the suite).
add_test(NAME "docs: examples/flight is what sdtk run demo --save-flight writes"
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_flight_example.py --sdtk $<TARGET_FILE:sdtk>
                 --example ${PROJECT_SOURCE_DIR}/examples/flight/flight.yaml
                 --scratch ${CMAKE_CURRENT_BINARY_DIR}/scratch/flight_example)
set_tests_properties("docs: examples/flight is what sdtk run demo --save-flight writes"
                     PROPERTIES LABELS docs TIMEOUT 300 RUN_SERIAL TRUE)
