# Test suite. Each module's tests live in their own folder with their own CMakeLists.txt.
# Labels: every test has its module label; "extremes" marks the stability suite; "large" marks the
# opt-in tests with big volumes or long paths (ctest -L large), excluded from the default run by
# the README's test command (ctest -LE large).
include(GoogleTest)
function(volmem_gtest name)
  cmake_parse_arguments(T "" "LABEL;TIMEOUT" "SOURCES;LIBS;EXTRA_LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABEL};${T_EXTRA_LABELS}" TIMEOUT ${T_TIMEOUT}
                       DISCOVERY_TIMEOUT 60)
endfunction()

foreach(sub container formats tracegen replay reference fidelity analysis extremes interop)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
