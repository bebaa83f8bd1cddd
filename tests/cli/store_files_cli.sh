#!/bin/sh
# store_files_cli.sh MOTIONDB DIR SCENARIO: builds a small indexed store s/q.db in DIR (8 generated
# takes, tiny model, exact indices in s/q.db.indices), then does what SCENARIO says to the store's
# files and runs `motiondb query` (and `verify`), printing what the CMake test matches and
# "exit=<code>" after each command under test (issue 24).
#   copy            s/ copied to c/ with its index folder, the original's folder removed: c answers
#   copy-emptied    s/ copied to c/, c's own index folder emptied: c refuses, naming c's file
#   copy-no-folder  the store file alone copied to c/: refused, naming the file and what to run
#   copy-renamed    the store file copied beside itself as s/r.db: r refuses (never reads q's)
#   move            s/ moved to m/ with its index folder: m answers
#   index-option    the index folder moved elsewhere: query --index DIR answers
#   readonly        another user reads the store in a folder it cannot write (no -wal/-shm)
#   new-take        a take imported after indexing: queries answer with a note, verify warns
#   resegmented     `motiondb segment` after indexing: queries refuse, verify fails
#   replaced        `motiondb import --replace` of an indexed take: queries refuse
#   index-leftovers partial files of a killed `motiondb index`: verify warns, `index` removes them
#   batch-leftovers temporaries of a killed batch: a rerun removes them
#   first-import    a first import whose files all fail creates no store file
set -u
motiondb=$1
dir=$2
scenario=$3
rm -rf "$dir"
mkdir -p "$dir/s"
cd "$dir" || exit 99
"$motiondb" generate --out g --variations 1 > /dev/null || exit 99
if [ "$scenario" = first-import ]; then
  printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n' > broken.bvh
  "$motiondb" import --db new.db broken.bvh missing.bvh > /dev/null 2>&1
  echo "exit=$?"
  ls new.db* 2> /dev/null | wc -l | sed 's/^ */files: /'
  "$motiondb" import --db new.db broken.bvh g/ok_v1.bvh > /dev/null 2>&1
  echo "exit=$?"
  "$motiondb" info --db new.db | grep '^takes'
  exit 0
fi
"$motiondb" import --db s/q.db --labels g/labels.csv g/*.bvh > /dev/null || exit 99
"$motiondb" index --db s/q.db --set epochs=2 --set hidden=16 --set max_triplets=200 --exact > /dev/null ||
  exit 99
body=g/ok_v1.bvh
query() {  # query DB [options]: the last line of its table and its exit code
  db=$1
  shift
  "$motiondb" query --db "$db" "$@" -k 2 "$body" > query.out 2>&1
  code=$?
  tail -n 1 query.out
  echo "exit=$code"
}
case "$scenario" in
  copy)
    cp -r s c
    rm -r s/q.db.indices
    query c/q.db
    "$motiondb" verify --db c/q.db | tail -n 1 ;;
  copy-emptied)
    cp -r s c
    rm c/q.db.indices/*
    before=$(ls -l --time-style=full-iso s/q.db.indices)
    query c/q.db
    "$motiondb" verify --db c/q.db | tail -n 1
    [ "$before" = "$(ls -l --time-style=full-iso s/q.db.indices)" ] && echo "original untouched" ;;
  copy-no-folder)
    mkdir c
    cp s/q.db c/
    query c/q.db ;;
  copy-renamed)
    cp s/q.db s/r.db
    before=$(ls -l --time-style=full-iso s/q.db.indices)
    query s/r.db
    [ "$before" = "$(ls -l --time-style=full-iso s/q.db.indices)" ] && echo "original untouched" ;;
  move)
    mv s m
    query m/q.db
    "$motiondb" verify --db m/q.db | tail -n 1 ;;
  index-option)
    mv s/q.db.indices elsewhere
    query s/q.db --index elsewhere
    query s/q.db ;;
  readonly)
    # Another user, or a folder without write permission for this one: no -wal or -shm may be
    # created beside the store. As root (CI), the reader is user 65534; everything it reads is
    # copied to a fresh folder under /tmp first, so that the build folder's own permissions (a
    # clone under /root) do not matter.
    rm -f s/q.db-wal s/q.db-shm
    if [ "$(id -u)" = 0 ]; then
      if ! command -v setpriv > /dev/null; then
        echo "skipped: setpriv (util-linux) is needed to run as another user"
        exit 0
      fi
      ro=$(mktemp -d /tmp/motiondb_readonly.XXXXXX) || exit 99
      trap 'rm -rf "$ro"' EXIT
      chmod 755 "$ro"
      cp "$motiondb" "$ro/motiondb"
      cp -r s "$ro/s"
      cp "$body" "$ro/body.bvh"
      cd "$ro" || exit 99
      run="setpriv --reuid=65534 --regid=65534 --clear-groups $ro/motiondb"
      body=body.bvh
    else
      chmod a-w s s/q.db.indices
      run=$motiondb
    fi
    $run query --db s/q.db -k 2 "$body" > "$dir/query.out" 2>&1
    code=$?
    tail -n 1 "$dir/query.out"
    echo "exit=$code"
    $run info --db s/q.db > "$dir/info.out" 2>&1
    code=$?
    grep '^takes' "$dir/info.out" || cat "$dir/info.out"
    echo "exit=$code"
    $run verify --db s/q.db > "$dir/verify.out" 2>&1
    code=$?
    tail -n 1 "$dir/verify.out"
    echo "exit=$code"
    ls s | grep -c -e '-wal$' -e '-shm$' | sed 's/^/wal and shm files: /'
    [ "$(id -u)" = 0 ] || chmod u+w s s/q.db.indices ;;
  new-take)
    "$motiondb" generate --out h --variations 1 --seed 5 > /dev/null || exit 99
    "$motiondb" import --db s/q.db h/ok_v1.bvh > /dev/null || exit 99
    query s/q.db
    "$motiondb" query --db s/q.db --format json -k 2 "$body" 2>&1 | sed 's/.*"note": /json note: /'
    "$motiondb" query --db s/q.db --format jsonl --out-dir out "$body" 2>&1 > /dev/null
    "$motiondb" verify --db s/q.db > verify.out
    echo "exit=$?"
    grep -e '^warn' -e '^FAIL' verify.out
    tail -n 1 verify.out ;;
  resegmented)
    "$motiondb" segment --db s/q.db > /dev/null || exit 99
    query s/q.db
    "$motiondb" verify --db s/q.db > verify.out
    echo "exit=$?"
    grep '^FAIL index P1' verify.out ;;
  replaced)
    "$motiondb" import --db s/q.db --replace g/ok_v1.bvh > /dev/null || exit 99
    query s/q.db ;;
  index-leftovers)
    # What a `motiondb index` killed while writing leaves: its new model's partial files.
    printf 'partial' > s/q.db.indices/model_7_phase_P1.mdbidx.tmp
    printf 'partial' > s/q.db.indices/model_7_phase_P2-0123456789abcdef.flann.tmp
    "$motiondb" verify --db s/q.db > verify.out
    echo "exit=$?"
    grep '^warn' verify.out
    "$motiondb" index --db s/q.db --set epochs=2 --set hidden=16 --set max_triplets=200 --exact > /dev/null ||
      exit 99
    ls s/q.db.indices | grep -c 'tmp$' | sed 's/^/temporaries after index: /' ;;
  batch-leftovers)
    mkdir out
    # A dead writer's temporary of this batch's output, another of a live one (this shell), and
    # an unrelated file: only the first may go.
    sleep 0 &
    dead=$!
    wait $dead
    printf 'partial' > "out/ok_v1.bvh.$dead-0.tmp"
    printf 'partial' > "out/ok_v1.bvh.$$-0.tmp"
    printf 'mine' > "out/notes.bvh.$dead-0.tmp"
    "$motiondb" query --db s/q.db --format jsonl --out-dir out --force "$body" > /dev/null
    echo "exit=$?"
    ls out ;;
  *) echo "unknown scenario $scenario"; exit 99 ;;
esac
