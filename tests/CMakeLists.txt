# Test suite. Each module's tests live in their own folder with their own CMakeLists.txt.
# Labels: every test has its module label; "extremes" marks the stability suite; "large" marks the
# opt-in tests with big volumes or long paths, built only with -DVOLMEM_LARGE_TESTS=ON (then ctest -L large).
include(GoogleTest)
option(VOLMEM_LARGE_TESTS "Build and register the opt-in tests labelled large (big volumes, long paths)" OFF)

function(volmem_gtest name)
  cmake_parse_arguments(T "" "LABEL;TIMEOUT" "SOURCES;LIBS;EXTRA_LABELS" ${ARGN})
  # Opt-in tests are not even built unless asked for: cmake -DVOLMEM_LARGE_TESTS=ON, then ctest -L large.
  if("large" IN_LIST T_EXTRA_LABELS AND NOT VOLMEM_LARGE_TESTS)
    return()
  endif()
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/common)  # temp_dir.h
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  # One label per test: gtest_discover_tests splices PROPERTIES into set_tests_properties() and
  # splits a list value, so only one label survives reliably (a second one garbled TIMEOUT).
  set(label ${T_LABEL})
  if("large" IN_LIST T_EXTRA_LABELS)
    set(label large)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} TIMEOUT ${T_TIMEOUT}
                       DISCOVERY_TIMEOUT 60)
endfunction()

# A shell test of the CLIs (tests/common/cli_test.sh): `sh SCRIPT BIN_DIR SOURCE_DIR`, with its labels
# (a ;-list) and timeout in seconds.
function(volmem_cli_test name script labels timeout)
  add_test(NAME ${name} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/${script} $<TARGET_FILE_DIR:replay> ${CMAKE_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES LABELS "${labels}" TIMEOUT ${timeout})
endfunction()

# A docs page's marked example run as written and its shown output compared (tests/common/docs_example_test.sh)
function(volmem_docs_example_test name page example labels timeout)
  add_test(NAME ${name} COMMAND sh ${CMAKE_SOURCE_DIR}/tests/common/docs_example_test.sh $<TARGET_FILE_DIR:replay>
                                   ${CMAKE_SOURCE_DIR} ${page} ${example})
  set_tests_properties(${name} PROPERTIES LABELS "${labels}" TIMEOUT ${timeout})
endfunction()

foreach(sub container formats tracegen replay reference fidelity analysis extremes interop paper)
  add_subdirectory(${sub})  # a missing or renamed directory fails the configure step
endforeach()
# The docs' command lines against the tools: every flag README.md and docs/ write exists (docs_flags_test.py)
add_test(NAME docs_flags COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/common/docs_flags_test.py
                                 $<TARGET_FILE_DIR:replay> ${CMAKE_SOURCE_DIR})
set_tests_properties(docs_flags PROPERTIES LABELS "formats;interop" TIMEOUT 120)
# Fuzz targets: always built as the plain regression driver fuzz_regress; as libFuzzer targets only
# with -DVOLMEM_FUZZ=ON and clang (tests/fuzz/CMakeLists.txt says how; scripts/fuzz.sh runs them)
option(VOLMEM_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang and -fsanitize=fuzzer-no-link flags)" OFF)
add_subdirectory(fuzz)
