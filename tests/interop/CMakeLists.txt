# Interop: the writer API for other renderers, the exporter, the Python reader and the round trips
# through them (tracegen -> export -> write_trace -> replay).
volmem_gtest(test_trace_builder LABEL interop SOURCES test_trace_builder.cpp LIBS volmem_formats)
# the exporter is part of volmem_tracegen (tracegen/export.cpp) once that library lists it
get_target_property(VOLMEM_TRACEGEN_SOURCES volmem_tracegen SOURCES)
if("export.cpp" IN_LIST VOLMEM_TRACEGEN_SOURCES)
  volmem_gtest(test_export LABEL interop SOURCES test_export.cpp LIBS volmem_tracegen PkgConfig::XXHASH)
endif()

# Python reader tests and the end-to-end round trips: run by Debian's python3 (the reader needs its
# python3-protobuf, python3-zstandard and python3-numpy), against the binaries of this build.
add_test(NAME interop_python
         COMMAND /usr/bin/python3 -m unittest discover -s ${CMAKE_SOURCE_DIR}/python/tests -t ${CMAKE_SOURCE_DIR}/python -v)
set_tests_properties(interop_python PROPERTIES
  LABELS interop TIMEOUT 600
  ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/python;VOLMEM_PB_DIR=${CMAKE_BINARY_DIR}/formats/python;VOLMEM_TRACEGEN=$<TARGET_FILE:tracegen>;VOLMEM_REPLAY=$<TARGET_FILE:replay>;VOLMEM_WRITE_TRACE=$<TARGET_FILE:write_trace>;VOLMEM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
