#include "common/tour_views.h"

#include <cmath>
#include <string>

#include "common/error.h"
#include "common/options.h"

namespace smnet {

PinholeCamera PinholeCamera::FromFov(int width, int height, double hfov_degrees) {
  CheckOptionRange("PinholeCamera", "hfov_degrees", hfov_degrees, 1e-3, 179.0);
  PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.fx = 0.5 * width / std::tan(0.5 * hfov_degrees * M_PI / 180.0);
  camera.fy = camera.fx;
  camera.cx = 0.5 * (width - 1);
  camera.cy = 0.5 * (height - 1);
  return camera;
}

bool PinholeCamera::operator==(const PinholeCamera& other) const {
  return width == other.width && height == other.height && fx == other.fx && fy == other.fy && cx == other.cx &&
         cy == other.cy;
}

bool PinholeCamera::InImage(const Eigen::Vector3d& p_camera) const {
  if (!(p_camera.z() > 0.0)) return false;
  const double u = fx * p_camera.x() / p_camera.z() + cx;
  const double v = fy * p_camera.y() / p_camera.z() + cy;
  return u >= -0.5 && u < width - 0.5 && v >= -0.5 && v < height - 0.5;
}

void PinholeCamera::Check() const {
  CheckOptionRange("PinholeCamera", "width", width, 1, 16384);
  CheckOptionRange("PinholeCamera", "height", height, 1, 16384);
  CheckOptionPositive("PinholeCamera", "fx", fx);
  CheckOptionPositive("PinholeCamera", "fy", fy);
  CheckOptionRange("PinholeCamera", "cx", cx, -1e6, 1e6);
  CheckOptionRange("PinholeCamera", "cy", cy, -1e6, 1e6);
}

void TourViews::Check() const {
  if (world_from_camera.empty()) return;
  try {
    camera.Check();
  } catch (const OptionsError& e) {
    throw InputError(std::string("tour views: ") + e.what());
  }
  if (world_from_camera.size() > kMaxTourViews) {
    throw InputError("tour views: " + std::to_string(world_from_camera.size()) + " poses, more than " +
                     std::to_string(kMaxTourViews));
  }
  for (size_t i = 0; i < world_from_camera.size(); ++i) {
    const Rigid3d& pose = world_from_camera[i];
    const bool finite = pose.translation.allFinite() && pose.rotation.coeffs().allFinite();
    if (!finite || std::abs(pose.rotation.norm() - 1.0) > 1e-3) {
      throw InputError("tour views: pose " + std::to_string(i) +
                       (finite ? " has a rotation that is not a unit quaternion" : " is not finite"));
    }
  }
}

}  // namespace smnet
