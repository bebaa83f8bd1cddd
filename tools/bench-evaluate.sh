#!/usr/bin/env bash
# Wall time of a full gesture-estimation evaluation (configurations a-d side by side) on the
# default set and on bandai2_gestures, as doc/evaluation.md reports it.
#   tools/bench-evaluate.sh BUILD_DIR [OUT_DIR]
# Environment: PROTOCOL_DEFAULT (default "--folds 4"), PROTOCOL_BANDAI2 (default
# "--folds 7"), EXTRA (default "--c 0.1"), DATA (default ../shared/data beside the repo).
set -euo pipefail
build=${1:?usage: tools/bench-evaluate.sh BUILD_DIR [OUT_DIR]}
out=${2:-$(mktemp -d)}
here=$(cd "$(dirname "$0")/.." && pwd)
data=${DATA:-$here/../shared/data}
motiondb=$build/cli/motiondb
configs=full,no-rbm,jorg2012,euclidean
mkdir -p "$out"
"$motiondb" generate --out "$out/default_set" > /dev/null
rm -f "$out/default.db" "$out/bandai2.db"
"$motiondb" import --db "$out/default.db" --labels "$out/default_set/labels.csv" \
  "$out/default_set"/*.bvh > /dev/null
run() {  # name db protocol...
  local name=$1 db=$2; shift 2
  local start end
  start=$(date +%s.%N)
  nice -n 10 "$motiondb" evaluate --db "$db" "$@" ${EXTRA:---c 0.1} --configurations "$configs" \
    --no-record --format json > "$out/$name.json" 2> "$out/$name.err"
  end=$(date +%s.%N)
  printf '%s: %.0f s wall (%s)\n' "$name" "$(echo "$end - $start" | bc)" "$*"
}
run default "$out/default.db" ${PROTOCOL_DEFAULT:---folds 4}
if [ -d "$data/bandai2_gestures" ]; then
  "$motiondb" import --db "$out/bandai2.db" --label-pattern '^dataset-\d+_(.+?)_[^_]+_\d+\.bvh$' \
    "$data/bandai2_gestures"/*.bvh > /dev/null
  run bandai2 "$out/bandai2.db" ${PROTOCOL_BANDAI2:---folds 7}
else
  echo "bandai2: skipped ($data/bandai2_gestures not found)"
fi
echo "results in $out"
