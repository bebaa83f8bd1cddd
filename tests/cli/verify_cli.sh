#!/bin/sh
# verify_cli.sh MOTIONDB DIR SCENARIO: builds a small store with indices in DIR (8 generated
# takes, tiny model), damages it as SCENARIO says (good | corrupt-index | stale-index |
# missing-index | moved-index | train-only | reindexed) and runs `motiondb verify`, printing its
# output and "exit=<code>".
set -u
motiondb=$1
dir=$2
scenario=$3
rm -rf "$dir"
mkdir -p "$dir"
cd "$dir" || exit 99
"$motiondb" generate --out g --variations 1 > /dev/null || exit 99
"$motiondb" import --db v.db --labels g/labels.csv g/*.bvh > /dev/null || exit 99
"$motiondb" index --db v.db --set epochs=2 --set hidden=16 --set max_triplets=200 --exact > /dev/null || exit 99
case "$scenario" in
  good) ;;
  corrupt-index)
    # One byte inside the header's fixed fields: the CRC no longer matches.
    printf '\377' | dd of=v.db.indices/model_1_phase_P2.mdbidx bs=1 seek=40 conv=notrunc 2> /dev/null ;;
  stale-index)
    # A take imported after the indices were built: they still fit, but do not hold it.
    "$motiondb" generate --out h --variations 1 --seed 5 > /dev/null || exit 99
    "$motiondb" import --db v.db h/ok_v1.bvh > /dev/null || exit 99 ;;
  missing-index)
    rm v.db.indices/model_1_phase_P4.mdbidx ;;
  moved-index)
    mv v.db.indices moved ;;
  train-only)
    # A newer model trained without indices: model 1's indices still answer queries.
    "$motiondb" index --db v.db --set epochs=2 --set hidden=16 --set max_triplets=200 --train-only --seed 2 \
      > /dev/null || exit 99 ;;
  reindexed)
    # A second index run: its model's set replaces the first one's, rows and files.
    "$motiondb" index --db v.db --set epochs=2 --set hidden=16 --set max_triplets=200 --exact --seed 2 \
      > /dev/null || exit 99
    ls v.db.indices ;;
  *) echo "unknown scenario $scenario"; exit 99 ;;
esac
if [ "$scenario" = moved-index ]; then
  "$motiondb" verify --db v.db --index moved 2>&1
else
  "$motiondb" verify --db v.db 2>&1
fi
echo "exit=$?"
