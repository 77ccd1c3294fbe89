#!/usr/bin/env bash
# End-to-end test of the detector and matcher command lines on a tiny generated dataset and a tiny
# model: smnet-train detector (its resumption and fine-tuning), smnet-detect on a cloud and on a split,
# smnet-eval detect (dataset and JSON files), smnet-train matcher, smnet-eval match and tables, bad input.
set -euo pipefail
bin=$1
configs=$(cd "$(dirname "$0")/../../configs" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
data=$work/data

"$bin/smnet-sim" generate --split train --episodes 1 --seed 3 --preset small --out "$data" 2>/dev/null
"$bin/smnet-sim" generate --split val --episodes 1 --seed 3 --preset small --out "$data" 2>/dev/null
"$bin/smnet-sim" generate --split test --episodes 1 --seed 3 --preset small --out "$data" 2>/dev/null

# A network small enough to train in seconds.
cat > "$work/tiny.yaml" <<'YAML'
model:
  sa1: {num_centroids: 256, radius: 0.3, num_samples: 16, mlp: [16, 16, 32]}
  sa2: {num_centroids: 128, radius: 0.5, num_samples: 16, mlp: [32, 32, 64]}
  sa3: {num_centroids: 64, radius: 0.9, num_samples: 8, mlp: [32, 32, 64]}
  sa4: {num_centroids: 32, radius: 1.4, num_samples: 8, mlp: [32, 32, 64]}
  fp1_mlp: [64, 64]
  fp2_mlp: [64, 64]
  num_proposals: 32
  proposal_mlp: [32, 32, 32]
crop: {num_points: 1024}
training: {epochs: 2, batch_size: 4, warmup_steps: 2, log_every_steps: 2, val_scenes: 1, threads: 1}
val_detector: {window_points: 1024, score_threshold: 0.05, nms: {iou_threshold: 0.25, class_aware: true}}
detector: {window_points: 1024, score_threshold: 0.0, descriptor: seeds}
YAML
train() { "$bin/smnet-train" detector --dataset "$data" --out "$work/run" --config "$work/tiny.yaml" "$@"; }
train --epochs 1 2>"$work/log1"
train 2>"$work/log2"
grep -q "resuming detector training" "$work/log2" || fail "the second run did not resume: $(tail -3 "$work/log2")"
[ -f "$work/run/model.pt" ] || fail "no model.pt"
[ "$(grep -c '^val,' "$work/run/log.csv")" = 2 ] || fail "log.csv should hold one val row per epoch"
model=$work/run/model.pt
# Fine-tuning: a second config file layered over the first, the initial model from --init.
printf 'training: {freeze_backbone: true, epochs: 1}\n' >"$work/finetune.yaml"
"$bin/smnet-train" detector --dataset "$data" --out "$work/tuned" --config "$work/tiny.yaml" \
  --config "$work/finetune.yaml" --init "$model" 2>"$work/tuned.log" || fail "fine-tuning failed: $(tail -2 "$work/tuned.log")"
grep -q "its backbone fixed" "$work/tuned.log" || fail "the fine-tuning did not fix the backbone: $(tail -3 "$work/tuned.log")"
[ -f "$work/tuned/model.pt" ] || fail "the fine-tuning wrote no model.pt"

"$bin/smnet-detect" "$data/test-00000/a.drc" --model "$model" --config "$work/tiny.yaml" --out "$work/dets.json" 2>/dev/null
grep -q '"schema": "smnet.detections"' "$work/dets.json" || fail "smnet-detect wrote no detections file"
# A mesh PLY as reconstruction tools write it (vertices with colours, then faces), 2 cm over a 4 x 4 m
# floor tilted by 3 degrees, 5 cm below z = 0: read as its vertices, levelled and its floor found.
{
  n=200
  printf 'ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n' $((n * n))
  printf 'property uchar red\nproperty uchar green\nproperty uchar blue\nelement face %d\n' $(((n - 1) * (n - 1)))
  printf 'property list uchar int vertex_indices\nend_header\n'
  awk -v n=$n 'BEGIN { for (j = 0; j < n; j++) for (i = 0; i < n; i++) printf "%.3f %.3f %.4f 120 100 80\n", i * 0.02, j * 0.02, i * 0.02 * 0.0524 - 0.05;
                       for (j = 0; j + 1 < n; j++) for (i = 0; i + 1 < n; i++) printf "4 %d %d %d %d\n", j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i }'
} >"$work/mesh.ply"
"$bin/smnet-detect" "$work/mesh.ply" --model "$model" --config "$work/tiny.yaml" --out "$work/mesh.json" \
  --log-level info 2>"$work/mesh.log" || fail "smnet-detect on a mesh PLY failed: $(tail -2 "$work/mesh.log")"
grep -q "scan: 40000 points" "$work/mesh.log" || fail "the mesh's vertices were not read: $(tail -2 "$work/mesh.log")"
grep -Eq "tilt 3(\.[0-9]+)? deg \(levelled\)" "$work/mesh.log" || fail "the tilted mesh was not levelled: $(tail -2 "$work/mesh.log")"
"$bin/smnet-eval" detect --dataset "$data" --split test --model "$model" --config "$work/tiny.yaml" \
  --save-pred "$work/pred.json" --save-gt "$work/gt.json" >"$work/eval1" 2>/dev/null
grep -q "mAP@25" "$work/eval1" || fail "no mAP in: $(cat "$work/eval1")"
"$bin/smnet-eval" detect --pred "$work/pred.json" --gt "$work/gt.json" >"$work/eval2" 2>/dev/null
diff <(grep mAP "$work/eval1") <(grep mAP "$work/eval2") >/dev/null || fail "the JSON files do not score as the run did"

for split in train test; do
  "$bin/smnet-detect" --dataset "$data" --split "$split" --model "$model" --config "$work/tiny.yaml" \
    --out "$work/maps-$split.json" 2>/dev/null
done
[ ! -e "$work/maps-test.json.partial" ] || fail "smnet-detect left its partial file behind"
# A partial file is resumed; a finished output is not, so that a rerun with other options detects again.
cp "$work/maps-test.json" "$work/again.json.partial"
"$bin/smnet-detect" --dataset "$data" --split test --model "$model" --config "$work/tiny.yaml" \
  --out "$work/again.json" 2>"$work/again.log"
grep -q "2 tours already detected" "$work/again.log" || fail "the partial file was not resumed: $(tail -2 "$work/again.log")"
"$bin/smnet-detect" --dataset "$data" --split test --model "$model" --config "$work/tiny.yaml" \
  --out "$work/again.json" 2>"$work/again.log"
! grep -q "resuming" "$work/again.log" || fail "a finished output was resumed: $(tail -2 "$work/again.log")"
# The untrained model finds nothing real, so the matchers learn from ground-truth-box maps (GTbox style).
for split in train test; do
  "$bin/smnet-detect" --dataset "$data" --split "$split" --model "$model" --config "$work/tiny.yaml" --gt-boxes \
    --out "$work/gtbox-$split.json" 2>/dev/null
done
mkdir "$work/models"
"$bin/smnet-train" matcher --kind mahalanobis --dataset "$data" --maps "$work/gtbox-train.json" \
  --out "$work/models/mahalanobis.json" 2>/dev/null
for kind in h1l sinkhorn smnet; do  # 3D-SMNet with the shipped sizes
  sizes=()
  [ "$kind" = smnet ] && sizes=(--config "$configs/matcher-smnet.yaml")
  "$bin/smnet-train" matcher --kind "$kind" --dataset "$data" --maps "$work/gtbox-train.json" --epochs 2 "${sizes[@]}" \
    --out "$work/models/matcher-$kind.pt" 2>"$work/matcher-$kind.log" || fail "smnet-train matcher $kind: $(tail -2 "$work/matcher-$kind.log")"
done
grep -aq "attention_mlp: \[64, 32, 1\]" "$work/models/matcher-smnet.pt" ||
  fail "the attention_mlp of configs/matcher-smnet.yaml is not in the model file"
"$bin/smnet-eval" match --dataset "$data" --maps "$work/maps-test.json" --matcher h-l2 --matcher gt-match \
  --matcher "$work/models/matcher-smnet.pt" --csv "$work/match.csv" >"$work/match" 2>/dev/null
grep -q "| 3D-SMNet |" "$work/match" || fail "no 3D-SMNet row in: $(cat "$work/match")"
"$bin/smnet-eval" tables --dataset "$data" --maps "$work/maps-test.json" --gt-maps "$work/gtbox-test.json" \
  --models "$work/models" --out "$work/tables" >/dev/null 2>&1
for f in table1.md table3.md supercategories.md states.md all.csv matching_pr.png; do
  [ -s "$work/tables/$f" ] || fail "tables did not write $f"
done
grep -q "| GTbox |" "$work/tables/table1.md" || fail "Table 1 has no GTbox row"

# Bad input: a clear message and a non-zero exit, never a crash.
expect_error() {
  local pattern=$1; shift
  if "$@" >"$work/out" 2>&1; then fail "accepted: $*"; fi
  grep -q -- "$pattern" "$work/out" || fail "no '$pattern' in: $(cat "$work/out")"
}
printf 'not a model' >"$work/garbage.pt"
expect_error "garbage.pt" "$bin/smnet-detect" "$data/test-00000/a.drc" --model "$work/garbage.pt" --config "$work/tiny.yaml" --out "$work/x.json"
expect_error "freeze_backbone needs init_model" "$bin/smnet-train" detector --dataset "$data" --out "$work/x" \
  --config "$work/tiny.yaml" --config "$work/finetune.yaml"
expect_error "garbage.pt" "$bin/smnet-train" detector --dataset "$data" --out "$work/x" --config "$work/tiny.yaml" \
  --init "$work/garbage.pt"
expect_error "not a matcher model" "$bin/smnet-eval" match --dataset "$data" --maps "$work/maps-test.json" --matcher "$model"
expect_error "go together" "$bin/smnet-eval" detect --pred "$work/pred.json"
expect_error "lack the tours of episode val-00000" "$bin/smnet-eval" match --dataset "$data" --split val --maps "$work/maps-test.json" --matcher h-l2
expect_error "mahalanobis.json: missing" "$bin/smnet-eval" tables --dataset "$data" --maps "$work/maps-test.json" --models "$work"
# Maps without a single detection (every score is below 1) give the matcher nothing to learn from. (The tiny
# model's own maps may or may not hold a matched pair: its training is not bitwise repeatable across machines.)
sed 's/score_threshold: 0.0,/score_threshold: 1.0,/' "$work/tiny.yaml" >"$work/silent.yaml"
"$bin/smnet-detect" --dataset "$data" --split train --model "$model" --config "$work/silent.yaml" \
  --out "$work/maps-silent.json" 2>/dev/null
expect_error "contradicts --kind" "$bin/smnet-train" matcher --kind sinkhorn --dataset "$data" \
  --maps "$work/gtbox-train.json" --config "$configs/matcher-smnet.yaml" --out "$work/x.pt"
expect_error "do not apply to --kind mahalanobis" "$bin/smnet-train" matcher --kind mahalanobis --dataset "$data" \
  --maps "$work/gtbox-train.json" --config "$configs/matcher-smnet.yaml" --out "$work/x.json"
expect_error "hold no descriptors" "$bin/smnet-train" matcher --kind h1l --dataset "$data" --maps "$work/maps-silent.json" --out "$work/x.pt"
# The server's change step over the split, scored object by object (H-L2: the tiny model's descriptors are
# not the shipped matcher's).
printf 'service:\n  matcher: h-l2\n' >"$work/server.yaml"
"$bin/smnet-eval" changes --dataset "$data" --split test --maps "$work/maps-test.json" --out "$work/changes" \
  --server-config "$work/server.yaml" \
  >"$work/changes.txt" 2>/dev/null || fail "smnet-eval changes failed"
grep -q "Object-level change accuracy" "$work/changes.txt" || fail "no accuracy in: $(cat "$work/changes.txt")"
grep -q '"format": "smnet.change_score"' "$work/changes/changes.json" || fail "no changes.json"
[ -s "$work/changes/reliability.png" ] || fail "no reliability.png"
# The reports it wrote, scored as a server's reports, agree object for object with the change step's score.
"$bin/smnet-eval" changes --dataset "$data" --split test --reports "$work/changes/reports" \
  >"$work/reports.txt" 2>/dev/null || fail "smnet-eval changes --reports failed"
[ "$(grep "Object-level" "$work/changes.txt")" = "$(grep "Object-level" "$work/reports.txt")" ] ||
  fail "the written reports score otherwise: $(grep "Object-level" "$work/changes.txt") / $(grep "Object-level" "$work/reports.txt")"
expect_error "no report of episode test-00000" "$bin/smnet-eval" changes --dataset "$data" --split test --reports "$work"
expect_error "give --episode and --report, or --dataset and one of --maps and --reports" "$bin/smnet-eval" changes --dataset "$data"
expect_error "other model options" train --no-color
echo "detector and matcher CLIs: all checks passed"
