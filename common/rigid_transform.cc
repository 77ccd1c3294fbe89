#include "common/rigid_transform.h"

#include <cmath>

namespace smnet {
namespace {

PointCloud TransformPositions(const PointCloud& cloud, const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  const Eigen::Matrix3f rf = r.cast<float>();
  const Eigen::Vector3f tf = t.cast<float>();
  PointCloud out;
  out.colors = cloud.colors;
  out.positions.resize(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) out.positions[i] = rf * cloud.positions[i] + tf;
  return out;
}

}  // namespace

Rigid3d Rigid3d::FromMatrix(const Eigen::Matrix4d& target_from_source) {
  const Eigen::Matrix3d r = target_from_source.topLeftCorner<3, 3>();
  return Rigid3d(Eigen::Quaterniond(r), target_from_source.topRightCorner<3, 1>());
}

Eigen::Matrix4d Rigid3d::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Rigid3d Rigid3d::Inverse() const {
  const Eigen::Quaterniond inv = rotation.conjugate();
  return Rigid3d(inv, -(inv * translation));
}

Rigid3d Rigid3d::operator*(const Rigid3d& b_from_a) const {
  return Rigid3d(rotation * b_from_a.rotation, rotation * b_from_a.translation + translation);
}

PointCloud Rigid3d::Apply(const PointCloud& cloud) const {
  return TransformPositions(cloud, rotation.toRotationMatrix(), translation);
}

Rigid3d Yaw3d::ToRigid() const {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())), translation);
}

Yaw3d Yaw3d::Inverse() const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  // R^T t for a rotation about z.
  const Eigen::Vector3d rt(c * translation.x() + s * translation.y(), -s * translation.x() + c * translation.y(),
                           translation.z());
  return Yaw3d(-yaw, -rt);
}

Eigen::Vector3d Yaw3d::operator*(const Eigen::Vector3d& p) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Eigen::Vector3d(c * p.x() - s * p.y(), s * p.x() + c * p.y(), p.z()) + translation;
}

Yaw3d Yaw3d::operator*(const Yaw3d& b_from_a) const {
  return Yaw3d(WrapAngle(yaw + b_from_a.yaw), (*this) * b_from_a.translation);
}

Box3 Yaw3d::Apply(const Box3& box) const {
  Box3 out = box;
  out.center = (*this) * box.center;
  out.yaw = WrapAngle(box.yaw + yaw);
  return out;
}

PointCloud Yaw3d::Apply(const PointCloud& cloud) const {
  return TransformPositions(cloud, Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                                  translation);
}

}  // namespace smnet
