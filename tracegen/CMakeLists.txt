# volmem_tracegen library and the thin 'tracegen' CLI on top of it.

# The shipped camera paths, transfer presets and memory presets are embedded in the library, so a
# preset name works from any working directory, in the build tree and after `cmake --install` alike;
# the files under configs/ stay the single source (also installed to share/volmem/configs for reading).
file(GLOB TRACEGEN_EMBEDDED CONFIGURE_DEPENDS
     ${CMAKE_SOURCE_DIR}/configs/paths/*.pbtxt ${CMAKE_SOURCE_DIR}/configs/transfer/*.pbtxt
     ${CMAKE_SOURCE_DIR}/configs/memory/*.pbtxt)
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
  render_kernel_baseline.cpp
  render_kernel_avx2.cpp
  render_kernel_avx512.cpp
)
# The batch shader (render_kernel.h): one source per instruction-set path, chosen at run time. No path
# may contract a*b+c into an FMA (-ffp-contract=off for volmem_tracegen and its users): the image must be bit-identical
# across paths. -fno-math-errno (sqrtf without the errno branch) and -fno-trapping-math (compares may be
# if-converted into selects) let the loops vectorise; neither changes a value.
set_source_files_properties(render_kernel_baseline.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  set_source_files_properties(render_kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-fno-math-errno;-fno-trapping-math")
  set_source_files_properties(render_kernel_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx2;-fno-math-errno;-fno-trapping-math")
else()
  set_source_files_properties(render_kernel_avx2.cpp render_kernel_avx512.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
endif()
add_library(volmem_tracegen STATIC ${TRACEGEN_SOURCES})
target_include_directories(volmem_tracegen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(volmem_tracegen PUBLIC volmem_formats Threads::Threads)
# render_core.h's shade_sample is compiled into every user (replay's data mode): it must round as the
# batch kernels do on every machine, so no user may contract a*b+c into an FMA either.
target_compile_options(volmem_tracegen PUBLIC -ffp-contract=off)

add_executable(tracegen main.cpp record_cmd.cpp render_cmd.cpp info_cmd.cpp export_cmd.cpp scene_options.cpp)
target_link_libraries(tracegen PRIVATE volmem_tracegen CLI11::CLI11)
