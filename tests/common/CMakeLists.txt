smnet_add_test(smnet_common_test
  SOURCES
    box3_test.cc
    box_iou_test.cc
    codec_corruption_test.cc
    draco_codec_test.cc
    hungarian_test.cc
    ids_test.cc
    json_io_test.cc
    nms_test.cc
    object_state_test.cc
    options_test.cc
    ply_io_test.cc
    point_cloud_ops_test.cc
    rigid_transform_test.cc
    worker_pool_test.cc
  LINKS smnet_common smnet_testing)

# Truncated and corrupted codec buffers under AddressSanitizer: ctest -L asan.
if(SMNET_ASAN_TESTS)
  smnet_add_test(smnet_codec_asan_test
    SOURCES codec_corruption_test.cc ../testing/synthetic.cc
    LINKS smnet_common_asan
    LABELS asan
    PREFIX asan.
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1")
endif()
