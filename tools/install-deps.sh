#!/bin/sh
# Installs the Debian 12 packages motiondb needs to build and run (idempotent).
# Usage: tools/install-deps.sh [--test] [--bench]
#   --test   adds the test toolchain tools/test.sh uses: clang-format-14 (the formatting check),
#            clang-14 with its runtimes (libclang-rt-14-dev: ASan, UBSan, libFuzzer) and its OpenMP
#            (libomp-14-dev) for the sanitizer build and the fuzz targets, Catch2 (the unit tests),
#            and assimp and blender, consumers of the BVH files we write (tests/consumers).
#   --bench  adds Google Benchmark (bench/).
set -eu
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo=sudo; fi
# Build: compiler and build tools; libraries (nlohmann-json3-dev is header-only and private to the
# build). Run: sqlite3, the shell the README's audit queries use.
packages="cmake ninja-build g++ pkg-config libsqlite3-dev sqlite3 libflann-dev liblz4-dev \
libeigen3-dev libboost-program-options-dev nlohmann-json3-dev"
for option in "$@"; do
  case "$option" in
    --test) packages="$packages catch2 libassimp-dev clang-format-14 clang-14 libclang-rt-14-dev \
libomp-14-dev blender" ;;
    --bench) packages="$packages libbenchmark-dev" ;;
    *) echo "usage: tools/install-deps.sh [--test] [--bench]" >&2; exit 2 ;;
  esac
done
missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "installing:$missing"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  # shellcheck disable=SC2086
  $sudo apt-get install -y -qq --no-install-recommends $missing > /dev/null
fi
