#!/usr/bin/env bash
# Quick start, command 1: installs the Debian packages, builds everything into build/bin/, then runs the
# end-to-end demo with the shipped models (scripts/demo.sh: one paired episode through a server on loopback).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash scripts/install-deps.sh
bash scripts/build.sh
echo "setup: build finished in $(( $(date +%s) - start )) s; binaries are in build/bin/."
bash scripts/demo.sh
