#!/bin/sh
# Installs every Debian 12 package motiondb needs to build, test and run (idempotent).
# Usage: tools/install-deps.sh [--bench]   (--bench adds Google Benchmark)
# Test-only packages: clang-format-14 (the formatting check), clang-14, its runtimes (libclang-rt-14-dev: ASan, UBSan, libFuzzer) and its
# OpenMP (libomp-14-dev) for tools/test.sh's sanitizer build and fuzz targets; assimp and blender,
# consumers of the BVH files we write (tests/consumers).
set -eu
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo=sudo; fi
packages="cmake ninja-build g++ pkg-config libsqlite3-dev sqlite3 libflann-dev liblz4-dev \
libeigen3-dev libboost-program-options-dev nlohmann-json3-dev catch2 libassimp-dev \
clang-format-14 clang-14 libclang-rt-14-dev libomp-14-dev blender"
if [ "${1:-}" = "--bench" ]; then packages="$packages libbenchmark-dev"; fi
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
