#!/bin/sh
# CLI check of `motiondb plot segments`: on a generated store, every plot's bands are the stored
# five-phase segments of that take and hand, in order (phase, first and last frame), read back
# from the store with the sqlite3 shell. Then the error cases: unknown take, bad hand.
# Usage: plot_check.sh MOTIONDB WORK_DIR
set -eu
motiondb=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
cd "$work"
"$motiondb" generate --out set --variations 1 --seed 3 > /dev/null
"$motiondb" import --db plot.db --labels set/labels.csv set/*.bvh > /dev/null
takes=$(sqlite3 plot.db "SELECT id FROM take ORDER BY id")
checked=0
for take in $takes; do
  for hand in left right; do
    "$motiondb" plot segments --db plot.db --take "$take" --hand "$hand" -o "t$take$hand.svg" > /dev/null
    grep -o 'class="band" data-phase="P[1-5]" data-first="[0-9]*" data-last="[0-9]*"' "t$take$hand.svg" |
      sed 's/.*data-phase="\(P[1-5]\)" data-first="\([0-9]*\)" data-last="\([0-9]*\)"/\1 \2 \3/' > plotted.txt
    sqlite3 -separator ' ' plot.db "SELECT phase, first_frame, last_frame FROM segment
      WHERE take_id = $take AND hand = '$hand' AND scheme = 'five_phase' ORDER BY ordinal" > stored.txt
    if ! cmp -s plotted.txt stored.txt; then
      echo "take $take $hand: plotted bands differ from the stored segments"
      diff stored.txt plotted.txt | head -5
      exit 1
    fi
    [ -s stored.txt ] || { echo "take $take $hand: no segments"; exit 1; }
    checked=$((checked + $(wc -l < stored.txt)))
  done
done
echo "bands checked: $checked"
"$motiondb" plot segments --db plot.db --take 999 -o none.svg 2>&1 && exit 1
"$motiondb" plot segments --db plot.db --take 1 --hand middle -o none.svg 2>&1 && exit 1
[ ! -e none.svg ] || { echo "none.svg written on error"; exit 1; }
echo "plot check ok"
