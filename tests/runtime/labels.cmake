# Included by ctest after the discovery of test_runtime's cases (tests/CMakeLists.txt): the
# real-time flights of the security and injection tests run alone (RUN_SERIAL, so that the
# timing of other suites does not disturb them, nor theirs others) under the label `security`.
# The runtime benchmark's test runs alone too: its flop-rate measurement and cyclictest load a
# CPU, and a real-time flight beside it (seen: the delayed/dropped-measurement fault test) was
# starved until the vehicle flipped.
# Every other real-time flight of the suite runs alone too: two flights side by side on the
# two cores of CI (or one beside a CPU-heavy test) were seen to miss their timing.
foreach(t IN LISTS test_runtime_TESTS)
  if(t MATCHES "^runtime: ?(security|injection):")
    set_tests_properties("${t}" PROPERTIES LABELS "runtime;security" RUN_SERIAL TRUE)
  else()
    set_tests_properties("${t}" PROPERTIES RUN_SERIAL TRUE)
  endif()
endforeach()
