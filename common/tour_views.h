// The camera a tour was taken with and the poses it took it at: the client knows them for episodes and RGB-D
// frames and uploads them with the tour's commit (docs/protocol.md, "Views"), so that the server can tell
// which space the tour saw (server/match/tour_geometry.h). OpenCV camera axes: x right, y down, z forward.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "common/rigid_transform.h"

namespace smnet {

// A pinhole camera without distortion; pixel (u, v) is column u and row v, pixel centres at integers.
struct PinholeCamera {
  // Image size, pixels.
  int width = 0;
  int height = 0;
  // Focal lengths and principal point, pixels.
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;

  // A camera of `width` x `height` pixels with horizontal field of view `hfov_degrees`, square pixels and
  // the principal point at the image centre; throws OptionsError for a field of view outside (0, 179].
  static PinholeCamera FromFov(int width, int height, double hfov_degrees);
  // Whether `p_camera` (camera frame, metres) lies in front of the camera and projects inside the image:
  // pixel coordinates in [-0.5, width - 0.5) x [-0.5, height - 0.5).
  bool InImage(const Eigen::Vector3d& p_camera) const;
  // Throws OptionsError naming the field that is out of range (sizes 1-16384, focal lengths > 0, finite
  // principal point).
  void Check() const;
  // Every field equal, to the last bit.
  bool operator==(const PinholeCamera& other) const;
  bool operator!=(const PinholeCamera& other) const { return !(*this == other); }
};

// Most poses one tour may declare: an hour of frames at 30 Hz, 2.7 MB on the wire.
constexpr size_t kMaxTourViews = 108'000;

// A tour's views: one camera, and its pose per frame in the tour's frame (z up, metres). No poses means
// the tour came as a plain cloud, whose visibility the server estimates from the points alone.
struct TourViews {
  PinholeCamera camera;
  std::vector<Rigid3d> world_from_camera;

  bool empty() const { return world_from_camera.empty(); }
  // Throws InputError naming what is wrong: a bad camera (when there are poses), more than kMaxTourViews
  // poses, or a pose that is not finite or whose rotation is not a unit quaternion (within 1e-3).
  void Check() const;
};

}  // namespace smnet
