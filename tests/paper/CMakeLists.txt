# scripts/paper.sh (docs/paper.md's table) on a 32^3 volume: every claim row comes out with a figure
# per view, so the script that regenerates the shipped table cannot rot. Not under the sanitizers
# (it only drives the tools the other tests already cover there).
add_test(NAME paper_script_small
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/paper_script_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(paper_script_small PROPERTIES LABELS "analysis;nosan" TIMEOUT 600)
