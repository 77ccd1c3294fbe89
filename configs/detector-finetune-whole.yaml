# One epoch of fine-tuning of the whole network with the semantic loss at 1.0, read over
# configs/detector.yaml, from a trained model:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-finetune-whole.yaml --init MODEL ...
# Unlike configs/detector-finetune.yaml it changes the backbone, so the matchers must be retrained after it.
loss:
  semantic_weight: 1.0

training:
  epochs: 1
  learning_rate: 0.0005
  warmup_steps: 50
