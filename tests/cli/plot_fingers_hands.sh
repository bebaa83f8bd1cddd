#!/bin/sh
# CLI check of `motiondb plot fingers` and `motiondb plot hands` on a generated take: element
# counts of the SVGs, then the error cases, each of which must name the file, exit non-zero and
# leave no output behind.
# Usage: plot_fingers_hands.sh MOTIONDB WORK_DIR BAD_BVH
set -eu
motiondb=$1
work=$2
bad=$3
rm -rf "$work"
mkdir -p "$work"
cd "$work"
"$motiondb" generate --out set --variations 1 --seed 3 > /dev/null

count() { grep -o "$1" "$2" | wc -l | tr -d ' '; }

"$motiondb" plot fingers --captured set/ok_v1.bvh --synthesized set/ok_v1.bvh -o f.svg
echo "default panels: $(count 'class="panel"' f.svg), captured curves: $(count 'class="captured"' f.svg)"
"$motiondb" plot fingers --captured set/ok_v1.bvh --synthesized set/ok_v1.bvh \
  --joint RightHandIndex2 --joint LeftHandThumb3 -o f2.svg > /dev/null
echo "chosen panels: $(count 'class="panel"' f2.svg)"
"$motiondb" plot hands set/ok_v1.bvh --frames 10,50,90 --compare set/big_v1.bvh -o h.svg
echo "hands: $(count 'class="hand"' h.svg), fingers: $(count 'class="finger"' h.svg)"
"$motiondb" plot hands set/ok_v1.bvh -o h2.svg > /dev/null
echo "default-frame hands: $(count 'class="hand"' h2.svg)"

# One frame fewer than ok_v1.
frames=$(sed -n 's/^Frames: *//p' set/ok_v1.bvh)
sed "s/^Frames: .*/Frames: $((frames - 1))/" set/ok_v1.bvh | sed '$d' > short.bvh

fails() {  # expected exit code, output file that must not exist, command...
  code=$1
  out=$2
  shift 2
  set +e
  "$@" 2>&1
  got=$?
  set -e
  echo "exit=$got"
  if [ "$got" -ne "$code" ]; then echo "expected exit $code"; exit 1; fi
  if [ -e "$out" ]; then echo "$out was written"; exit 1; fi
}
fails 1 e1.svg "$motiondb" plot fingers --captured nothere.bvh --synthesized set/ok_v1.bvh -o e1.svg
fails 1 e2.svg "$motiondb" plot fingers --captured set/ok_v1.bvh --synthesized short.bvh -o e2.svg
fails 1 e3.svg "$motiondb" plot fingers --captured set/ok_v1.bvh --synthesized set/ok_v1.bvh \
  --joint RightHandIndex9 -o e3.svg
fails 1 e4.svg "$motiondb" plot fingers --captured "$bad" --synthesized set/ok_v1.bvh -o e4.svg
fails 1 e5.svg "$motiondb" plot hands set/ok_v1.bvh --frames 10,99999 -o e5.svg
fails 2 e6.svg "$motiondb" plot hands set/ok_v1.bvh --frames 10,x -o e6.svg
fails 1 e7.svg "$motiondb" plot hands set/ok_v1.bvh --compare missing.bvh -o e7.svg
fails 2 e8.svg "$motiondb" plot bogus -o e8.svg
echo "plot fingers/hands check ok"
