# volmem_replay library and the thin 'replay' CLI on top of it.
set(REPLAY_SOURCES
  analytic.cpp
  config.cpp
  engine.cpp
  prefetch_geometric.cpp
  prefetch_oracle.cpp
  rdram_fixed.cpp
  rdram_rowbuffer.cpp
  registry.cpp
  replay.cpp
  report_text.cpp
)
add_library(volmem_replay STATIC ${REPLAY_SOURCES})
target_include_directories(volmem_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volmem_replay PUBLIC volmem_formats volmem_tracegen Threads::Threads)

add_executable(replay main.cpp)
target_link_libraries(replay PRIVATE volmem_replay CLI11::CLI11)
