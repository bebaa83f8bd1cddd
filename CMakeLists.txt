cmake_minimum_required(VERSION 3.16)
project(motiondb VERSION 0.1.0 LANGUAGES CXX)

option(MOTIONDB_BUILD_TESTS "Build the Catch2 test suite" ON)
option(MOTIONDB_BUILD_BENCH "Build the benchmarks (needs Google Benchmark)" OFF)
option(MOTIONDB_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(MOTIONDB_WERROR "Treat warnings as errors on our targets" OFF)
set(MOTIONDB_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
set(MOTIONDB_TEST_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Real captures used by [realdata] tests")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

find_package(SQLite3 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(flann 1.9 REQUIRED CONFIG)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)  # header-only; private to libmotiondb and the tests

# Warning and sanitizer flags for our own targets only.
add_library(motiondb_warnings INTERFACE)
# -Wconversion with g++ only: clang's also takes in -Wsign-conversion.
target_compile_options(motiondb_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<CXX_COMPILER_ID:GNU>:-Wconversion>
                       $<$<BOOL:${MOTIONDB_WERROR}>:-Werror>)
if(MOTIONDB_SANITIZE)
  add_compile_options(-fsanitize=${MOTIONDB_SANITIZE} -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${MOTIONDB_SANITIZE})
endif()

add_subdirectory(libmotiondb)
add_subdirectory(importers)
add_subdirectory(inspect)
add_subdirectory(indexer)
add_subdirectory(query)
add_subdirectory(eval)
add_subdirectory(cli)

if(MOTIONDB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MOTIONDB_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(MOTIONDB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
