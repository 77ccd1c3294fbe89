// Whether a tour saw a place: line-of-sight visibility of sample points of a box from the tour's
// camera poses, with Embree occlusion rays (the truth of the change step's "unobserved" state).
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "common/rigid_transform.h"
#include "sim/renderer.h"

namespace smnet::sim {

// Distance before a place's box at which its occlusion rays stop, metres (so that the surfaces of
// an object filling its box do not count as occluders).
constexpr double kPlaceEntryMargin = 0.01;

// The views of one tour over the scene it was rendered in. A sample point of a place is seen when
// some pose has it in front of the camera (the renderer has no near or far limit) and within the
// image (pixel coordinates in [-0.5, width - 0.5) x [-0.5, height - 0.5)), and an occlusion ray
// from the camera centre towards it meets nothing before it enters the place's box, stopped
// kPlaceEntryMargin short of the box: whatever stands inside the place (the object itself, or
// another one now there) never hides it. Results depend neither on the thread count nor on the
// order of poses.
class PlaceVisibility {
 public:
  // `renderer` renders the tour's scene and `world_from_camera` holds the tour's camera poses in
  // that scene's frame; both must outlive this.
  PlaceVisibility(const EmbreeRenderer& renderer, const PinholeCamera& camera,
                  const std::vector<Rigid3d>& world_from_camera);

  // Whether `point`, inside or on the box `place` (the tour's frame), was seen from some pose.
  bool SampleSeen(const Box3& place, const Eigen::Vector3d& point) const;

  // Whether at least `min_samples` of PlaceSamplePoints(place) were seen; it stops as soon as the
  // answer is known.
  bool PlaceSeen(const Box3& place, int min_samples) const;

  // PlaceSeen for each of `places`, in parallel.
  std::vector<bool> PlacesSeen(const std::vector<Box3>& places, int min_samples) const;

 private:
  const EmbreeRenderer& renderer_;
  PinholeCamera camera_;
  // Per pose: the camera centre and the camera-from-world rotation.
  std::vector<Eigen::Vector3d> centers_;
  std::vector<Eigen::Matrix3d> camera_from_world_rotations_;
};

}  // namespace smnet::sim
