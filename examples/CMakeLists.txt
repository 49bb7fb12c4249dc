# Worked examples of the public APIs. write_trace: a foreign renderer's sample list -> a volmem trace.
add_executable(write_trace write_trace.cpp)
target_link_libraries(write_trace PRIVATE volmem_formats CLI11::CLI11)
