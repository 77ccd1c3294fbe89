#!/usr/bin/env bash
# Configures a sanitized build in BUILD with the given CMake options (RelWithDebInfo, no benchmarks), with the
# compiler of CC and CXX (default gcc, the product's: clang draws seeded random numbers in another order where
# C++ leaves argument evaluation unspecified). scripts/sanitize.sh and scripts/fuzz.sh call it before each
# build, so a folder always has their options.
# Usage: [CC=clang CXX=clang++] scripts/configure-sanitized.sh BUILD -DSMNET_SANITIZE=... [-D...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: scripts/configure-sanitized.sh BUILD -DSMNET_SANITIZE=...}
shift
mkdir -p "$build"
CC=${CC:-gcc} CXX=${CXX:-g++} cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSMNET_BUILD_BENCH=OFF \
  "$@" > "$build/configure.log" 2>&1 || { cat "$build/configure.log" >&2; exit 1; }
