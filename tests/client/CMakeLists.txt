smnet_add_test(smnet_client_test
  SOURCES
    change_picture_test.cc
    cli_test.cc
    client_testing.cc
    fake_server.cc
    png_io_test.cc
    query_client_test.cc
    report_status_test.cc
    rgbd_frame_test.cc
    tour_source_test.cc
    tour_uploader_test.cc
  LINKS smnet_client smnet_testing)
target_compile_definitions(smnet_client_test PRIVATE SMNET_CLI="$<TARGET_FILE:smnet>")
add_dependencies(smnet_client_test smnet)

# The scan layouts users already have (TUM RGB-D, ScanNet, JPEG, PCD), with images written by OpenCV; apart
# from smnet_client_test so that the TSan suite does not run uninstrumented OpenCV.
smnet_add_test(smnet_client_formats_test
  SOURCES scan_formats_test.cc client_testing.cc
  LINKS smnet_client smnet_testing ${OpenCV_LIBS})
target_include_directories(smnet_client_formats_test PRIVATE ${OpenCV_INCLUDE_DIRS})
