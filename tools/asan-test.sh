#!/bin/sh
# The whole test suite built with g++ -fsanitize=address,undefined (MOTIONDB_SANITIZE) and run
# under AddressSanitizer, LeakSanitizer and UndefinedBehaviorSanitizer: any report fails the test
# that triggered it (UBSan does not recover: -fno-sanitize-recover=undefined). About 3-10x slower
# than tools/test.sh. Extra arguments go to ctest (e.g. -R reliability).
#
#   tools/asan-test.sh [CTEST ARGS...]
# Environment: MOTIONDB_ASAN_BUILD (build folder, default build/asan).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${MOTIONDB_ASAN_BUILD:-$root/build/asan}
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=g++ \
  -DMOTIONDB_SANITIZE=address,undefined -DMOTIONDB_WERROR=ON > /dev/null
cmake --build "$build" -j 2
cd "$build"
ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1} \
UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
  exec ctest -j 2 --output-on-failure "$@"
