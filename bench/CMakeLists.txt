# Google Benchmark targets: build with the default configuration, run e.g. build/bin/bench_replay.
# Each module adds its benchmark source here.
foreach(b tracegen replay formats)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_${b}.cpp)
    add_executable(bench_${b} bench_${b}.cpp)
    target_link_libraries(bench_${b} PRIVATE volmem_${b} volmem_tracegen benchmark::benchmark)
  endif()
endforeach()
