#!/usr/bin/env bash
# The paper appendix's detector ablations on our data, as short runs of equal budget: colour or not,
# object-centred or sliding-window crops, augmentation or not, LR schedule or not. Each variant trains
# MAX_STEPS steps of batch 4 on the first TRAIN_EPISODES train episodes, then every model is scored the same
# way on the first VAL_EPISODES val episodes with smnet-eval detect (configs/detector.yaml's val_detector):
# mAP at 3D IoU 0.25 and 0.5, ranking each prediction by its label and, as VoteNet's evaluation does, in
# every class. Resumable: a finished variant is not trained again, an interrupted one resumes from its
# checkpoint. Usage: scripts/detector-ablations.sh [DATASET] [OUT]
#   (env: MAX_STEPS, TRAIN_EPISODES, VAL_EPISODES, THREADS)
set -euo pipefail
cd "$(dirname "$0")/.."
dataset=${1:-data/smnet-medium-2024}
out=${2:-runs/detector-ablations}
steps=${MAX_STEPS:-1500}
episodes=${TRAIN_EPISODES:-64}
val_episodes=${VAL_EPISODES:-10}
threads=${THREADS:-0}
bin=${SMNET_BIN:-build/bin}
mkdir -p "$out"

names=(rgb_object_aug no_rgb sliding no_aug no_schedule)
declare -A flags=(
  [rgb_object_aug]=""
  [no_rgb]="--no-color"
  [sliding]="--crops sliding"
  [no_aug]="--no-augment"
  [no_schedule]="--no-schedule"
)
for name in "${names[@]}"; do
  if [[ -f "$out/$name/model.pt" ]]; then continue; fi
  # shellcheck disable=SC2086
  "$bin/smnet-train" detector --dataset "$dataset" --out "$out/$name" --max-train-episodes "$episodes" \
    --max-steps "$steps" --threads "$threads" ${flags[$name]} 2>&1 | tee -a "$out/$name.log" | grep -E "val mAP|error" || true
  [[ -f "$out/$name/model.pt" ]] || { echo "variant $name did not finish (see $out/$name.log)" >&2; exit 1; }
done

# Each model's val detections once, then both rankings from the saved files.
for name in "${names[@]}"; do
  [[ -f "$out/$name/val-pred.json" ]] && continue
  "$bin/smnet-eval" detect --dataset "$dataset" --split val --max-episodes "$val_episodes" --model "$out/$name/model.pt" \
    --save-pred "$out/$name/val-pred.json.tmp" --save-gt "$out/val-gt.json" >/dev/null
  mv "$out/$name/val-pred.json.tmp" "$out/$name/val-pred.json"
done
map() {  # mAP@25 and mAP@50 of one model's saved detections: map NAME [--per-class-proposals]
  "$bin/smnet-eval" detect --pred "$out/$1/val-pred.json" --gt "$out/val-gt.json" "${@:2}" 2>/dev/null |
    awk '/^mAP@25/ {a = $2} /^mAP@50/ {b = $2} END {printf "%.3f | %.3f", a, b}'
}
{
  echo "| variant | rgb | crops | augmentation | LR schedule | mAP@25 | mAP@50 | mAP@25 (VoteNet) | mAP@50 (VoteNet) |"
  echo "|---|---|---|---|---|---|---|---|---|"
  for name in "${names[@]}"; do
    rgb=yes; crops=object-centred; aug=yes; schedule=yes
    [[ $name == no_rgb ]] && rgb=no
    [[ $name == sliding ]] && crops=sliding
    [[ $name == no_aug ]] && aug=no
    [[ $name == no_schedule ]] && schedule=no
    echo "| $name | $rgb | $crops | $aug | $schedule | $(map "$name") | $(map "$name" --per-class-proposals) |"
  done
} | tee "$out/table.md"
