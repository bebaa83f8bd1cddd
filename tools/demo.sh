#!/bin/sh
# The main job on the project's own default data: installs the packages, builds, generates the
# labelled finger-gesture set, imports it, trains the model and builds the per-phase indices, then
# queries a held-out take (a variation the store has never seen; its fingers are ignored) and
# writes it back as BVH with synthesized fingers, then fills in the whole held-out session (8 takes)
# in one batch call. Everything lands in out/ (MOTIONDB_DEMO_OUT=DIR: there instead). A re-run
# replaces what an earlier run wrote there; it never removes a folder it did not create: a DIR
# that exists without the marker a demo run leaves in it (.motiondb-demo) is refused.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out="${MOTIONDB_DEMO_OUT:-$root/out}"
if [ -e "$out" ] && [ ! -e "$out/.motiondb-demo" ]; then
  echo "demo.sh: $out exists and was not made by tools/demo.sh; move it away or set" \
    "MOTIONDB_DEMO_OUT to a new folder" >&2
  exit 1
fi
"$root/tools/install-deps.sh"
build="$root/build/release"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOTIONDB_BUILD_TESTS=OFF > /dev/null
cmake --build "$build" -j 2 --target motiondb_cli
motiondb="$build/cli/motiondb"
mkdir -p "$out"
: > "$out/.motiondb-demo"
# What an earlier run wrote, by name (the folder itself and anything else in it stay).
(cd "$out" && rm -rf default default.db default.db-wal default.db-shm default.db.indices held_out \
  ok_with_fingers.bvh held_out_with_fingers held_out_with_fingers.jsonl)
set -x
"$motiondb" generate --out "$out/default"
"$motiondb" import --db "$out/default.db" --labels "$out/default/labels.csv" "$out/default"/*.bvh
"$motiondb" index --db "$out/default.db"
"$motiondb" generate --out "$out/held_out" --seed 7 --variations 1
"$motiondb" query --db "$out/default.db" -k 3 --synthesize "$out/ok_with_fingers.bvh" \
  "$out/held_out/ok_v1.bvh"
"$motiondb" query --db "$out/default.db" -k 3 --format jsonl --out-dir "$out/held_out_with_fingers" \
  "$out/held_out" > "$out/held_out_with_fingers.jsonl"
"$motiondb" info --db "$out/default.db"
