#include "common/box3.h"

#include <algorithm>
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

std::array<Eigen::Vector3d, kNumPlaceSamples> PlaceSamplePoints(const Box3& box) {
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const auto to_frame = [&](const Eigen::Vector3d& local) {
    return Eigen::Vector3d(box.center.x() + c * local.x() - s * local.y(),
                           box.center.y() + s * local.x() + c * local.y(), box.center.z() + local.z());
  };
  std::array<Eigen::Vector3d, kNumPlaceSamples> points;
  points[0] = box.center;
  for (int octant = 0; octant < 8; ++octant) {
    const Eigen::Vector3d sign((octant & 1) ? 1.0 : -1.0, (octant & 2) ? 1.0 : -1.0, (octant & 4) ? 1.0 : -1.0);
    points[1 + octant] = to_frame(0.25 * sign.cwiseProduct(box.size));
  }
  points[9] = to_frame(Eigen::Vector3d(0.0, 0.0, -0.5 * box.size.z()));
  return points;
}

double SegmentEntry(const Box3& box, const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Eigen::Vector3d a = box.ToBoxFrame(from);
  const Eigen::Vector3d d = box.ToBoxFrame(to) - a;
  double entry = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) continue;
    const double half = 0.5 * box.size[k];
    const double t0 = (-half - a[k]) / d[k];
    const double t1 = (half - a[k]) / d[k];
    entry = std::max(entry, std::min(t0, t1));
  }
  return std::min(entry, 1.0);
}

double WrapAngle(double radians) {
  const double two_pi = 2.0 * M_PI;
  double wrapped = std::fmod(radians + M_PI, two_pi);
  if (wrapped < 0.0) wrapped += two_pi;
  return wrapped - M_PI;
}

}  // namespace smnet
