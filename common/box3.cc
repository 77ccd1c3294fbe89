#include "common/box3.h"

#include <cmath>

namespace smnet {

bool Box3::IsValid() const {
  return center.allFinite() && size.allFinite() && std::isfinite(yaw) && (size.array() > 0.0).all();
}

std::array<Eigen::Vector2d, 4> Box3::BevCorners() const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double hx = 0.5 * size.x(), hy = 0.5 * size.y();
  const std::array<Eigen::Vector2d, 4> local = {Eigen::Vector2d(hx, hy), Eigen::Vector2d(-hx, hy),
                                                Eigen::Vector2d(-hx, -hy), Eigen::Vector2d(hx, -hy)};
  std::array<Eigen::Vector2d, 4> corners;
  for (int i = 0; i < 4; ++i) {
    corners[i] = Eigen::Vector2d(center.x() + c * local[i].x() - s * local[i].y(),
                                 center.y() + s * local[i].x() + c * local[i].y());
  }
  return corners;
}

std::array<Eigen::Vector3d, 8> Box3::Corners() const {
  const auto bev = BevCorners();
  std::array<Eigen::Vector3d, 8> corners;
  for (int i = 0; i < 4; ++i) {
    corners[i] = Eigen::Vector3d(bev[i].x(), bev[i].y(), ZMin());
    corners[i + 4] = Eigen::Vector3d(bev[i].x(), bev[i].y(), ZMax());
  }
  return corners;
}

Eigen::Vector3d Box3::ToBoxFrame(const Eigen::Vector3d& point) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const Eigen::Vector3d d = point - center;
  return Eigen::Vector3d(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
}

bool Box3::Contains(const Eigen::Vector3d& point, double margin) const {
  const Eigen::Vector3d local = ToBoxFrame(point);
  return (local.array().abs() <= (0.5 * size.array() + margin)).all();
}

double WrapAngle(double radians) {
  const double two_pi = 2.0 * M_PI;
  double wrapped = std::fmod(radians + M_PI, two_pi);
  if (wrapped < 0.0) wrapped += two_pi;
  return wrapped - M_PI;
}

}  // namespace smnet
