# Fine-tuning of a trained detector's voting and proposal modules, read over configs/detector.yaml:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-finetune.yaml --init MODEL ...
# The backbone stays fixed, so the seed features (the matchers' descriptors) do not change and the shipped
# matchers stay valid. The semantic loss weighs 1.0 instead of VoteNet's 0.1: the shipped model finds 88%
# of the test boxes but labels only 64% of those right. Two such runs did not replace it (models/ card).
loss:
  semantic_weight: 1.0

training:
  freeze_backbone: true
  epochs: 2
  learning_rate: 0.0005
  warmup_steps: 50
