# volmem_analysis library and the thin 'analysis' CLI on top of it: the library takes option structs,
# the *_cmd.cpp files (one per subcommand, tabled in main.cpp) parse the flags.
set(ANALYSIS_SOURCES
  compare.cpp
  format_util.cpp
  json_writer.cpp
  bank_bound.cpp
  bank_bound_format.cpp
  replay_inputs.cpp
  sweep.cpp
  sweep_plot.cpp
  sram.cpp
  plot.cpp
  report.cpp
  profile.cpp
  fidelity.cpp
)
add_library(volmem_analysis STATIC ${ANALYSIS_SOURCES})
target_include_directories(volmem_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volmem_analysis PUBLIC volmem_formats volmem_replay Threads::Threads)

add_executable(analysis
  main.cpp
  commands.cpp
  compare_cmd.cpp
  sweep_cmd.cpp
  bank_bound_cmd.cpp
  sram_cmd.cpp
  report_cmd.cpp
  profile_cmd.cpp
  fidelity_cmd.cpp
)
target_link_libraries(analysis PRIVATE volmem_analysis CLI11::CLI11)
