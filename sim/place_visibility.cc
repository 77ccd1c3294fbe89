#include "sim/place_visibility.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <tbb/parallel_for.h>

#include "common/error.h"

namespace smnet::sim {
namespace {

// The parameter in [0, 1] at which the segment from `from` to `to` (a point inside or on `box`)
// enters the box; 0 when `from` is inside it.
double BoxEntry(const Box3& box, const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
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

}  // namespace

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

PlaceVisibility::PlaceVisibility(const EmbreeRenderer& renderer, const PinholeCamera& camera,
                                 const std::vector<Rigid3d>& world_from_camera)
    : renderer_(renderer), camera_(camera) {
  camera_.Check();
  centers_.reserve(world_from_camera.size());
  camera_from_world_rotations_.reserve(world_from_camera.size());
  for (const Rigid3d& pose : world_from_camera) {
    centers_.push_back(pose.translation);
    camera_from_world_rotations_.push_back(pose.rotation.toRotationMatrix().transpose());
  }
}

bool PlaceVisibility::SampleSeen(const Box3& place, const Eigen::Vector3d& point) const {
  for (size_t i = 0; i < centers_.size(); ++i) {
    const Eigen::Vector3d p = camera_from_world_rotations_[i] * (point - centers_[i]);
    if (!(p.z() > 0.0)) continue;
    const double u = camera_.fx * p.x() / p.z() + camera_.cx;
    const double v = camera_.fy * p.y() / p.z() + camera_.cy;
    if (u < -0.5 || u >= camera_.width - 0.5 || v < -0.5 || v >= camera_.height - 0.5) continue;
    const Eigen::Vector3d ray = point - centers_[i];
    const double distance = ray.norm();
    const double max_t = BoxEntry(place, centers_[i], point) * distance - kPlaceEntryMargin;
    // A camera at or inside the place sees it whatever stands there.
    if (max_t <= 0.0 || !renderer_.Occluded(centers_[i], ray / distance, max_t)) return true;
  }
  return false;
}

bool PlaceVisibility::PlaceSeen(const Box3& place, int min_samples) const {
  SMNET_CHECK_MSG(min_samples >= 1 && min_samples <= kNumPlaceSamples, "PlaceSeen needs min_samples in [1, 10]");
  const std::array<Eigen::Vector3d, kNumPlaceSamples> points = PlaceSamplePoints(place);
  int seen = 0;
  for (int k = 0; k < kNumPlaceSamples; ++k) {
    if (SampleSeen(place, points[k])) ++seen;
    if (seen >= min_samples) return true;
    if (seen + (kNumPlaceSamples - 1 - k) < min_samples) return false;
  }
  return false;
}

std::vector<bool> PlaceVisibility::PlacesSeen(const std::vector<Box3>& places, int min_samples) const {
  // One byte per place, so that parallel writes never share a word as std::vector<bool>'s bits would.
  std::vector<uint8_t> seen(places.size(), 0);
  tbb::parallel_for(size_t{0}, places.size(), [&](size_t i) { seen[i] = PlaceSeen(places[i], min_samples) ? 1 : 0; });
  return std::vector<bool>(seen.begin(), seen.end());
}

}  // namespace smnet::sim
