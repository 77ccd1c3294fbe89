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
    pcd_io_test.cc
    pcd_open3d_test.cc
    ply_io_test.cc
    point_cloud_ops_test.cc
    rigid_transform_test.cc
  # Open3D only writes the PCD files that pcd_open3d_test.cc reads back.
  LINKS smnet_common smnet_testing Open3D::Open3D)
