# Fuzzing (issue 16). Two builds of the same target sources (fuzz_*.cpp, one LLVMFuzzerTestOneInput each):
#
# * Always: fuzz_regress, a plain driver that runs named targets over files and directories (the seed
#   corpora and the regression inputs under tests/data/fuzz/<target>/, inputs a fuzzing campaign once
#   crashed on). ctest fuzz_regress runs it in every build, ASan+UBSan included.
# * With -DVOLMEM_FUZZ=ON and clang: the libFuzzer targets, in a build directory of their own (the
#   instrumentation applies to the whole formats library). scripts/fuzz.sh SECONDS configures,
#   builds (only these targets) and runs each for SECONDS; by hand:
#     CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DVOLMEM_FUZZ=ON -DVOLMEM_BENCH=OFF \
#       -DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined -DCMAKE_C_FLAGS=-fsanitize=fuzzer-no-link,address
#     cmake --build build-fuzz --target volmem_fuzz
#     build-fuzz/bin/fuzz_trace_reader -max_total_time=600 CORPUS_DIR SEED_DIR...   (new inputs go to the
#     first directory, CORPUS_DIR: never name a source directory first)
#   ctest -L fuzz then runs each target briefly over its seeds (a smoke test, not a campaign).
#
# Targets and their seeds: the shipped files (tests/data/ci: a trace, a report, the check script) for
# the trace, report, config and image readers, configs/memory for the config reader; the volume readers'
# seeds are generated at build time by make_seeds (volmem's own writers) into the build tree.
set(VOLMEM_FUZZ_TARGETS trace_reader json_report text_config png volume_raw volume_nrrd volume_nifti volume_den)
set(VOLMEM_FUZZ_REGRESS_DIR ${CMAKE_SOURCE_DIR}/tests/data/fuzz)
set(VOLMEM_FUZZ_SEED_OUT ${CMAKE_CURRENT_BINARY_DIR}/seeds)

# The source and compile definitions of target t.
function(volmem_fuzz_source t out_src out_defs)
  if(t MATCHES "^volume_(.*)$")
    set(${out_src} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_volume.cpp PARENT_SCOPE)
    set(${out_defs} VOLMEM_FUZZ_VOLUME=${CMAKE_MATCH_1} PARENT_SCOPE)
  else()
    set(${out_src} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp PARENT_SCOPE)
    set(${out_defs} "" PARENT_SCOPE)
  endif()
endfunction()

# Seed directories of target t (the generated ones exist once make_seeds has run).
function(volmem_fuzz_seeds t out)
  if(t MATCHES "^volume_")
    set(${out} ${VOLMEM_FUZZ_SEED_OUT}/${t} PARENT_SCOPE)
  elseif(t STREQUAL "text_config")
    set(${out} ${CMAKE_SOURCE_DIR}/configs/memory PARENT_SCOPE)
  elseif(t STREQUAL "trace_reader")  # the shipped 1.0 trace and a generated one of the current format
    set(${out} ${CMAKE_SOURCE_DIR}/tests/data/ci ${VOLMEM_FUZZ_SEED_OUT}/trace_reader PARENT_SCOPE)
  else()
    set(${out} ${CMAKE_SOURCE_DIR}/tests/data/ci PARENT_SCOPE)
  endif()
endfunction()

add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE volmem_formats)
add_custom_command(OUTPUT ${VOLMEM_FUZZ_SEED_OUT}/stamp
                   COMMAND fuzz_make_seeds ${VOLMEM_FUZZ_SEED_OUT}
                   COMMAND ${CMAKE_COMMAND} -E touch ${VOLMEM_FUZZ_SEED_OUT}/stamp
                   DEPENDS fuzz_make_seeds COMMENT "fuzz seed corpora for the volume and trace readers")
add_custom_target(fuzz_seeds ALL DEPENDS ${VOLMEM_FUZZ_SEED_OUT}/stamp)

# The plain driver: each target's entry point renamed volmem_fuzz_<t> (fuzz_regress.cpp has the table).
add_executable(fuzz_regress fuzz_regress.cpp)
target_include_directories(fuzz_regress PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fuzz_regress PRIVATE volmem_formats)
foreach(t ${VOLMEM_FUZZ_TARGETS})
  volmem_fuzz_source(${t} src defs)
  add_library(fuzz_regress_${t} OBJECT ${src})
  target_include_directories(fuzz_regress_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_regress_${t} PRIVATE volmem_formats)
  target_compile_definitions(fuzz_regress_${t} PRIVATE ${defs} LLVMFuzzerTestOneInput=volmem_fuzz_${t})
  target_link_libraries(fuzz_regress PRIVATE fuzz_regress_${t})
  volmem_fuzz_seeds(${t} seeds)
  if(EXISTS ${VOLMEM_FUZZ_REGRESS_DIR}/${t})  # only targets a campaign found something in have one
    list(APPEND seeds ${VOLMEM_FUZZ_REGRESS_DIR}/${t})
  endif()
  list(APPEND regress_args ${t} ${seeds} --)
endforeach()
add_dependencies(fuzz_regress fuzz_seeds)
add_test(NAME fuzz_regress COMMAND fuzz_regress ${regress_args})
# teem's own leak on a malformed header field (lsan.supp says which) is not a volmem finding
set(VOLMEM_FUZZ_LSAN "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
set_tests_properties(fuzz_regress PROPERTIES LABELS formats TIMEOUT 300 ENVIRONMENT "${VOLMEM_FUZZ_LSAN}")

if(VOLMEM_FUZZ)
  # scripts/fuzz.sh reads the targets and their seed directories from here (one line each)
  set(list_file ${CMAKE_CURRENT_BINARY_DIR}/targets.txt)
  file(WRITE ${list_file} "")
  add_custom_target(volmem_fuzz)
  add_dependencies(volmem_fuzz fuzz_seeds)
  foreach(t ${VOLMEM_FUZZ_TARGETS})
    volmem_fuzz_source(${t} src defs)
    add_executable(fuzz_${t} ${src})
    target_include_directories(fuzz_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(fuzz_${t} PRIVATE ${defs})
    target_link_libraries(fuzz_${t} PRIVATE volmem_formats)
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    add_dependencies(volmem_fuzz fuzz_${t})
    volmem_fuzz_seeds(${t} seeds)
    if(EXISTS ${VOLMEM_FUZZ_REGRESS_DIR}/${t})
      list(APPEND seeds ${VOLMEM_FUZZ_REGRESS_DIR}/${t})
    endif()
    list(JOIN seeds " " seed_line)
    file(APPEND ${list_file} "${t} ${seed_line}\n")
    # libFuzzer adds new inputs to the first corpus directory: one in the build tree, the seeds read only
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus_${t})
    add_test(NAME fuzz_${t}_smoke COMMAND fuzz_${t} -runs=3000 -max_len=262144 -timeout=20
             ${CMAKE_CURRENT_BINARY_DIR}/corpus_${t} ${seeds})
    set_tests_properties(fuzz_${t}_smoke PROPERTIES LABELS fuzz TIMEOUT 600 ENVIRONMENT "${VOLMEM_FUZZ_LSAN}")
  endforeach()
endif()
