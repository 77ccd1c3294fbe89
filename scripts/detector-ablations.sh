#!/usr/bin/env bash
# The paper appendix's detector ablations on our data, as short runs of equal budget: colour or not,
# object-centred or sliding-window crops, augmentation or not. Each variant trains MAX_STEPS steps of
# batch 4 on the first TRAIN_EPISODES train episodes and is scored on 8 val tours (mAP at 3D IoU 0.25
# and 0.5). Resumable: a finished variant is skipped, an interrupted one resumes from its checkpoint.
# Usage: scripts/detector-ablations.sh [DATASET] [OUT]   (env: MAX_STEPS, TRAIN_EPISODES, THREADS)
set -euo pipefail
cd "$(dirname "$0")/.."
dataset=${1:-data/smnet-medium-2024}
out=${2:-runs/detector-ablations}
steps=${MAX_STEPS:-1500}
episodes=${TRAIN_EPISODES:-64}
threads=${THREADS:-0}
train=${SMNET_TRAIN:-build/bin/smnet-train}
mkdir -p "$out"

declare -A flags=(
  [rgb_object_aug]=""
  [no_rgb]="--no-color"
  [sliding]="--crops sliding"
  [no_aug]="--no-augment"
)
for name in rgb_object_aug no_rgb sliding no_aug; do
  if [[ -f "$out/$name/model.pt" ]]; then continue; fi
  # shellcheck disable=SC2086
  "$train" detector --dataset "$dataset" --out "$out/$name" --max-train-episodes "$episodes" \
    --max-steps "$steps" --threads "$threads" ${flags[$name]} 2>&1 | tee -a "$out/$name.log" | grep -E "val mAP|error" || true
  [[ -f "$out/$name/model.pt" ]] || { echo "variant $name did not finish (see $out/$name.log)" >&2; exit 1; }
done

{
  echo "| variant | rgb | crops | augmentation | val mAP@0.25 | val mAP@0.5 |"
  echo "|---|---|---|---|---|---|"
  for name in rgb_object_aug no_rgb sliding no_aug; do
    row=$(grep '^val,' "$out/$name/log.csv" | tail -1)
    map25=$(echo "$row" | awk -F, '{printf "%.3f", $(NF-1)}')
    map50=$(echo "$row" | awk -F, '{printf "%.3f", $NF}')
    rgb=yes; crops=object-centred; aug=yes
    [[ $name == no_rgb ]] && rgb=no
    [[ $name == sliding ]] && crops=sliding
    [[ $name == no_aug ]] && aug=no
    echo "| $name | $rgb | $crops | $aug | $map25 | $map50 |"
  done
} | tee "$out/table.md"
