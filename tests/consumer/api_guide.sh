#!/bin/sh
# doc/api.md cannot rot: its first ```cpp block (the program `fill STORE IN.bvh OUT.bvh`) and its
# first ```cmake block are built against the installed package in PREFIX, run on a store the
# installed `motiondb` prepares, and its output must be the bytes `motiondb query --synthesize`
# writes for the same take. Usage: api_guide.sh PREFIX SOURCE_DIR WORK_DIR
set -eu
prefix=$1
src=$2
work=$3
block() {  # the first fenced block of language $1 in doc/api.md
  awk -v lang="$1" '$0 == "```" lang && !done { inside = 1; next }
    inside && $0 == "```" { done = 1; inside = 0; next }
    inside { print }' "$src/doc/api.md"
}
rm -rf "$work"
mkdir -p "$work/fill"
block cpp > "$work/fill/fill.cc"
block cmake > "$work/fill/CMakeLists.txt"
test -s "$work/fill/fill.cc" && test -s "$work/fill/CMakeLists.txt"
cmake -S "$work/fill" -B "$work/build" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" > "$work/configure.log"
cmake --build "$work/build" > "$work/build.log"
m="$prefix/bin/motiondb"
"$m" generate --out "$work/takes" --variations 2 > /dev/null
"$m" generate --out "$work/held_out" --seed 7 --variations 1 > /dev/null
"$m" import --db "$work/store.db" --labels "$work/takes/labels.csv" "$work/takes"/*.bvh > /dev/null
"$m" index --db "$work/store.db" > /dev/null
"$work/build/fill" "$work/store.db" "$work/held_out/ok_v1.bvh" "$work/filled.bvh"
"$m" query --db "$work/store.db" --synthesize "$work/query.bvh" "$work/held_out/ok_v1.bvh" \
  > /dev/null 2>&1
cmp "$work/filled.bvh" "$work/query.bvh"
echo "api guide: fill writes what motiondb query --synthesize writes"
