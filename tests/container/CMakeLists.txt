# Trace container tests (label "container"): round trip, seeking, selective decoding, temp files,
# version rules, truncation/flip/impossible-value errors, randomized mutations, `info`.
volmem_gtest(container_test LABEL container SOURCES container_test.cpp LIBS volmem_formats)
volmem_gtest(container_corruption_test LABEL container SOURCES corruption_test.cpp
             LIBS volmem_formats CLI11::CLI11)
