// A coloured point cloud stored as structure of arrays: positions (float xyz, metres) and colours (uint8 rgb).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace smnet {

using Rgb = Eigen::Matrix<uint8_t, 3, 1>;

struct PointCloud {
  // Point positions in the cloud's frame, metres.
  std::vector<Eigen::Vector3f> positions;
  // Per-point colour; either empty (no colour) or the same length as `positions`.
  std::vector<Rgb> colors;

  size_t size() const { return positions.size(); }
  bool empty() const { return positions.empty(); }
  bool HasColors() const { return !colors.empty(); }

  void Reserve(size_t n, bool with_colors);
  void Add(const Eigen::Vector3f& position, const Rgb& color);
  void Append(const PointCloud& other);

  // Throws InputError unless `colors` is empty or matches `positions` in length.
  void CheckConsistent() const;
  // Index of the first non-finite position, or -1 when every position is finite.
  int64_t FirstNonFinite() const;

  // Axis-aligned bounds (min, max) of the positions; both zero for an empty cloud.
  Eigen::Vector3f MinBound() const;
  Eigen::Vector3f MaxBound() const;

  // The points at `indices`, in that order.
  PointCloud Select(const std::vector<size_t>& indices) const;
};

}  // namespace smnet
