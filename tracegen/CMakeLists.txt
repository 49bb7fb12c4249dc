# volmem_tracegen library and the thin 'tracegen' CLI on top of it.

# The shipped camera paths and transfer presets are embedded in the library, so presets work from any
# working directory; the files under configs/ stay the single source.
file(GLOB TRACEGEN_EMBEDDED CONFIGURE_DEPENDS
     ${CMAKE_SOURCE_DIR}/configs/paths/*.pbtxt ${CMAKE_SOURCE_DIR}/configs/transfer/*.pbtxt)
list(SORT TRACEGEN_EMBEDDED)
set(TRACEGEN_EMBEDDED_BODY "")
foreach(f ${TRACEGEN_EMBEDDED})
  file(READ ${f} text)
  get_filename_component(dir ${f} DIRECTORY)
  get_filename_component(kind ${dir} NAME)
  get_filename_component(name ${f} NAME_WE)
  string(APPEND TRACEGEN_EMBEDDED_BODY "    {\"${kind}\", \"${name}\", R\"volmem_cfg(${text})volmem_cfg\"},\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_configs.inc
     CONTENT "const EmbeddedConfig kEmbeddedConfigs[] = {\n${TRACEGEN_EMBEDDED_BODY}};\n" @ONLY)

set(TRACEGEN_SOURCES
  render_core.cpp
  scene.cpp
  geometry.cpp
  bricked_volume.cpp
  renderer.cpp
  recorder.cpp
  export.cpp            # interop: trace export (export.h)
)
add_library(volmem_tracegen STATIC ${TRACEGEN_SOURCES})
target_include_directories(volmem_tracegen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(volmem_tracegen PUBLIC volmem_formats Threads::Threads)

add_executable(tracegen main.cpp record_cmd.cpp render_cmd.cpp info_cmd.cpp export_cmd.cpp scene_options.cpp)
target_link_libraries(tracegen PRIVATE volmem_tracegen CLI11::CLI11)
