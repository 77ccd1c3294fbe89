#!/usr/bin/env bash
# The default dataset recipe: train 300, val 40, test 80 episodes of the medium preset, seed 2024.
# Resumable: re-running skips the episodes already on disk. Usage: scripts/make-dataset.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-data/smnet-medium-2024}
sim=build/bin/smnet-sim
[ -x "$sim" ] || bash scripts/build.sh
"$sim" generate --split test --episodes 80 --seed 2024 --preset medium --out "$out"
"$sim" generate --split val --episodes 40 --seed 2024 --preset medium --out "$out"
"$sim" generate --split train --episodes 300 --seed 2024 --preset medium --out "$out"
"$sim" stats "$out"
