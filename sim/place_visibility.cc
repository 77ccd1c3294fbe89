#include "sim/place_visibility.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <tbb/parallel_for.h>

#include "common/error.h"

namespace smnet::sim {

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
    if (!camera_.InImage(camera_from_world_rotations_[i] * (point - centers_[i]))) continue;
    const Eigen::Vector3d ray = point - centers_[i];
    const double distance = ray.norm();
    const double max_t = SegmentEntry(place, centers_[i], point) * distance - kPlaceEntryMargin;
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
