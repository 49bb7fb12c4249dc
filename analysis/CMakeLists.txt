# volmem_analysis library and the thin 'analysis' CLI on top of it.
set(ANALYSIS_SOURCES
  analysis_placeholder.cpp
)
add_library(volmem_analysis STATIC ${ANALYSIS_SOURCES})
target_include_directories(volmem_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volmem_analysis PUBLIC volmem_formats volmem_replay)

add_executable(analysis main.cpp)
target_link_libraries(analysis PRIVATE volmem_analysis CLI11::CLI11)
