# The heading-class loss at 3.0 instead of 1.0, layered with a fine-tuning file, to train the yaw back into the
# semantic-1.0 model (the shipped recipe), whose heading loss stayed near chance:
#   smnet-train detector --config configs/detector.yaml --config configs/detector-finetune-whole.yaml \
#     --config configs/detector-heading.yaml --init MODEL ...
# Neither this nor its fixed-backbone variant brought the yaw back (models/detector-cpu-2024.md).
loss:
  heading_class_weight: 3.0
