cmake_minimum_required(VERSION 3.22)
project(volmem VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: users replay thousands of configurations; a Debug default would mislead benchmarks.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_RUNTIME_OUTPUT_DIRECTORY)
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()

option(VOLMEM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VOLMEM_BENCH "Build the Google Benchmark targets in bench/" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

add_compile_options(-Wall -Wextra)
if(VOLMEM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(GTest REQUIRED)

set(VOLMEM_SOURCE_DIR ${CMAKE_SOURCE_DIR})
add_compile_definitions(VOLMEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" VOLMEM_VERSION="${PROJECT_VERSION}")

add_subdirectory(formats)
add_subdirectory(tracegen)
add_subdirectory(replay)
add_subdirectory(analysis)
add_subdirectory(examples)

# `cmake --install build --prefix P`: the tools in P/bin, the shipped configs in P/share/volmem/configs
# (for reading and copying: the tools do not need them, preset names resolve from the copies embedded at
# build time), the Python trace reader in P/${VOLMEM_PYTHON_INSTALL_DIR} (PYTHONPATH=that directory).
include(GNUInstallDirs)
set(VOLMEM_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "where `cmake --install` puts the volmem_trace Python package, relative to the prefix")
install(TARGETS tracegen replay analysis RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/volmem/configs FILES_MATCHING PATTERN "*.pbtxt")
install(DIRECTORY python/volmem_trace DESTINATION ${VOLMEM_PYTHON_INSTALL_DIR}
        FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)

enable_testing()
add_subdirectory(tests)
if(VOLMEM_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
