# Interop: the writer API for other renderers, the exporter, the Python reader and the round trips
# through them (tracegen -> export -> write_trace -> replay).
volmem_gtest(interop_trace_builder_test LABEL interop SOURCES trace_builder_test.cpp LIBS volmem_formats)
volmem_gtest(interop_export_test LABEL interop SOURCES export_test.cpp LIBS volmem_tracegen PkgConfig::XXHASH)

# Python reader tests and the end-to-end round trips: run by Debian's python3 (the reader needs its
# python3-protobuf, python3-zstandard and python3-numpy), against the binaries of this build.
add_test(NAME interop_python
         COMMAND /usr/bin/python3 -m unittest discover -s ${CMAKE_SOURCE_DIR}/python/tests -t ${CMAKE_SOURCE_DIR}/python -v)
set_tests_properties(interop_python PROPERTIES
  LABELS interop TIMEOUT 600
  ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/python;VOLMEM_TRACEGEN=$<TARGET_FILE:tracegen>;VOLMEM_REPLAY=$<TARGET_FILE:replay>;VOLMEM_WRITE_TRACE=$<TARGET_FILE:write_trace>;VOLMEM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
# The packaged protobuf modules (python/volmem_trace/_pb) are what formats/*.proto generate today.
add_test(NAME interop_python_pb_fresh
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/python/generate_pb.py --protoc $<TARGET_FILE:protobuf::protoc> --check)
set_tests_properties(interop_python_pb_fresh PROPERTIES LABELS interop TIMEOUT 60)
# pip install ./python into a venv (offline), import without sys.path edits, the reader tests against it
add_test(NAME interop_python_install
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/python_install_test.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(interop_python_install PROPERTIES
  LABELS interop TIMEOUT 900
  ENVIRONMENT "VOLMEM_TRACEGEN=$<TARGET_FILE:tracegen>;VOLMEM_REPLAY=$<TARGET_FILE:replay>;VOLMEM_WRITE_TRACE=$<TARGET_FILE:write_trace>;VOLMEM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
