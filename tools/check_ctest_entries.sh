#!/bin/sh
# Fails if a CTest entry that runs the Catch binary selects no TEST_CASE, or a TEST_CASE that is
# not hidden is run by no entry (issue 16). Lists Catch's names (--list-test-names-only) and
# CTest's entries (ctest --show-only=json-v1); the comparison is tools/check_ctest_entries.cmake.
# Registered as the CTest test `ctest_entries`; by hand:
#   tools/check_ctest_entries.sh build/ci build/ci/tests/motiondb_tests
set -eu
if [ $# -ne 2 ]; then
  echo "usage: $0 BUILD_DIR TEST_BINARY" >&2
  exit 2
fi
exec cmake -DBUILD_DIR="$1" -DTEST_BINARY="$2" -P "$(dirname "$0")/check_ctest_entries.cmake"
