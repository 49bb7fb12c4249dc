# volmem_tracegen library and the thin 'tracegen' CLI on top of it.
set(TRACEGEN_SOURCES
  render_core.cpp
)
add_library(volmem_tracegen STATIC ${TRACEGEN_SOURCES})
target_include_directories(volmem_tracegen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volmem_tracegen PUBLIC volmem_formats)

add_executable(tracegen main.cpp)
target_link_libraries(tracegen PRIVATE volmem_tracegen CLI11::CLI11)
