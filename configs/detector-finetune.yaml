# Fine-tuning of a trained detector's voting and proposal modules, read over configs/detector.yaml:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-finetune.yaml --init MODEL ...
# The backbone stays fixed, so the seed features (the matchers' descriptors) do not change and the shipped
# matchers stay valid. The semantic loss weighs 1.0: the model trained at 0.1 (shipped until 2026-12-17)
# found 88% of the test boxes but labelled only 64% of those right. Two such runs of it did not replace it.
loss:
  semantic_weight: 1.0

training:
  freeze_backbone: true
  epochs: 2
  learning_rate: 0.0005
  warmup_steps: 50
