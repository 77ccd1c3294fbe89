smnet_add_test(smnet_detect_test
  SOURCES
    pointnet_ops_test.cc
    training_crops_test.cc
    votenet_model_test.cc
  LINKS smnet_detect)
