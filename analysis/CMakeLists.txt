# volmem_analysis library and the thin 'analysis' CLI on top of it.
set(ANALYSIS_SOURCES
  commands.cpp
  compare.cpp
  format_util.cpp
  bank_bound.cpp
  sweep.cpp
  sram.cpp
  plot.cpp
  report.cpp
  profile.cpp
  fidelity.cpp
)
add_library(volmem_analysis STATIC ${ANALYSIS_SOURCES})
target_include_directories(volmem_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volmem_analysis PUBLIC volmem_formats volmem_replay CLI11::CLI11 Threads::Threads)

add_executable(analysis main.cpp)
target_link_libraries(analysis PRIVATE volmem_analysis CLI11::CLI11)
