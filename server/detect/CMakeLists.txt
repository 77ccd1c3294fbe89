# The detector layer: PointNet++ operations, VoteNet in LibTorch, sliding-window inference, metrics.
smnet_add_library(smnet_detect
  SOURCES
    pointnet_ops.cc
    training_crops.cc
    votenet_loss.cc
    votenet_model.cc
  LINKS smnet_common ${TORCH_LIBRARIES}
  PRIVATE_LINKS TBB::tbb)
