# Read by ctest after the Catch2 tests are discovered (tests/CMakeLists.txt): the longest
# tests get a COST, so that `ctest -j` starts them first and spreads them over the cores
# instead of leaving one running alone at the end. A fresh clone has no timings of its
# own yet (ctest keeps them in the build folder); these are the ten slowest of a release
# run, matched by a part of their names, so a renamed test only loses its head start.
# (A name holding ";" comes split in bvhlab_tests_TESTS: no part below may hold one, nor
# match such a name.)
set(_bvhlab_long_tests
    "10^6 triangles" "a valid tree for a million triangles" "deterministic across thread counts and runs"
    "watertight-edge corpus" "lbvh:split: valid" "mutated mesh files" "traversal equals brute force"
    "every registered layout" "converted in parallel" "treelet never increases")
# A test that compares two timings of its own runs alone: started beside the long
# multi-threaded ones, the advise test's prediction (timed while another core built a
# 10^6-triangle tree) missed its measurement by 31% on a fresh clone.
set(_bvhlab_timing_tests "predicted total within")
foreach(_test IN LISTS bvhlab_tests_TESTS)
  foreach(_part IN LISTS _bvhlab_timing_tests)
    string(FIND "${_test}" "${_part}" _at)
    if(NOT _at EQUAL -1)
      set_tests_properties("${_test}" PROPERTIES RUN_SERIAL TRUE)
    endif()
  endforeach()
  foreach(_part IN LISTS _bvhlab_long_tests)
    string(FIND "${_test}" "${_part}" _at)
    if(NOT _at EQUAL -1)
      set_tests_properties("${_test}" PROPERTIES COST 100)
    endif()
  endforeach()
endforeach()
