// A gravity-aligned 3D box: centre, size and yaw about +z, in metres, z up.
#pragma once

#include <array>

#include <Eigen/Core>

namespace smnet {

struct Box3 {
  // Centre of the box in its frame, metres.
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  // Full extent along the box's own x, y (after yaw) and z axes, metres; each > 0 for a valid box.
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  // Rotation about +z from the frame's x axis to the box's x axis, radians.
  double yaw = 0.0;

  double Volume() const { return size.x() * size.y() * size.z(); }
  double ZMin() const { return center.z() - 0.5 * size.z(); }
  double ZMax() const { return center.z() + 0.5 * size.z(); }

  // True when every component is finite and every size is > 0.
  bool IsValid() const;

  // The four bird's-eye corners (x, y), counter-clockwise.
  std::array<Eigen::Vector2d, 4> BevCorners() const;

  // The eight corners: the four bird's-eye corners at ZMin, then the same four at ZMax.
  std::array<Eigen::Vector3d, 8> Corners() const;

  // True when `point` lies inside or on the box (within `margin` metres of each face).
  bool Contains(const Eigen::Vector3d& point, double margin = 0.0) const;

  // `point` expressed in the box's own frame (origin at the centre, axes along the box).
  Eigen::Vector3d ToBoxFrame(const Eigen::Vector3d& point) const;
};

// Number of points PlaceSamplePoints gives per place.
constexpr int kNumPlaceSamples = 10;

// The sample points by which a place `box` counts as seen (by the generator's truth and by the server's
// sight lines), in its frame: the centre, the centres of its 8 octants (at -1/4 or +1/4 of the size along
// each of the box's axes, yaw included; x fastest, then y, then z), and the centre of its bottom face.
std::array<Eigen::Vector3d, kNumPlaceSamples> PlaceSamplePoints(const Box3& box);

// The parameter in [0, 1] at which the segment from `from` to `to` (a point inside or on `box`) enters
// the box; 0 when `from` is inside it.
double SegmentEntry(const Box3& box, const Eigen::Vector3d& from, const Eigen::Vector3d& to);

// Wraps an angle to [-pi, pi), radians.
double WrapAngle(double radians);

}  // namespace smnet
