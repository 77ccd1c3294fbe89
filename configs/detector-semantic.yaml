# VoteNet from scratch with the semantic loss at 1.0 instead of 0.1, read over configs/detector.yaml:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-semantic.yaml ...
# It labels 86% of the val boxes it finds right, against the shipped model's 64%, but learns the yaw
# poorly (median error 19° against 4.5°), so mAP@50 falls; it was not shipped (models/detector-cpu-2024.md).
loss:
  semantic_weight: 1.0
