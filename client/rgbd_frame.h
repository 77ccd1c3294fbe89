// RGB-D frames as a device records them and their unprojection into world points (docs/episode_format.md):
// depth in millimetres along the optical axis, OpenCV camera axes (x right, y down, z forward), a
// `world_from_camera` pose per frame into a z-up world frame in metres.
#pragma once

#include <cstdint>
#include <vector>

#include "common/point_cloud.h"
#include "common/rigid_transform.h"
#include "common/tour_views.h"

namespace smnet::client {

// One frame: row-major depth and colour of the same size.
struct RgbdFrame {
  int width = 0;
  int height = 0;
  // Depth along the optical axis (camera z), millimetres; 0 = no hit.
  std::vector<uint16_t> depth_mm;
  // 8-bit RGB per pixel.
  std::vector<Rgb> color;
};

// The world points of every pixel with depth, in row-major pixel order: pixel (u, v) with depth d metres
// maps to world_from_camera * (d (u - cx) / fx, d (v - cy) / fy, d). Points more than
// `max_height_above_camera` metres above the camera centre (world z) are dropped, so ceilings do not crowd
// the tour. Throws InputError when the frame does not match the camera or its arrays its size, or the
// pose is not finite.
PointCloud UnprojectFrame(const RgbdFrame& frame, const PinholeCamera& camera, const Rigid3d& world_from_camera,
                          double max_height_above_camera);

}  // namespace smnet::client
