# The extremes suite (issue 7): numerical stability at the extremes and robustness under bad input.
# Every test carries the label "extremes"; the slow ones "large" instead (opt-in, -DVOLMEM_LARGE_TESTS=ON,
# see README.md).
# Tests that drive the real CLIs find them through compile definitions naming the built executables.
set(EXTREMES_LIBS volmem_analysis volmem_replay volmem_tracegen volmem_formats)
function(extremes_test name)
  cmake_parse_arguments(E "" "TIMEOUT" "SOURCES;EXTRA_LABELS" ${ARGN})
  if(NOT E_TIMEOUT)
    set(E_TIMEOUT 300)
  endif()
  volmem_gtest(${name} LABEL extremes SOURCES ${E_SOURCES} LIBS ${EXTREMES_LIBS} EXTRA_LABELS ${E_EXTRA_LABELS}
               TIMEOUT ${E_TIMEOUT})
  if(NOT TARGET ${name})  # an opt-in test that this configuration does not build
    return()
  endif()
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE VOLMEM_TRACEGEN_BIN="$<TARGET_FILE:tracegen>"
                             VOLMEM_REPLAY_BIN="$<TARGET_FILE:replay>" VOLMEM_ANALYSIS_BIN="$<TARGET_FILE:analysis>")
  add_dependencies(${name} tracegen replay analysis)
endfunction()

extremes_test(extremes_geometry_test SOURCES geometry_test.cpp)
extremes_test(extremes_size_test SOURCES size_test.cpp)
# The opt-in part of the size extremes (README.md): 4096x4096 image, whole 2048^3 view, 2048^3 replay.
extremes_test(extremes_size_large_test SOURCES size_large_test.cpp EXTRA_LABELS large TIMEOUT 1200)
extremes_test(extremes_shading_test SOURCES shading_test.cpp)
extremes_test(extremes_memory_test SOURCES memory_test.cpp)
extremes_test(extremes_determinism_test SOURCES determinism_test.cpp)
extremes_test(extremes_bad_input_test SOURCES bad_input_test.cpp)
extremes_test(extremes_cli_errors_test SOURCES cli_errors_test.cpp)
extremes_test(extremes_mutation_test SOURCES mutation_test.cpp)
extremes_test(extremes_interrupted_test SOURCES interrupted_test.cpp)
