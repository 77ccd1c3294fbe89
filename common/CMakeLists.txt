# The common layer: types, geometry, codec, IO, options and logging; the client SDK builds on it, so it needs
# none of the server's libraries.
set(SMNET_COMMON_SOURCES
  box3.cc
  box_iou.cc
  draco_codec.cc
  error.cc
  file_io.cc
  hungarian.cc
  ids.cc
  json_io.cc
  json_reader.cc
  logging.cc
  nms.cc
  object_map.cc
  object_state.cc
  options.cc
  pcd_io.cc
  ply_io.cc
  point_cloud.cc
  point_cloud_ops.cc
  rigid_transform.cc
  tour_views.cc
)
set(SMNET_COMMON_LINKS Eigen3::Eigen spdlog::spdlog)
set(SMNET_COMMON_PRIVATE_LINKS draco::draco ZLIB::ZLIB yaml-cpp nlohmann_json::nlohmann_json)

smnet_add_library(smnet_common
  SOURCES ${SMNET_COMMON_SOURCES}
  LINKS ${SMNET_COMMON_LINKS}
  PRIVATE_LINKS ${SMNET_COMMON_PRIVATE_LINKS})
