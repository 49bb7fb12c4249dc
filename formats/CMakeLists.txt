# Protocol Buffers schema library (trace, scene, memory config, report) and the formats library.
set(VOLMEM_PROTOS trace.proto scene.proto memory.proto report.proto)
set(PROTO_SRCS "")
set(PROTO_HDRS "")
foreach(p ${VOLMEM_PROTOS})
  get_filename_component(base ${p} NAME_WE)
  set(src ${CMAKE_CURRENT_BINARY_DIR}/${base}.pb.cc)
  set(hdr ${CMAKE_CURRENT_BINARY_DIR}/${base}.pb.h)
  add_custom_command(
    OUTPUT ${src} ${hdr}
    COMMAND protobuf::protoc --cpp_out=${CMAKE_CURRENT_BINARY_DIR} -I ${CMAKE_CURRENT_SOURCE_DIR}
            ${CMAKE_CURRENT_SOURCE_DIR}/${p}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${p}
    COMMENT "protoc ${p}")
  list(APPEND PROTO_SRCS ${src})
  list(APPEND PROTO_HDRS ${hdr})
endforeach()
add_library(volmem_proto STATIC ${PROTO_SRCS} ${PROTO_HDRS})
target_include_directories(volmem_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(volmem_proto PUBLIC protobuf::libprotobuf)
# generated code is not ours to warn about
target_compile_options(volmem_proto PRIVATE -w)

# python/ reads traces with Debian's python3-protobuf: generate its modules into the build tree
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/python/trace_pb2.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/python
  COMMAND protobuf::protoc --python_out=${CMAKE_CURRENT_BINARY_DIR}/python -I ${CMAKE_CURRENT_SOURCE_DIR}
          ${CMAKE_CURRENT_SOURCE_DIR}/trace.proto ${CMAKE_CURRENT_SOURCE_DIR}/scene.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/trace.proto ${CMAKE_CURRENT_SOURCE_DIR}/scene.proto)
add_custom_target(volmem_python_proto ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/python/trace_pb2.py)

# Debian 12's NIFTIConfig.cmake points at the wrong library directory, so find the library directly.
find_library(NIFTIIO_LIBRARY niftiio REQUIRED)
find_library(ZNZ_LIBRARY znz REQUIRED)
find_path(NIFTI_INCLUDE_DIR nifti1_io.h PATH_SUFFIXES nifti REQUIRED)
# Teem's CMake package in Debian 12 points at its build tree; find the library directly.
find_library(TEEM_LIBRARY teem REQUIRED)
find_path(TEEM_INCLUDE_DIR teem/nrrd.h REQUIRED)

# The formats library; a missing or renamed source fails the configure step.
add_library(volmem_formats STATIC
  # trace container (FORMAT.md): chunked zstd/XXH3 file format, stream codecs, hashes, `tracegen info`
  chunk_format.cpp     # §3, §4, §6 byte layout, §11 chunk places
  trace_codec.cpp      # §5 sub-cube and voxel stream codecs (on trace_wire.h)
  trace_validate.cpp   # §10 frame validation
  trace_writer.cpp     # §12 TraceWriter
  trace_reader.cpp     # §8 TraceReader, §5 INDEX, §6 footer
  trace_recovery.cpp   # §9 forward scan of a trace without a usable index
  trace_model.cpp
  frame_summary.cpp    # §5 FRAME_INFO summary: per-work-unit counts for replay's analytic level
  need_lists.cpp       # §5 Need lists: per-work-unit first touches for replay's sub-cube level (1.2)
  trace_info.cpp
  trace_volume.cpp     # the volume a trace header names, opened again (replay data mode)
  # writer helpers for foreign renderers (trace_builder.h, FORMAT.md §15)
  trace_builder.cpp
  # volumes, images, text configs, JSON, output files
  volume.cpp
  volume_files.cpp
  volume_write.cpp
  procedural.cpp
  image.cpp
  json_io.cpp
  output_file.cpp
  frame_range.cpp
  text_config.cpp
)
target_include_directories(volmem_formats PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(volmem_formats PUBLIC volmem_proto PkgConfig::ZSTD PkgConfig::XXHASH PNG::PNG ZLIB::ZLIB
                      Threads::Threads
                      PRIVATE ${NIFTIIO_LIBRARY} ${ZNZ_LIBRARY} ${TEEM_LIBRARY})
target_include_directories(volmem_formats PRIVATE ${NIFTI_INCLUDE_DIR})
