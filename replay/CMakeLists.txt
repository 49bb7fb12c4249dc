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
# The shipped memory presets' names, for help texts and "did you mean" (configs/memory stays the source).
file(GLOB VOLMEM_MEMORY_PRESET_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/configs/memory/*.pbtxt)
set(VOLMEM_MEMORY_PRESET_NAMES "")
foreach(f ${VOLMEM_MEMORY_PRESET_FILES})
  get_filename_component(name ${f} NAME_WE)
  list(APPEND VOLMEM_MEMORY_PRESET_NAMES ${name})
endforeach()
list(SORT VOLMEM_MEMORY_PRESET_NAMES)
list(JOIN VOLMEM_MEMORY_PRESET_NAMES "," VOLMEM_MEMORY_PRESETS)
set_source_files_properties(config.cpp PROPERTIES COMPILE_DEFINITIONS "VOLMEM_MEMORY_PRESETS=\"${VOLMEM_MEMORY_PRESETS}\"")
target_link_libraries(volmem_replay PUBLIC volmem_formats volmem_tracegen Threads::Threads)

add_executable(replay main.cpp)
target_link_libraries(replay PRIVATE volmem_replay CLI11::CLI11)
