# Reference simulator (a literal, cycle-by-cycle implementation of replay/MODEL.md) and the tests that
# compare the fast replay engine against it (label "replay").
add_library(volmem_reference_sim STATIC reference_sim.cpp synthetic_scene.cpp)
target_include_directories(volmem_reference_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volmem_reference_sim PUBLIC volmem_formats)

volmem_gtest(reference_sim_test LABEL replay SOURCES reference_sim_test.cpp
             LIBS volmem_reference_sim volmem_formats)
volmem_gtest(reference_vs_engine_test LABEL replay SOURCES reference_vs_engine_test.cpp
             LIBS volmem_reference_sim volmem_replay volmem_formats)
