smnet_add_test(smnet_detect_test
  SOURCES
    detector_test.cc
    pointnet_ops_test.cc
    training_crops_test.cc
    votenet_model_test.cc
  LINKS smnet_detect)

smnet_add_test(smnet_detect_metrics_test
  SOURCES
    detection_io_test.cc
    detection_metrics_test.cc
  LINKS smnet_detect_metrics)
