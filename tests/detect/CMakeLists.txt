smnet_add_test(smnet_detect_test
  SOURCES
    dense_kernels_test.cc
    detector_test.cc
    pointnet_ops_test.cc
    scan_preparation_test.cc
    scan_variants_test.cc
    training_crops_test.cc
    votenet_model_test.cc
  LINKS smnet_detect smnet_detect_tools smnet_testing)

smnet_add_test(smnet_detect_metrics_test
  SOURCES
    detection_io_test.cc
    detection_metrics_test.cc
  LINKS smnet_detect_metrics)

# The detector and matcher command lines, end to end on a tiny generated dataset.
add_test(NAME smnet_tools_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools_cli_test.sh ${CMAKE_BINARY_DIR}/bin
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_tools_cli PROPERTIES LABELS "cli" TIMEOUT 600)

# The shipped detector (models/detector-homes-2026.pt) on a freshly generated homes episode; the floors come
# from its measured recall and precision on that episode (models/detector-homes-2026.md).
smnet_add_test(smnet_detect_shipped_test
  SOURCES shipped_model_test.cc
  LINKS smnet_detect_tools smnet_testing_homes
  LABELS integration)
target_compile_definitions(smnet_detect_shipped_test PRIVATE SHIPPED_MIN_RECALL=0.41 SHIPPED_MIN_PRECISION=0.41)
