#!/bin/sh
# Installs the built motiondb into PREFIX (a folder of the build tree, made afresh), for the tests
# that build against an installed package only. Usage: install.sh BUILD_DIR PREFIX
set -eu
build=$1
prefix=$2
rm -rf "$prefix"
cmake --install "$build" --prefix "$prefix" > "$prefix.log"
echo "installed into $prefix"
