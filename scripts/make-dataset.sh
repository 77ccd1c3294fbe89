#!/usr/bin/env bash
# The dataset recipes, resumable (re-running skips the episodes already on disk):
#   homes       (the default) data/smnet-homes-2026: train 112, val 8, test 16 episodes, seed 2024, preset
#               homes (medium houses with door frames, skirting and room-kind materials), the Sweet Home 3D
#               furniture catalogues
#               (configs/furniture.yaml, models split by file), the realistic capture for three quarters of
#               each split's first episodes (train: of its first 64) and the reconstructed capture (TSDF
#               mesh vertices) for the last quarter of them, then train episodes 64-111 with the realistic
#               capture; the shipped models were fine-tuned and trained on it (models/detector-homes-2026.md).
#   procedural  data/smnet-medium-2024: train 300, val 40, test 80 medium episodes, seed 2024, procedural
#               objects, ideal capture; the base detector models/detector-cpu-2024.pt was trained on it.
# Usage: scripts/make-dataset.sh [RECIPE] [OUT_DIR] [TRAIN VAL TEST]
set -euo pipefail
cd "$(dirname "$0")/.."
recipe=${1:-homes}
sim=build/bin/smnet-sim
[ -x "$sim" ] || bash scripts/build.sh
case "$recipe" in
  procedural)
    out=${2:-data/smnet-medium-2024}
    counts=("${3:-300}" "${4:-40}" "${5:-80}")
    preset=medium
    extra=()
    ;;
  homes)
    out=${2:-data/smnet-homes-2026}
    counts=("${3:-112}" "${4:-8}" "${5:-16}")
    preset=homes
    . scripts/furniture-catalogs.sh
    extra=("${furniture_catalogs[@]}")
    ;;
  *)
    echo "make-dataset: unknown recipe '$recipe' (procedural or homes)" >&2
    exit 2
    ;;
esac
splits=(train val test)
# Test first, so a stopped run can already be scored.
for k in 2 1 0; do
  split=${splits[$k]} n=${counts[$k]}
  if [ "$recipe" = procedural ]; then
    "$sim" generate --split "$split" --episodes "$n" --seed 2024 --preset "$preset" --out "$out"
  else
    # Train episodes past the first 64 were added later (the detector's third stage), all realistic.
    first=$n
    [ "$split" = train ] && [ "$n" -gt 64 ] && first=64
    realistic=$(( (3 * first + 3) / 4 ))
    "$sim" generate --split "$split" --episodes "$realistic" --seed 2024 --preset "$preset" --capture realistic \
      "${extra[@]}" --out "$out"
    if [ "$first" -gt "$realistic" ]; then
      "$sim" generate --split "$split" --first "$realistic" --episodes $(( first - realistic )) --seed 2024 \
        --preset "$preset" --capture reconstructed "${extra[@]}" --out "$out"
    fi
    if [ "$n" -gt "$first" ]; then
      "$sim" generate --split "$split" --first "$first" --episodes $(( n - first )) --seed 2024 \
        --preset "$preset" --capture realistic "${extra[@]}" --out "$out"
    fi
  fi
done
"$sim" stats "$out"
