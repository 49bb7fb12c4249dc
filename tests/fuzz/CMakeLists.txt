# libFuzzer targets (item: fuzzing), built only with -DVOLMEM_FUZZ=ON and clang, in a build directory of
# their own (the instrumentation applies to the whole formats library):
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DVOLMEM_FUZZ=ON \
#     -DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined -DCMAKE_C_FLAGS=-fsanitize=fuzzer-no-link,address
#   cmake --build build-fuzz --target volmem_fuzz
#   build-fuzz/bin/fuzz_trace_reader -max_total_time=600 CORPUS_DIR tests/data/ci   (new inputs go to the
#   first directory, CORPUS_DIR: never name a source directory first)
# ctest -L fuzz runs each target briefly over the seed corpus (a smoke test, not a campaign).
set(VOLMEM_FUZZ_SEEDS ${CMAKE_SOURCE_DIR}/tests/data/ci)
add_custom_target(volmem_fuzz)
foreach(t trace_reader json_report text_config png)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_include_directories(fuzz_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_${t} PRIVATE volmem_formats)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  add_dependencies(volmem_fuzz fuzz_${t})
  # libFuzzer adds new inputs to the first corpus directory: one in the build tree, the seeds read only
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus_${t})
  add_test(NAME fuzz_${t}_smoke COMMAND fuzz_${t} -runs=3000 -max_len=262144 -timeout=20
           ${CMAKE_CURRENT_BINARY_DIR}/corpus_${t} ${VOLMEM_FUZZ_SEEDS})
  set_tests_properties(fuzz_${t}_smoke PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
