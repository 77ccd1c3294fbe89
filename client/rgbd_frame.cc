#include "client/rgbd_frame.h"

#include <cmath>
#include <sstream>
#include <string>

#include "common/error.h"
#include "common/options.h"

namespace smnet::client {

PointCloud UnprojectFrame(const RgbdFrame& frame, const PinholeCamera& camera, const Rigid3d& world_from_camera,
                          double max_height_above_camera) {
  if (frame.width != camera.width || frame.height != camera.height) {
    std::ostringstream message;
    message << "RGB-D frame of " << frame.width << "x" << frame.height << " pixels for a camera of " << camera.width
            << "x" << camera.height;
    throw InputError(message.str());
  }
  const size_t num_pixels = static_cast<size_t>(frame.width) * static_cast<size_t>(frame.height);
  if (frame.depth_mm.size() != num_pixels || frame.color.size() != num_pixels) {
    throw InputError("RGB-D frame of " + std::to_string(frame.width) + "x" + std::to_string(frame.height) + ": " +
                     std::to_string(frame.depth_mm.size()) + " depth and " + std::to_string(frame.color.size()) +
                     " colour values, expected " + std::to_string(num_pixels) + " of each");
  }
  const Eigen::Vector4d q = world_from_camera.rotation.coeffs();
  if (!q.allFinite() || !world_from_camera.translation.allFinite()) {
    throw InputError("RGB-D frame: world_from_camera is not finite");
  }
  const Eigen::Matrix3f rotation = world_from_camera.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f translation = world_from_camera.translation.cast<float>();
  const float max_z = static_cast<float>(world_from_camera.translation.z() + max_height_above_camera);
  PointCloud cloud;
  for (int v = 0; v < frame.height; ++v) {
    const float y_slope = static_cast<float>((v - camera.cy) / camera.fy);
    for (int u = 0; u < frame.width; ++u) {
      const size_t index = static_cast<size_t>(v) * static_cast<size_t>(frame.width) + static_cast<size_t>(u);
      const uint16_t depth_mm = frame.depth_mm[index];
      if (depth_mm == 0) continue;
      const float d = static_cast<float>(depth_mm) * 0.001f;
      const Eigen::Vector3f p_camera(static_cast<float>((u - camera.cx) / camera.fx) * d, y_slope * d, d);
      const Eigen::Vector3f p_world = rotation * p_camera + translation;
      if (p_world.z() > max_z) continue;
      cloud.Add(p_world, frame.color[index]);
    }
  }
  return cloud;
}

}  // namespace smnet::client
