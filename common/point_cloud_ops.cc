#include "common/point_cloud_ops.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <utility>

#include "common/error.h"
#include "common/options.h"

namespace smnet {

void VoxelGridOptions::Check() const { CheckOptionRange("VoxelGridOptions", "voxel_size", voxel_size, 1e-4, 10.0); }

void ReadOptions(const OptionsNode& node, VoxelGridOptions* options) { node.Get("voxel_size", &options->voxel_size); }

PointCloud VoxelDownsample(const PointCloud& cloud, const VoxelGridOptions& options) {
  options.Check();
  cloud.CheckConsistent();
  if (cloud.empty()) return PointCloud();
  const int64_t bad = cloud.FirstNonFinite();
  if (bad >= 0) throw InputError("voxel grid: point " + std::to_string(bad) + " is not finite");

  // Voxels are anchored at the frame origin so that a downsampled cloud maps to the same voxels;
  // indices are packed 21 bits per axis relative to the voxel of the minimum corner.
  constexpr int64_t kAxisLimit = int64_t{1} << 21;
  const double inv = 1.0 / options.voxel_size;
  const Eigen::Vector3d lo = (cloud.MinBound().cast<double>() * inv).array().floor();
  const Eigen::Vector3d hi = (cloud.MaxBound().cast<double>() * inv).array().floor();
  if (((hi - lo).array() >= static_cast<double>(kAxisLimit)).any()) {
    throw InputError("voxel grid: the cloud spans more than 2^21 voxels of " + std::to_string(options.voxel_size) +
                     " m along an axis");
  }

  const size_t n = cloud.size();
  SMNET_CHECK(n < (uint64_t{1} << 32));
  // (voxel key, point index) pairs; sorting them groups voxels and keeps input order within one.
  std::vector<std::pair<uint64_t, uint32_t>> keys(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d v = (cloud.positions[i].cast<double>() * inv).array().floor() - lo.array();
    keys[i].first = (static_cast<uint64_t>(v.z()) << 42) | (static_cast<uint64_t>(v.y()) << 21) |
                    static_cast<uint64_t>(v.x());
    keys[i].second = static_cast<uint32_t>(i);
  }
  std::sort(keys.begin(), keys.end());

  PointCloud out;
  const bool colored = cloud.HasColors();
  for (size_t begin = 0; begin < n;) {
    size_t end = begin + 1;
    while (end < n && keys[end].first == keys[begin].first) ++end;
    Eigen::Vector3d sum_position = Eigen::Vector3d::Zero();
    Eigen::Vector3d sum_color = Eigen::Vector3d::Zero();
    for (size_t k = begin; k < end; ++k) {
      sum_position += cloud.positions[keys[k].second].cast<double>();
      if (colored) sum_color += cloud.colors[keys[k].second].cast<double>();
    }
    const double count = static_cast<double>(end - begin);
    out.positions.push_back((sum_position / count).cast<float>());
    if (colored) out.colors.push_back((sum_color / count).array().round().cast<uint8_t>().matrix());
    begin = end;
  }
  return out;
}

struct VoxelGridAccumulator::Impl {
  struct Sum {
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    Eigen::Vector3d color = Eigen::Vector3d::Zero();
    uint32_t count = 0;
  };
  double inv_size = 0.0;
  int colored = -1;  // -1 until the first non-empty cloud fixes the colour mode
  std::unordered_map<uint64_t, Sum> voxels;
};

namespace {

// Voxel indices biased by 2^20 and packed 21 bits per axis, z most significant, so key order is
// VoxelDownsample's order.
constexpr int64_t kAccumulatorBias = int64_t{1} << 20;

}  // namespace

VoxelGridAccumulator::VoxelGridAccumulator(const VoxelGridOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->inv_size = 1.0 / options.voxel_size;
}
VoxelGridAccumulator::~VoxelGridAccumulator() = default;
VoxelGridAccumulator::VoxelGridAccumulator(VoxelGridAccumulator&&) noexcept = default;
VoxelGridAccumulator& VoxelGridAccumulator::operator=(VoxelGridAccumulator&&) noexcept = default;

void VoxelGridAccumulator::Add(const PointCloud& cloud) {
  cloud.CheckConsistent();
  if (cloud.empty()) return;
  const int colored = cloud.HasColors() ? 1 : 0;
  if (impl_->colored >= 0 && impl_->colored != colored) {
    throw InputError("voxel grid: a cloud " + std::string(colored ? "with" : "without") +
                     " colours added to a grid of clouds " + (colored ? "without" : "with") + " them");
  }
  const int64_t bad = cloud.FirstNonFinite();
  if (bad >= 0) throw InputError("voxel grid: point " + std::to_string(bad) + " is not finite");
  // Check every point before changing the grid, so a rejected cloud leaves it untouched.
  std::vector<uint64_t> keys(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d v = (cloud.positions[i].cast<double>() * impl_->inv_size).array().floor();
    if ((v.array().abs() >= static_cast<double>(kAccumulatorBias)).any()) {
      throw InputError("voxel grid: point " + std::to_string(i) + " is more than 2^20 voxels from the origin");
    }
    const Eigen::Matrix<uint64_t, 3, 1> k = (v.array() + static_cast<double>(kAccumulatorBias)).cast<uint64_t>();
    keys[i] = (k.z() << 42) | (k.y() << 21) | k.x();
  }
  impl_->colored = colored;
  for (size_t i = 0; i < cloud.size(); ++i) {
    Impl::Sum& sum = impl_->voxels[keys[i]];
    sum.position += cloud.positions[i].cast<double>();
    if (colored) sum.color += cloud.colors[i].cast<double>();
    ++sum.count;
  }
}

size_t VoxelGridAccumulator::num_voxels() const { return impl_->voxels.size(); }

PointCloud VoxelGridAccumulator::Result() const {
  std::vector<std::pair<uint64_t, const Impl::Sum*>> sorted;
  sorted.reserve(impl_->voxels.size());
  for (const auto& [key, sum] : impl_->voxels) sorted.emplace_back(key, &sum);
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  PointCloud out;
  out.Reserve(sorted.size(), impl_->colored == 1);
  for (const auto& [key, sum] : sorted) {
    out.positions.push_back((sum->position / sum->count).cast<float>());
    if (impl_->colored == 1) out.colors.push_back((sum->color / sum->count).array().round().cast<uint8_t>().matrix());
  }
  return out;
}

std::vector<size_t> PointsInBox(const PointCloud& cloud, const Box3& box) {
  std::vector<size_t> inside;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (box.Contains(cloud.positions[i].cast<double>())) inside.push_back(i);
  }
  return inside;
}

PointCloud CropToBox(const PointCloud& cloud, const Box3& box) { return cloud.Select(PointsInBox(cloud, box)); }

}  // namespace smnet
