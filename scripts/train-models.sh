#!/usr/bin/env bash
# Trains the models smnet ships, step by step, each step resumable or skipped when its output exists:
# the detector (models/detector-homes-2026.pt: models/detector-cpu-2024.pt, trained on the procedural dataset
# as its card says, fine-tuned on the homes dataset's first 64 train episodes with configs/detector-homes.yaml
# and then configs/detector-homes-continue.yaml, then on all 112 with configs/detector-homes-stage3.yaml),
# the object maps of the
# train and test splits and the ground-truth-box maps of the test split, H-M's metric and the learned
# matchers (models/matcher-*.pt), then the detector's and the matchers' evaluation on the test split into
# runs/eval/. Run it again after an interruption.
# Usage: scripts/train-models.sh [DATASET]   (the default dataset: scripts/make-dataset.sh homes 112 8 16)
set -euo pipefail
cd "$(dirname "$0")/.."
dataset=${1:-data/smnet-homes-2026}
bin=build/bin
runs=runs
detector=models/detector-homes-2026.pt
mkdir -p models "$runs/eval"

if [[ ! -f $detector ]]; then  # 4 epochs at 1e-3 and 6 on a lower cosine cycle (64 episodes), then 4 on 112
  "$bin/smnet-train" detector --dataset "$dataset" --out "$runs/detector-homes" --config configs/detector.yaml \
    --config configs/detector-homes.yaml --init models/detector-cpu-2024.pt --max-train-episodes 64
  "$bin/smnet-train" detector --dataset "$dataset" --out "$runs/detector-homes-continue" --config configs/detector.yaml \
    --config configs/detector-homes-continue.yaml --init "$runs/detector-homes/model.pt" --max-train-episodes 64
  "$bin/smnet-train" detector --dataset "$dataset" --out "$runs/detector-homes-stage3" --config configs/detector.yaml \
    --config configs/detector-homes-stage3.yaml --init "$runs/detector-homes-continue/model.pt"
  cp "$runs/detector-homes-stage3/model.pt" "$detector"
fi

for split in train test; do  # the matchers train on train maps and are scored on test maps
  [[ -f $runs/maps-$split.done ]] && continue
  "$bin/smnet-detect" --dataset "$dataset" --split "$split" --model "$detector" --out "$runs/maps-$split.json"
  touch "$runs/maps-$split.done"
done
if [[ ! -f $runs/gtbox-test.done ]]; then
  "$bin/smnet-detect" --dataset "$dataset" --split test --model "$detector" --gt-boxes --out "$runs/gtbox-test.json"
  touch "$runs/gtbox-test.done"
fi

[[ -f models/mahalanobis.json ]] ||
  "$bin/smnet-train" matcher --kind mahalanobis --dataset "$dataset" --maps "$runs/maps-train.json" --out models/mahalanobis.json
for kind in h1l h2l h3l sinkhorn smnet; do  # configs/matcher-KIND.yaml, where there is one, sizes the network
  sizes=()
  [[ -f configs/matcher-$kind.yaml ]] && sizes=(--config "configs/matcher-$kind.yaml")
  [[ -f models/matcher-$kind.pt ]] ||
    "$bin/smnet-train" matcher --kind "$kind" --dataset "$dataset" --maps "$runs/maps-train.json" "${sizes[@]}" \
      --out "models/matcher-$kind.pt"
done

# mAP with the val_detector options (low threshold), ranking each prediction by its label (detector-test.txt)
# and in every class as VoteNet's evaluation does (detector-test-votenet.txt); OMQ of the product's object
# maps (the test maps above).
[[ -f $runs/eval/detector-test.txt ]] ||
  "$bin/smnet-eval" detect --dataset "$dataset" --split test --model "$detector" --save-gt "$runs/eval/test-boxes.json" \
    --save-pred "$runs/eval/detector-test-pred.json" --report "$runs/eval/detector-test.txt"
"$bin/smnet-eval" detect --pred "$runs/eval/detector-test-pred.json" --gt "$runs/eval/test-boxes.json" \
  --per-class-proposals --report "$runs/eval/detector-test-votenet.txt"
"$bin/smnet-eval" detect --pred "$runs/maps-test.json" --gt "$runs/eval/test-boxes.json" \
  --report "$runs/eval/detector-test-product.txt"
"$bin/smnet-eval" tables --dataset "$dataset" --split test --maps "$runs/maps-test.json" \
  --gt-maps "$runs/gtbox-test.json" --models models --out "$runs/eval/tables"
