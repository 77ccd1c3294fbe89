// Rigid transforms: general SE(3) and the gravity-aligned case (yaw about +z plus translation).
// Name instances `target_from_source`: `world_from_camera * p_camera` gives p in world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/box3.h"
#include "common/point_cloud.h"

namespace smnet {

// A rotation followed by a translation (metres): p_target = rotation * p_source + translation.
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& r, const Eigen::Vector3d& t) : rotation(r.normalized()), translation(t) {}

  static Rigid3d FromMatrix(const Eigen::Matrix4d& target_from_source);
  Eigen::Matrix4d ToMatrix() const;

  Rigid3d Inverse() const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  // Composition: (c_from_b * b_from_a) maps a to c.
  Rigid3d operator*(const Rigid3d& b_from_a) const;

  PointCloud Apply(const PointCloud& cloud) const;
};

// A gravity-aligned rigid transform: rotation by `yaw` radians about +z, then `translation` metres.
// Maps a yaw-only Box3 to a yaw-only Box3, which a general Rigid3d does not.
struct Yaw3d {
  double yaw = 0.0;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Yaw3d() = default;
  Yaw3d(double yaw_radians, const Eigen::Vector3d& t) : yaw(yaw_radians), translation(t) {}

  Rigid3d ToRigid() const;
  Yaw3d Inverse() const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const;
  Yaw3d operator*(const Yaw3d& b_from_a) const;

  Box3 Apply(const Box3& box) const;
  PointCloud Apply(const PointCloud& cloud) const;
};

}  // namespace smnet
