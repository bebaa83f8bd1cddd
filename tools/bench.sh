#!/bin/sh
# Builds every benchmark (Release, -DMOTIONDB_BUILD_BENCH=ON), prepares the stores they read, runs
# them one after another and prints their tables (doc/performance.md explains each one).
#
#   tools/bench.sh [quick|full|scale]
#
#   quick (default): every bench at its small sizes (query: 10k and 100k points; roughly 15-20 min here)
#   full:  also the 1M-point query run at 69 dimensions (peak RSS 1.9 GB; 3 min wall measured)
#   scale: the scale runs (stores of 10k and 100k segments through import/index/query, each stage
#          under /usr/bin/time -v); MOTIONDB_SCALE_SIZES overrides the sizes
#   query-scale: issue 14's query targets (doc/performance.md, section 8): stores of
#          MOTIONDB_SCALE_SIZES segments with bandai2's model and k-d forests, one take through
#          OLD_MOTIONDB (if set) and this build, and at 100k a batch of 100 takes against 100 calls
#
# Environment: BUILD (default build/bench), MOTIONDB_DATA (default ../shared/data next to the
# repository), WORK (default $BUILD/bench-work). Benches run under `nice -n 10` with one thread.
set -eu
mode=${1:-quick}
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD:-$root/build/bench}
data=${MOTIONDB_DATA:-$root/../shared/data}
work=${WORK:-$build/bench-work}
export OMP_NUM_THREADS=1
run() { echo "+ $*" >&2; nice -n 10 "$@"; }

cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOTIONDB_BUILD_BENCH=ON \
  -DMOTIONDB_BUILD_TESTS=OFF -DMOTIONDB_TEST_DATA_DIR="$data" > /dev/null
nice -n 10 cmake --build "$build" -j 2 --target motiondb_cli \
  motiondb_bench_segment motiondb_bench_store motiondb_bench_query motiondb_bench_learn \
  motiondb_bench_synth \
  motiondb_bench_scale motiondb_bench_scale_index
# The two benches against assimp exist only where CMake found assimp (bench/CMakeLists.txt).
nice -n 10 cmake --build "$build" -j 2 --target motiondb_bench_import motiondb_bench_import_store \
  > /dev/null 2>&1 || echo "assimp not found: skipping the import benches against assimp" >&2
motiondb="$build/cli/motiondb"
bench="$build/bench"
mkdir -p "$work"

# Real features: the labelled Bandai-Namco set 2 (body only), with a model and indices.
bandai="$work/bandai2.db"
if [ ! -f "$bandai" ]; then
  run "$motiondb" import --db "$bandai" --label-pattern '^dataset-\d+_(.+?)_[^_]+_\d+\.bvh$' \
    "$data"/bandai2_gestures/*.bvh > /dev/null
  run "$motiondb" index --db "$bandai" > /dev/null
fi
# Fingers: the generated default set, for synthesis.
default="$work/default.db"
if [ ! -f "$default" ]; then
  run "$motiondb" generate --out "$work/default" > /dev/null
  run "$motiondb" import --db "$default" --labels "$work/default/labels.csv" \
    "$work/default"/*.bvh > /dev/null
  run "$motiondb" index --db "$default" > /dev/null
fi

if [ "$mode" = query-scale ]; then
  [ -n "$(sqlite3 "$bandai" 'SELECT id FROM model LIMIT 1' 2> /dev/null)" ] ||
    run "$motiondb" index --db "$bandai" --set inner_folds=0 --train-only > /dev/null
  take=$(ls "$data"/bandai1_gestures/*.bvh | head -n 1)
  for n in ${MOTIONDB_SCALE_SIZES:-"10000 100000 1000000"}; do
    db="$work/qscale_$n.db"
    if [ ! -d "$db.indices" ]; then
      run "$bench/motiondb_bench_scale" --from "$bandai" --out "$db" --segments "$n"
      run "$bench/motiondb_bench_scale_index" --db "$db" --model-from "$bandai" --algorithm kdtree \
        --checks 128
    fi
    echo "== $n segments"
    sh "$root/bench/query_scale_bench.sh" "$motiondb" ${OLD_MOTIONDB:-} --store "$db" --take "$take" \
      --work "$work/qscale_$n"
    if [ "$n" = 100000 ]; then
      sh "$root/bench/query_scale_bench.sh" "$motiondb" --batch-store "$db" \
        --batch-dir "$data/bandai2_gestures" --batch-count 100 --work "$work/qscale_batch"
    fi
  done
  exit 0
fi

if [ "$mode" = scale ]; then
  sizes=${MOTIONDB_SCALE_SIZES:-"10000 100000"}
  body=$(ls "$data"/bandai1_gestures/*.bvh | head -n 1)
  for n in $sizes; do
    db="$work/scale_$n.db"
    rm -rf "$db" "$db.indices"
    for stage in generate index query; do
      case $stage in
        generate) set -- "$bench/motiondb_bench_scale" --from "$bandai" --out "$db" --segments "$n" ;;
        index) set -- "$motiondb" index --db "$db" ;;
        query) set -- "$motiondb" query --db "$db" -k 10 --format tsv "$body" ;;
      esac
      echo "+ [$n] $*" >&2
      nice -n 10 /usr/bin/time -v "$@" > "$work/scale_${n}_$stage.out" 2> "$work/scale_${n}_$stage.time" || {
        echo "stage $stage of $n failed:" >&2
        tail -n 30 "$work/scale_${n}_$stage.time" >&2
        exit 1
      }
      printf '%-8s %-9s wall %-10s peak RSS %8s KiB\n' "$n" "$stage" \
        "$(sed -n 's/.*Elapsed (wall clock) time.*: //p' "$work/scale_${n}_$stage.time")" \
        "$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$work/scale_${n}_$stage.time")"
    done
    printf '%-8s store %s bytes, indices %s bytes\n' "$n" "$(stat -c %s "$db")" \
      "$(du -sb "$db.indices" | cut -f1)"
  done
  exit 0
fi

if [ -x "$bench/motiondb_bench_import" ]; then
  run "$bench/motiondb_bench_import" "$data" --benchmark_min_time=1 2>/dev/null | sed -n '/^BVH import/,$p'
  run "$bench/motiondb_bench_import_store" --data "$data/bandai2_gestures" --work "$work" --reps 3 \
    --label-pattern '^dataset-\d+_(.+?)_[^_]+_\d+\.bvh$'
fi
run "$bench/motiondb_bench_segment" "$data"
run "$bench/motiondb_bench_store" --store "$bandai" --dir "$work" --per-take 25 --txn 1000 --reps 5
run "$bench/motiondb_bench_learn" --store "$bandai" --rows 20000 --reps 3
run "$bench/motiondb_bench_synth" --store "$default" --reps 3 $(ls "$data"/bandai2_gestures/*.bvh | head -n 8)
run "$bench/motiondb_bench_query" --store "$bandai" --sizes 10000,100000 --dims 69,750,rbm
if [ "$mode" = full ]; then
  run "$bench/motiondb_bench_query" --store "$bandai" --sizes 1000000 --dims 69
fi
