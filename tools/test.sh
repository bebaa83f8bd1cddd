#!/bin/sh
# The whole test suite: installs the packages, builds with warnings as errors, runs every test.
# Real-data tests read ../shared/data (MOTIONDB_TEST_DATA_DIR) and report "skipped" where it is absent.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/tools/install-deps.sh"
build="$root/build/ci"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOTIONDB_WERROR=ON > /dev/null
cmake --build "$build" -j 2
cd "$build"
ctest -j 2 --output-on-failure
