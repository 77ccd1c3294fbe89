# The shipped detector's recipe since 2026-12-22: detector-cpu-2024 (trained on procedural objects) fine-tuned
# as a whole on the homes dataset (scripts/make-dataset.sh homes), read over configs/detector.yaml:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-homes.yaml \
#     --init models/detector-cpu-2024.pt --dataset data/smnet-homes-2026 ...
# The backbone changes, so the matchers are retrained on the new model's object maps (scripts/train-models.sh).
training:
  epochs: 4
  learning_rate: 0.001
  warmup_steps: 100
