# analysis: compare exit statuses and tolerances, sweep resume / emit-jobs / collect, bank-bound
# against a brute force, SRAM formula values and minimum.
volmem_gtest(analysis_test LABEL analysis
  SOURCES compare_test.cpp sweep_test.cpp bank_bound_test.cpp sram_test.cpp
  LIBS volmem_analysis)
target_compile_definitions(analysis_test PRIVATE ANALYSIS_BIN="$<TARGET_FILE:analysis>")
add_dependencies(analysis_test analysis)

# The worked CI example of docs/ci-example.md, on the committed trace and baseline report.
add_test(NAME analysis_ci_example
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/ci_example_test.sh $<TARGET_FILE_DIR:analysis> ${CMAKE_SOURCE_DIR})
set_tests_properties(analysis_ci_example PROPERTIES LABELS analysis TIMEOUT 120)

# bank-bound against replay: the worst view's trace replays hazard-free at each criterion's bound
# and with hazards at half the two-banks bound.
volmem_gtest(analysis_bank_bound_replay_test LABEL analysis
  SOURCES bank_bound_replay_test.cpp
  LIBS volmem_analysis volmem_reference_sim volmem_replay volmem_formats)
