#!/bin/sh
# Builds the libFuzzer targets (clang, ASan + UBSan) and runs each for SECONDS (default 60), two
# at a time, with the seed corpus: tests/fuzz/corpus/<kind>, the tests/bad_input fixtures, the
# inputs of past findings (tests/fuzz/regressions/<kind>), and
# shortened copies of the shared captures (made in the work folder, never in the repository).
# Prints the executions per target and exits 1 if any target found a crash, leak, hang, UB or OOM
# (the input is then in WORK/artifacts/<target>/).
#
#   tests/fuzz/run_fuzzers.sh [SECONDS]
# Environment: MOTIONDB_FUZZ_BUILD (build folder, default build/fuzz), MOTIONDB_FUZZ_JOBS (targets
# run at once, default 2), MOTIONDB_FUZZ_TARGETS (default: every target built),
# MOTIONDB_TEST_DATA_DIR (default ../shared/data), CXX (default clang++-14).
set -eu
seconds=${1:-60}
root=$(cd "$(dirname "$0")/../.." && pwd)
build=${MOTIONDB_FUZZ_BUILD:-$root/build/fuzz}
jobs=${MOTIONDB_FUZZ_JOBS:-2}
data=${MOTIONDB_TEST_DATA_DIR:-$root/../shared/data}
cxx=${CXX:-clang++-14}
work=$build/fuzz-work

# A folder configured already (tools/test.sh's build/ci-asan builds the unit tests there too) keeps
# its configuration; it must have MOTIONDB_BUILD_FUZZERS=ON.
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER="$cxx" -DMOTIONDB_BUILD_FUZZERS=ON -DMOTIONDB_BUILD_TESTS=OFF \
    -DMOTIONDB_SANITIZE=address,undefined -DMOTIONDB_WERROR=ON > /dev/null
fi
cmake --build "$build" --target fuzzers -j 2

targets=${MOTIONDB_FUZZ_TARGETS:-}
if [ -z "$targets" ]; then
  for t in fuzz_bvh fuzz_asf fuzz_amc fuzz_labels_csv fuzz_index_header; do
    [ -x "$build/tests/fuzz/$t" ] && targets="$targets $t"
  done
fi

# Shortened real captures: the hierarchy and the first 3 frames of a BVH file; the header and the
# first 3 frames of an AMC file. Small seeds keep executions fast; the structure is what matters.
# libFuzzer takes folders only, so the real ASF file is copied into the work folder too.
mkdir -p "$work/seeds/bvh" "$work/seeds/asf" "$work/seeds/amc"
if [ -d "$data" ]; then
  for f in "$data"/zeggs/*.bvh "$data"/genea2023_twh/*.bvh \
           "$data"/bandai1_gestures/dataset-1_bow_angry_001.bvh \
           "$data"/bandai2_gestures/dataset-2_wave-left-hand_normal_001.bvh; do
    [ -f "$f" ] || continue
    awk -v n=3 '
      state == 0 && $1 ~ /^Frames:?$/ { print "Frames: " n; next }
      state == 0 && $1 == "Frame" && $2 ~ /^Time/ { print; state = 1; next }
      state == 0 { print; next }
      state == 1 && count < n { print; count++ }' "$f" > "$work/seeds/bvh/$(basename "$f")"
  done
  for f in "$data"/cmu_subject02/*.asf; do
    [ -f "$f" ] && cp "$f" "$work/seeds/asf/"
  done
  for f in "$data"/cmu_subject02/02_01.amc "$data"/cmu_subject02/02_05.amc; do
    [ -f "$f" ] || continue
    awk -v n=3 '/^[0-9]+[ \t\r]*$/ { frames++ } frames <= n { print }' "$f" \
      > "$work/seeds/amc/$(basename "$f")"
  done
fi

seeds_for() {
  case $1 in
    fuzz_bvh) echo "$root/tests/fuzz/corpus/bvh $root/tests/bad_input/bvh $work/seeds/bvh" ;;
    fuzz_asf)
      echo "$root/tests/fuzz/corpus/asf $root/tests/bad_input/asf $root/tests/fuzz/regressions/asf" \
           "$work/seeds/asf" ;;
    fuzz_amc) echo "$root/tests/fuzz/corpus/amc $root/tests/bad_input/amc $work/seeds/amc" ;;
    fuzz_labels_csv) echo "$root/tests/fuzz/corpus/labels_csv $root/tests/bad_input/csv" ;;
    fuzz_index_header) echo "$root/tests/golden/index_v1" ;;
  esac
}

run_one() {
  t=$1
  mkdir -p "$work/corpus/$t" "$work/artifacts/$t"
  rc=0
  # shellcheck disable=SC2046
  "$build/tests/fuzz/$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$work/artifacts/$t/" \
    "$work/corpus/$t" $(seeds_for "$t") > "$work/$t.log" 2>&1 || rc=$?
  echo "$rc" > "$work/$t.rc"
}

running=0
for t in $targets; do
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait
    running=0
  fi
done
wait

status=0
printf '%-20s %12s %10s %8s  %s\n' target executions corpus seconds result
for t in $targets; do
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$t.log" | tail -n 1)
  corpus=$(ls "$work/corpus/$t" | wc -l)
  rc=$(cat "$work/$t.rc")
  result=ok
  if [ "$rc" != 0 ]; then
    result="FAILED (exit $rc): $(grep -m 1 -E 'ERROR|SUMMARY|Test unit written' "$work/$t.log" || true)"
    status=1
  fi
  printf '%-20s %12s %10s %8s  %s\n' "$t" "${execs:-?}" "$corpus" "$seconds" "$result"
done
exit $status
