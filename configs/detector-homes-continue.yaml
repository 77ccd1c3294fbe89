# Second stage of the shipped detector's recipe: the first stage's model (configs/detector-homes.yaml, whose
# val mAP@25 still rose by 0.03 in its last epoch) trained 6 more epochs on the homes dataset with a second,
# lower cosine cycle, read over configs/detector.yaml:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-homes-continue.yaml \
#     --init runs/detector-homes/model.pt --dataset data/smnet-homes-2026 ...
training:
  epochs: 6
  learning_rate: 0.0005
  warmup_steps: 100
