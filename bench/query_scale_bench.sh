#!/bin/sh
# query_scale_bench.sh: the query targets of issue 14 (doc/performance.md, section 8), on stores made
# by `tools/bench.sh scale` (or motiondb_bench_scale + `motiondb index`). Every process runs under
# /usr/bin/time -v; the page cache is warmed first (the target is for a warm cache).
#
#   bench/query_scale_bench.sh NEW_MOTIONDB [OLD_MOTIONDB] --store BIG.db --take T.bvh \
#       [--batch-store B.db --batch-dir DIR --batch-count 100] [--work DIR]
#
# 1. One take against --store: OLD (if given) then NEW twice, with NEW's first load after the
#    indices were written (a full check, which records the files) and its second (the record
#    vouches: no content hash). Wall, user, peak RSS, and the size of the index files.
# 2. With --batch-store: the first --batch-count takes of --batch-dir, each through a separate
#    `motiondb query --format jsonl` and then all in one call: the seconds both ways, their ratio,
#    and whether the JSON lines agree. No --out-dir: the scale stores are copies of bandai2, whose
#    captures have no fingers to synthesize (synthesis speed: doc/performance.md, section 5).
set -eu
new=$1
shift
old=""
case "${1:-}" in --*) ;; *) old=$1; shift ;; esac
store="" take="" batch_store="" batch_dir="" batch_count=100 work=${TMPDIR:-/tmp}/motiondb_qbench
while [ $# -gt 0 ]; do
  case $1 in
    --store) store=$2 ;;
    --take) take=$2 ;;
    --batch-store) batch_store=$2 ;;
    --batch-dir) batch_dir=$2 ;;
    --batch-count) batch_count=$2 ;;
    --work) work=$2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift 2
done
mkdir -p "$work"
field() { sed -n "s/.*$1: //p" "$2"; }
timed() {  # timed LABEL CMD...: runs CMD under time -v, prints wall, user, peak RSS
  label=$1
  shift
  /usr/bin/time -v "$@" > "$work/out" 2> "$work/time" || { tail -n 30 "$work/time" >&2; exit 1; }
  printf '%-34s wall %9s  user %7s s  peak RSS %8s KiB\n' "$label" \
    "$(field 'Elapsed (wall clock) time (h:mm:ss or m:ss)' "$work/time")" \
    "$(field 'User time (seconds)' "$work/time")" \
    "$(field 'Maximum resident set size (kbytes)' "$work/time")"
}
seconds() { field 'Elapsed (wall clock) time (h:mm:ss or m:ss)' "$work/time" |
  awk -F: '{ s = 0; for (i = 1; i <= NF; ++i) s = s * 60 + $i; print s }'; }

if [ -n "$store" ]; then
  indices="$store.indices"
  echo "index files: $(du -cb "$indices"/*.mdbidx "$indices"/*.flann | tail -n 1 | cut -f1) bytes"
  cat "$indices"/*.mdbidx "$indices"/*.flann > /dev/null  # warm the page cache
  rm -f "$indices"/*.checked
  if [ -n "$old" ]; then
    timed "old: query (reads, hashes all)" "$old" query --db "$store" -k 10 --format tsv "$take"
    cp "$work/out" "$work/old.tsv"
  fi
  timed "new: query, first load (full check)" "$new" query --db "$store" -k 10 --format tsv "$take"
  cp "$work/out" "$work/new.tsv"
  timed "new: query, record vouches" "$new" query --db "$store" -k 10 --format tsv "$take"
  cmp -s "$work/out" "$work/new.tsv" && echo "new output identical on both runs"
  [ -z "$old" ] || { cmp -s "$work/old.tsv" "$work/new.tsv" && echo "old and new output identical"; }
fi

if [ -n "$batch_store" ]; then
  ls "$batch_dir"/*.bvh | head -n "$batch_count" > "$work/takes"
  n=$(wc -l < "$work/takes")
  "$new" query --db "$batch_store" --format tsv "$(head -n 1 "$work/takes")" > /dev/null  # warm
  : > "$work/separate.jsonl"
  start=$(date +%s.%N)
  while read -r f; do
    "$new" query --db "$batch_store" --format jsonl "$f" >> "$work/separate.jsonl"
  done < "$work/takes"
  end=$(date +%s.%N)
  separate=$(echo "$end - $start" | bc)
  timed "new: one batch of $n" "$new" query --db "$batch_store" --format jsonl $(cat "$work/takes")
  batch=$(seconds)
  cmp -s "$work/out" "$work/separate.jsonl" && echo "batch output identical to the separate calls'"
  timed "new: one batch of $n, --threads 2" "$new" query --db "$batch_store" --format jsonl \
    --threads 2 $(cat "$work/takes")
  batch2=$(seconds)
  cmp -s "$work/out" "$work/separate.jsonl" && echo "threads 2: output identical too"
  echo "$n separate calls: $separate s wall; one batch: $batch s (threads 2: $batch2 s)"
  echo "throughput ratio batch / separate: $(echo "scale=1; $separate / $batch" | bc)x" \
    "(threads 2: $(echo "scale=1; $separate / $batch2" | bc)x)"
fi
