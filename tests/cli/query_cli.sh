#!/bin/sh
# query_cli.sh MOTIONDB DIR SCENARIO: builds a small store with indices in DIR (8 generated takes,
# tiny model, exact indices) and runs a batch `motiondb query` as SCENARIO says, printing what the
# CMake test matches and "exit=<code>" of the command under test.
#   mixed     two good takes, a broken BVH and a missing file, --format jsonl --out-dir
#   existing  an output that exists already: refused and untouched, replaced with --force
#   folder    a folder of takes, --threads 2; then --out-dir onto the inputs' own folder
#   physical  issue 24: a take with 'Frame Time: 1e-12' (it crashed the whole batch) and one with
#             no frames between two good ones: each fails alone with its JSON error line
#   links     issue 24: a folder with a looping symbolic link among two takes: the link fails
#             alone, with its JSON error line, instead of being skipped without a word
#   killed    40 inputs, SIGKILLed once the first output appears: every output present is whole
#             (byte-equal to a clean run's), the rerun with --force completes the set
set -u
motiondb=$1
dir=$2
scenario=$3
rm -rf "$dir"
mkdir -p "$dir"
cd "$dir" || exit 99
"$motiondb" generate --out g --variations 1 > /dev/null || exit 99
"$motiondb" import --db q.db --labels g/labels.csv g/*.bvh > /dev/null || exit 99
"$motiondb" index --db q.db --set epochs=2 --set hidden=16 --set max_triplets=200 --exact > /dev/null || exit 99
first=$(ls g/*.bvh | head -n 1)
second=$(ls g/*.bvh | sed -n 2p)
case "$scenario" in
  mixed)
    printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n' > broken.bvh
    "$motiondb" query --db q.db --format jsonl --out-dir out "$first" broken.bvh missing.bvh \
      "$second" 2>&1
    echo "exit=$?"
    ls out ;;
  physical)
    sed 's/^Frame Time:.*/Frame Time: 1e-12/' "$first" > tiny.bvh
    awk '/^Frames:/ { print "Frames: 0"; next } { print } /^Frame Time:/ { exit }' "$first" \
      > empty.bvh
    "$motiondb" query --db q.db --format jsonl --out-dir out "$first" tiny.bvh empty.bvh \
      "$second" 2>&1
    echo "exit=$?"
    ls out ;;
  links)
    mkdir links
    cp "$first" "$second" links/
    ln -s loop.bvh links/loop.bvh
    "$motiondb" query --db q.db --format jsonl links 2>&1
    echo "exit=$?" ;;
  existing)
    mkdir out
    echo mine > "out/$(basename "$first")"
    "$motiondb" query --db q.db --format jsonl --out-dir out "$first" "$second" > /dev/null 2> err
    echo "exit=$?"
    cat err
    echo "kept: $(cat "out/$(basename "$first")")"
    "$motiondb" query --db q.db --format jsonl --out-dir out --force "$first" "$second" > /dev/null
    echo "exit=$?"
    head -n 1 "out/$(basename "$first")" ;;
  folder)
    "$motiondb" query --db q.db --threads 2 --out-dir out g > table.txt 2> err
    echo "exit=$?"
    cat err
    echo "inputs: $(grep -c '^== ' table.txt) outputs: $(ls out | wc -l)"
    "$motiondb" query --db q.db --out-dir g g 2>&1
    echo "exit=$?" ;;
  killed)
    mkdir many
    for i in 1 2 3 4 5; do
      for f in g/*.bvh; do cp "$f" "many/$(basename "$f" .bvh)_$i.bvh"; done
    done
    "$motiondb" query --db q.db --format jsonl --out-dir clean many > /dev/null 2>&1 || exit 99
    "$motiondb" query --db q.db --format jsonl --out-dir out many > /dev/null 2>&1 &
    pid=$!
    tries=0
    while [ -z "$(ls out 2> /dev/null | grep '\.bvh$')" ] && [ $tries -lt 3000 ]; do
      sleep 0.01
      tries=$((tries + 1))
    done
    kill -9 $pid
    wait $pid 2> /dev/null
    echo "killed: $?"
    present=$(ls out | grep -c '\.bvh$')
    whole=0
    for f in out/*.bvh; do cmp -s "$f" "clean/$(basename "$f")" && whole=$((whole + 1)); done
    if [ "$present" -lt 40 ] && [ "$present" -eq "$whole" ]; then
      echo "after the kill: $present of 40 outputs, all whole"
    else
      echo "after the kill: $present outputs, $whole whole"
    fi
    "$motiondb" query --db q.db --format jsonl --out-dir out many > /dev/null 2> err
    echo "rerun without --force: exit=$? $(grep -c 'already exists' err) refused"
    "$motiondb" query --db q.db --format jsonl --out-dir out --force many > /dev/null 2>&1
    echo "exit=$?"
    same=0
    for f in clean/*.bvh; do cmp -s "$f" "out/$(basename "$f")" && same=$((same + 1)); done
    echo "complete: $same of 40 equal to the clean run, $(ls out | grep -v '\.bvh$' | grep -vc '\.tmp$') other files but temporaries" ;;
  *) echo "unknown scenario $scenario"; exit 99 ;;
esac
