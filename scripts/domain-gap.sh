#!/usr/bin/env bash
# The domain-gap ablation of the detector card: the detector trained on the old generator (procedural
# objects, ideal capture: models/detector-cpu-2024.pt) and on the new one (models/detector-homes-2026.pt),
# each scored with configs/detector.yaml's val_detector on
#   homes          the homes test split (scripts/make-dataset.sh homes: realistic capture, last quarter
#                  reconstructed),
#   reconstructed  the same test episodes, every one delivered as TSDF mesh vertices (capture reconstructed),
#   messy          the homes test split tilted by 3 degrees with 1 cm noise, stray points and 5 cm spacing,
#   procedural     the old generator's test split (scripts/make-dataset.sh procedural),
# into one Markdown table of mAP@25 / mAP@50. The two extra test sets are generated here (resumable).
# Usage: scripts/domain-gap.sh [EPISODES] [OUT_DIR]   (the first EPISODES test episodes of each set)
set -euo pipefail
cd "$(dirname "$0")/.."
episodes=${1:-8}
out=${2:-runs/domain-gap}
bin=${SMNET_BIN:-build/bin}
homes=data/smnet-homes-2026
reconstructed=data/smnet-homes-2026-reconstructed
procedural=data/smnet-medium-2024
. scripts/furniture-catalogs.sh
[[ -d $homes ]] || { echo "domain-gap: $homes is missing: bash scripts/make-dataset.sh homes" >&2; exit 2; }
"$bin/smnet-sim" generate --split test --episodes "$episodes" --seed 2024 --preset homes --capture reconstructed \
  "${furniture_catalogs[@]}" --out "$reconstructed"
"$bin/smnet-sim" generate --split test --episodes "$episodes" --seed 2024 --preset medium --out "$procedural"
mkdir -p "$out"
{
  echo "| trained on | homes mAP@25 / @50 | reconstructed | messy | procedural |"
  echo "|---|---|---|---|---|"
} > "$out/domain-gap.md"
score() {  # MODEL SET DATASET [VARIANT]: prints "mAP@25 / mAP@50"
  local report="$out/$2-$(basename "$1" .pt).txt" variant=()
  [[ $# -ge 4 ]] && variant=(--variant "$4")
  "$bin/smnet-eval" --log-level warn detect --dataset "$3" --split test --max-episodes "$episodes" \
    --model "$1" --section val_detector "${variant[@]}" --report "$report" > /dev/null
  awk '$1 == "mAP@25" {a = $2} $1 == "mAP@50" {b = $2} END {printf "%s / %s", a, b}' "$report"
}
for model in models/detector-cpu-2024.pt models/detector-homes-2026.pt; do
  name=$(basename "$model" .pt)
  row="| $name"
  row+=" | $(score "$model" homes "$homes")"
  row+=" | $(score "$model" reconstructed "$reconstructed")"
  row+=" | $(score "$model" messy "$homes" tilt=3,noise=0.01,outliers=0.005,spacing=0.05)"
  row+=" | $(score "$model" procedural "$procedural") |"
  echo "$row" | tee -a "$out/domain-gap.md"
done
