// A streaming voxel grid that lets through the first point of each voxel and drops every later one, so a
// tour that is uploaded while it is walked sends each voxel exactly once.
#pragma once

#include <cstdint>
#include <unordered_set>

#include "common/point_cloud.h"
#include "common/point_cloud_ops.h"

namespace smnet::client {

// Voxels are cubes of VoxelGridOptions::voxel_size metres anchored at the frame origin (voxel i along an
// axis covers [i s, (i + 1) s)), the grid of VoxelDownsample. Unlike VoxelDownsample, which averages a
// voxel's points, this keeps the first point that falls in a voxel: a mean would only be final once the
// whole tour is known, and the tour's chunks are published while it is still being walked.
class FirstPointVoxelFilter {
 public:
  explicit FirstPointVoxelFilter(const VoxelGridOptions& options = {});

  // True when `position` (metres) is the first point of its voxel, which is then marked as emitted. Throws
  // InputError for a non-finite position or one more than 2^20 voxels from the origin along an axis.
  bool Insert(const Eigen::Vector3f& position);
  // The points of `cloud` that are first in their voxel, in input order (colours kept when it has them).
  PointCloud Filter(const PointCloud& cloud);

  size_t num_voxels() const { return voxels_.size(); }

 private:
  double inverse_voxel_size_;
  std::unordered_set<uint64_t> voxels_;
};

}  // namespace smnet::client
