#!/bin/sh
# The whole test suite: installs the build and test packages (install-deps.sh --test), checks the
# formatting of every C++ file (clang-format-14 with .clang-format; a file it would change fails
# the run), then
#   1. builds everything with g++ and warnings as errors and runs every CTest test (build/ci);
#   2. builds the unit tests, the CLI and the fuzz targets with clang-14 and ASan + UBSan
#      (build/ci-asan) and runs the unit tests and the CLI tests under the sanitizers, the
#      real-data ones excepted: any report fails the test that triggered it (doc/reliability.md);
#   3. runs each libFuzzer target for MOTIONDB_CI_FUZZ_SECONDS (default 30) with its seed corpus.
# Real-data tests read ../shared/data (MOTIONDB_TEST_DATA_DIR) and report "skipped" where it is absent.
# Hidden Catch cases (long kill and corruption runs, benchmarks) are not run here.
# Environment: MOTIONDB_CI_SANITIZE=0 skips steps 2 and 3.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/tools/install-deps.sh" --test
start=$(date +%s)

(cd "$root" && find libmotiondb importers inspect indexer query eval cli tests bench \( -name '*.cc' -o -name '*.h' \) \
  -print | sort | xargs clang-format-14 --dry-run -Werror)
echo "test.sh: formatting checked"

build="$root/build/ci"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOTIONDB_WERROR=ON > /dev/null
cmake --build "$build" -j 2
(cd "$build" && ctest -j 2 --output-on-failure)
echo "test.sh: g++ build and tests took $(($(date +%s) - start)) s"

if [ "${MOTIONDB_CI_SANITIZE:-1}" = 0 ]; then exit 0; fi

asan="$root/build/ci-asan"
cmake -S "$root" -B "$asan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++-14 -DMOTIONDB_SANITIZE=address,undefined \
  -DMOTIONDB_BUILD_FUZZERS=ON -DMOTIONDB_WERROR=ON > /dev/null
cmake --build "$asan" -j 2 --target motiondb_tests motiondb_cli fuzzers
(cd "$asan" &&
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest -j 2 --output-on-failure -R '^(unit:|cli_)' -E 'realdata')
echo "test.sh: + ASan/UBSan build and tests: $(($(date +%s) - start)) s"

MOTIONDB_FUZZ_BUILD="$asan" "$root/tests/fuzz/run_fuzzers.sh" "${MOTIONDB_CI_FUZZ_SECONDS:-30}"
echo "test.sh: + fuzzing: $(($(date +%s) - start)) s"
