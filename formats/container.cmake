# Trace container: chunked zstd/XXH3 file format, stream codecs, hashes, `tracegen info` description.
target_sources(volmem_formats PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/trace_io.cpp
  ${CMAKE_CURRENT_LIST_DIR}/trace_model.cpp
  ${CMAKE_CURRENT_LIST_DIR}/trace_info.cpp
)
