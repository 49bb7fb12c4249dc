# Trace container tests (label "container"): round trip, seeking, selective decoding, temp files,
# version rules, truncation/flip/impossible-value errors, randomized mutations, `info`.
volmem_gtest(test_container LABEL container SOURCES test_container.cpp LIBS volmem_formats)
volmem_gtest(test_container_corruption LABEL container SOURCES test_corruption.cpp
             LIBS volmem_formats CLI11::CLI11)
