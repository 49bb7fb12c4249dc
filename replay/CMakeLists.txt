# volmem_replay library and the thin 'replay' CLI on top of it.
set(REPLAY_SOURCES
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
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/analytic.cpp)
  list(APPEND REPLAY_SOURCES analytic.cpp)
  set(VOLMEM_HAVE_ANALYTIC ON)
endif()
add_library(volmem_replay STATIC ${REPLAY_SOURCES})
target_include_directories(volmem_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volmem_replay PUBLIC volmem_formats volmem_tracegen Threads::Threads)
if(VOLMEM_HAVE_ANALYTIC)
  target_compile_definitions(volmem_replay PRIVATE VOLMEM_HAVE_ANALYTIC=1)
endif()

add_executable(replay main.cpp)
target_link_libraries(replay PRIVATE volmem_replay CLI11::CLI11)
