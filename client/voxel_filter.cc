#include "client/voxel_filter.h"

#include <cmath>
#include <sstream>

#include "common/error.h"

namespace smnet::client {
namespace {

// Voxel indices are offset by 2^20 and packed 21 bits per axis.
constexpr int64_t kAxisOffset = int64_t{1} << 20;

}  // namespace

FirstPointVoxelFilter::FirstPointVoxelFilter(const VoxelGridOptions& options) {
  options.Check();
  inverse_voxel_size_ = 1.0 / options.voxel_size;
}

bool FirstPointVoxelFilter::Insert(const Eigen::Vector3f& position) {
  uint64_t key = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const double scaled = std::floor(static_cast<double>(position[axis]) * inverse_voxel_size_);
    if (!(scaled >= -static_cast<double>(kAxisOffset) && scaled < static_cast<double>(kAxisOffset))) {
      std::ostringstream message;
      message << "voxel grid: point (" << position.x() << ", " << position.y() << ", " << position.z() << ") "
              << (std::isfinite(position[axis]) ? "is more than 2^20 voxels from the origin" : "is not finite");
      throw InputError(message.str());
    }
    key |= static_cast<uint64_t>(static_cast<int64_t>(scaled) + kAxisOffset) << (21 * axis);
  }
  return voxels_.insert(key).second;
}

PointCloud FirstPointVoxelFilter::Filter(const PointCloud& cloud) {
  cloud.CheckConsistent();
  PointCloud kept;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!Insert(cloud.positions[i])) continue;
    kept.positions.push_back(cloud.positions[i]);
    if (cloud.HasColors()) kept.colors.push_back(cloud.colors[i]);
  }
  return kept;
}

}  // namespace smnet::client
