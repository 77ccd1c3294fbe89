# Third stage of the shipped detector's recipe: the second stage's model (configs/detector-homes-continue.yaml,
# shipped until 2026-12-24) trained 4 more epochs on all 112 homes train episodes (scripts/make-dataset.sh:
# train-00000 to train-00111, of which the first two stages saw the first 64) with a third, lower cosine
# cycle, read over configs/detector.yaml:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-homes-stage3.yaml \
#     --init runs/detector-homes-continue/model.pt --dataset data/smnet-homes-2026 ...
training:
  epochs: 4
  learning_rate: 0.0003
  warmup_steps: 100
