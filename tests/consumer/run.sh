#!/bin/sh
# Builds tests/consumer against the installed package in PREFIX and runs doc/api.md's pipeline with
# it on a small generated set: import -> index -> query -> fill.
# Usage: run.sh PREFIX SOURCE_DIR WORK_DIR
set -eu
prefix=$1
src=$2
work=$3
rm -rf "$work"
mkdir -p "$work"
cmake -S "$src/tests/consumer" -B "$work/build" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" \
  > "$work/configure.log"
cmake --build "$work/build" > "$work/build.log"
"$prefix/bin/motiondb" generate --out "$work/takes" --variations 2 > /dev/null
"$prefix/bin/motiondb" generate --out "$work/held_out" --seed 7 --variations 1 > /dev/null
"$work/build/consumer" "$work/takes" "$work/held_out/ok_v1.bvh" "$work/store.db" "$work/ok.bvh"
