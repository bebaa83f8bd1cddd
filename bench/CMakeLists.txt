find_package(benchmark REQUIRED)
# assimp is optional: without it the two benches that compare against its BVH loader are skipped.
find_package(assimp CONFIG QUIET)
if(TARGET assimp::assimp)
  set(MOTIONDB_BENCH_ASSIMP assimp::assimp)
else()
  find_library(MOTIONDB_BENCH_ASSIMP assimp)
endif()

if(MOTIONDB_BENCH_ASSIMP)
  # motiondb_bench_import: parse_bvh vs assimp's BVH loader vs a std::from_chars floor over every
  # BVH in MOTIONDB_TEST_DATA_DIR (or the directory given as the first argument).
  add_executable(motiondb_bench_import import_bench.cc)
  target_compile_definitions(motiondb_bench_import PRIVATE
    MOTIONDB_BENCH_DATA_DIR="${MOTIONDB_TEST_DATA_DIR}")
  target_link_libraries(motiondb_bench_import PRIVATE motiondb motiondb_warnings
                        benchmark::benchmark ${MOTIONDB_BENCH_ASSIMP})
  # motiondb_bench_import_store: the whole import (store, segments, features) of a folder against
  # assimp's bare parse of the same files, in one run (doc/performance.md, section 1).
  add_executable(motiondb_bench_import_store import_store_bench.cc)
  target_link_libraries(motiondb_bench_import_store PRIVATE motiondb motiondb_warnings
                        ${MOTIONDB_BENCH_ASSIMP})
else()
  message(STATUS "assimp not found: skipping motiondb_bench_import and "
                 "motiondb_bench_import_store (apt-get install libassimp-dev)")
endif()

# motiondb_bench_segment: import's analysis stage by stage (kinematics, hand tracks, both
# segmentations, the 69 features, describe_take) over every BVH in MOTIONDB_TEST_DATA_DIR.
add_executable(motiondb_bench_segment segment_bench.cc)
target_compile_definitions(motiondb_bench_segment PRIVATE
  MOTIONDB_BENCH_DATA_DIR="${MOTIONDB_TEST_DATA_DIR}")
target_link_libraries(motiondb_bench_segment PRIVATE motiondb motiondb_warnings benchmark::benchmark)

# The benches of issue 5 (doc/performance.md; tools/bench.sh builds and runs them all).
foreach(name store query learn synth scale scale_index)
  add_executable(motiondb_bench_${name} ${name}_bench.cc)
  target_link_libraries(motiondb_bench_${name} PRIVATE motiondb motiondb_warnings
                        SQLite::SQLite3 Eigen3::Eigen)
endforeach()
target_link_libraries(motiondb_bench_query PRIVATE flann::flann_cpp PkgConfig::LZ4
                      OpenMP::OpenMP_CXX)
add_executable(motiondb_bench_query_latency query_latency_bench.cc)  # doc/finger_evaluation.md
target_link_libraries(motiondb_bench_query_latency PRIVATE motiondb motiondb_warnings)
