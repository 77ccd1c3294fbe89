#include "common/point_cloud.h"

#include <cmath>
#include <string>

#include "common/error.h"

namespace smnet {

void PointCloud::Reserve(size_t n, bool with_colors) {
  positions.reserve(n);
  if (with_colors) colors.reserve(n);
}

void PointCloud::Add(const Eigen::Vector3f& position, const Rgb& color) {
  positions.push_back(position);
  colors.push_back(color);
}

void PointCloud::Append(const PointCloud& other) {
  if (!empty() && HasColors() != other.HasColors() && !other.empty()) {
    throw InputError("cannot append a cloud " + std::string(other.HasColors() ? "with" : "without") +
                     " colours to one " + (HasColors() ? "with" : "without"));
  }
  const bool colored = empty() ? other.HasColors() : HasColors();
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  if (colored) colors.insert(colors.end(), other.colors.begin(), other.colors.end());
}

void PointCloud::CheckConsistent() const {
  if (!colors.empty() && colors.size() != positions.size()) {
    throw InputError("point cloud has " + std::to_string(positions.size()) + " positions but " +
                     std::to_string(colors.size()) + " colours");
  }
}

int64_t PointCloud::FirstNonFinite() const {
  for (size_t i = 0; i < positions.size(); ++i) {
    if (!positions[i].allFinite()) return static_cast<int64_t>(i);
  }
  return -1;
}

Eigen::Vector3f PointCloud::MinBound() const {
  if (empty()) return Eigen::Vector3f::Zero();
  Eigen::Vector3f lo = positions[0];
  for (const auto& p : positions) lo = lo.cwiseMin(p);
  return lo;
}

Eigen::Vector3f PointCloud::MaxBound() const {
  if (empty()) return Eigen::Vector3f::Zero();
  Eigen::Vector3f hi = positions[0];
  for (const auto& p : positions) hi = hi.cwiseMax(p);
  return hi;
}

PointCloud PointCloud::Select(const std::vector<size_t>& indices) const {
  PointCloud out;
  out.Reserve(indices.size(), HasColors());
  for (size_t i : indices) {
    SMNET_CHECK(i < size());
    out.positions.push_back(positions[i]);
    if (HasColors()) out.colors.push_back(colors[i]);
  }
  return out;
}

}  // namespace smnet
