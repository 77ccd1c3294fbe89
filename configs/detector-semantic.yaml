# VoteNet from scratch with the semantic loss at 1.0 instead of 0.1, read over configs/detector.yaml:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-semantic.yaml ...
# A candidate for the next shipped detector: the shipped one labels only 64% of the test boxes it finds
# right, and a first run of this recipe validated at mAP@25 0.164 and 0.277 after epochs 0 and 1, where
# the shipped run had 0.093 and 0.146 (models/detector-cpu-2024.md).
loss:
  semantic_weight: 1.0
