#!/usr/bin/env bash
# Quick start, command 1: installs the Debian packages, then builds everything into build/bin/.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash scripts/install-deps.sh
bash scripts/build.sh
echo "setup: build finished in $(( $(date +%s) - start )) s; binaries are in build/bin/."
echo "setup: the end-to-end demo is not part of smnet yet (it arrives with the client issue); this command ends after the build."
