// Operations on whole point clouds: voxel-grid downsampling and cropping to a box.
#pragma once

#include <memory>
#include <vector>

#include "common/box3.h"
#include "common/point_cloud.h"

namespace smnet {

class OptionsNode;

struct VoxelGridOptions {
  // Edge of a cubic voxel, metres; the paper's 3 cm grid.
  double voxel_size = 0.03;
  void Check() const;
};
void ReadOptions(const OptionsNode& node, VoxelGridOptions* options);

// One point per occupied voxel at the mean position and mean colour (rounded) of its points.
// Output is ordered by voxel (z-major, then y, then x, ascending), so the result depends only on
// the set of input points per voxel and is exactly idempotent. Throws InputError on non-finite
// points or a cloud so large that voxel indices exceed 2^21 per axis.
PointCloud VoxelDownsample(const PointCloud& cloud, const VoxelGridOptions& options = {});

// Streams points into a voxel grid anchored at the frame origin and gives the same cloud as
// VoxelDownsample of everything added (up to summation order), holding one entry per voxel
// instead of every point: for tours accumulated frame by frame.
class VoxelGridAccumulator {
 public:
  explicit VoxelGridAccumulator(const VoxelGridOptions& options = {});
  ~VoxelGridAccumulator();
  VoxelGridAccumulator(VoxelGridAccumulator&&) noexcept;
  VoxelGridAccumulator& operator=(VoxelGridAccumulator&&) noexcept;

  // Adds `cloud`; throws InputError on non-finite points, points beyond 2^20 voxels from the
  // origin, or a colour mode different from earlier clouds.
  void Add(const PointCloud& cloud);
  size_t num_voxels() const;
  // One point per voxel at the mean position and rounded mean colour, ordered as VoxelDownsample orders.
  PointCloud Result() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Indices of the points inside `box` (faces included), in input order.
std::vector<size_t> PointsInBox(const PointCloud& cloud, const Box3& box);

// The points inside `box` (faces included), in input order.
PointCloud CropToBox(const PointCloud& cloud, const Box3& box);

}  // namespace smnet
