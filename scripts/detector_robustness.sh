#!/usr/bin/env bash
# The detector on variants of a split's tours that look like other people's scans (sparser, tilted, shifted,
# noisy, with stray points), with and without the scan preparation: one Markdown table of mAP@25 / mAP@50.
# Usage: scripts/detector_robustness.sh DATASET SPLIT EPISODES MODEL OUT_DIR
# VARIANTS and SECTIONS (space-separated) pick a subset of the rows.
set -euo pipefail
dataset=$1 split=$2 episodes=$3 model=$4 out=$5
bin=${SMNET_BIN:-build/bin}
mkdir -p "$out"
read -r -a variants <<< "${VARIANTS:-none spacing=0.06 spacing=0.1 tilt=4,seed=1 floor=-0.6,outliers=0.01 tilt=3,noise=0.01,outliers=0.005,spacing=0.05}"
read -r -a sections <<< "${SECTIONS:-val_detector val_detector_unprepared}"
{
  echo "| variant | section | mAP@25 | mAP@50 |"
  echo "|---|---|---|---|"
} > "$out/robustness.md"
for v in "${variants[@]}"; do
  for section in "${sections[@]}"; do
    name="${section}_${v//[=,]/_}"
    "$bin/smnet-eval" --log-level warn detect --dataset "$dataset" --split "$split" --max-episodes "$episodes" \
      --model "$model" --section "$section" --variant "$v" --report "$out/$name.txt" > /dev/null
    map25=$(awk '$1 == "mAP@25" {print $2; exit}' "$out/$name.txt")
    map50=$(awk '$1 == "mAP@50" {print $2; exit}' "$out/$name.txt")
    echo "| $v | $section | $map25 | $map50 |" >> "$out/robustness.md"
    echo "$v $section $map25 $map50"
  done
done
