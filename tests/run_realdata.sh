#!/bin/sh
# The `realdata` CTest entry: runs the Catch tests tagged [realdata] where the real captures are.
# Where the data folder is missing or empty it prints the line the entry's SKIP_REGULAR_EXPRESSION
# matches and exits 0, so CTest reports "skipped"; the skip comes from this check only, never from
# the tests' exit status (Catch exits with the number of failed assertions: 77 failures are not a
# skip).
# Usage: run_realdata.sh CONFIGURED_DATA_DIR COMMAND ARGS...
# MOTIONDB_TEST_DATA_DIR in the environment, when set, replaces CONFIGURED_DATA_DIR.
set -eu
dir=${MOTIONDB_TEST_DATA_DIR:-$1}
shift
if [ ! -d "$dir" ] || [ -z "$(ls -A "$dir")" ]; then
  echo "real captures not found: $dir (missing or empty)"
  exit 0
fi
exec "$@"
