# Google Benchmark targets: build with the default configuration, run e.g. build/bin/bench_replay.
# One bench_<module>.cpp per module; a missing one fails the configure step.
foreach(b tracegen replay formats)
  add_executable(bench_${b} bench_${b}.cpp)
  target_link_libraries(bench_${b} PRIVATE volmem_${b} volmem_tracegen benchmark::benchmark)
endforeach()
