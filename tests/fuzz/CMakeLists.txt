# libFuzzer targets (MOTIONDB_BUILD_FUZZERS=ON, clang only). Configure a separate build folder:
#   cmake -S . -B build/fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DMOTIONDB_BUILD_FUZZERS=ON \
#         -DMOTIONDB_SANITIZE=address,undefined -DMOTIONDB_BUILD_TESTS=OFF
#   tests/fuzz/run_fuzzers.sh 60      # builds the targets there and runs each for 60 s
# The library is compiled with coverage instrumentation (-fsanitize=fuzzer-no-link) so libFuzzer
# sees its branches; the sanitizers come from MOTIONDB_SANITIZE, which every target shares.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MOTIONDB_BUILD_FUZZERS needs clang (libFuzzer), e.g. "
                      "-DCMAKE_CXX_COMPILER=clang++-14; this is ${CMAKE_CXX_COMPILER_ID}")
endif()
if(NOT MOTIONDB_SANITIZE MATCHES "address")
  message(FATAL_ERROR "MOTIONDB_BUILD_FUZZERS needs -DMOTIONDB_SANITIZE=address,undefined")
endif()

target_compile_options(motiondb PRIVATE -fsanitize=fuzzer-no-link)

set(motiondb_fuzz_targets fuzz_bvh fuzz_asf fuzz_amc fuzz_labels_csv)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_index_header.cc)
  list(APPEND motiondb_fuzz_targets fuzz_index_header)
endif()
foreach(target IN LISTS motiondb_fuzz_targets)
  add_executable(${target} ${target}.cc)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE motiondb motiondb_warnings)
endforeach()
add_custom_target(fuzzers DEPENDS ${motiondb_fuzz_targets})
