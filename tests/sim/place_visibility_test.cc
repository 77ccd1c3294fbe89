#include "sim/place_visibility.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/sim/scene_fixtures.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A 6 m x 4 m walled room with a ceiling, and a camera at (1, 2) 1.5 m up facing +x, tilted 22.5
// degrees down: its optical axis meets the floor at x = 4.62, right on the place below.
struct Room {
  Environment environment = fixtures::WalledRoom(6.0, 4.0, /*ceiling=*/true);
  PinholeCamera camera = PinholeCamera::FromFov(320, 240, 90.0);
  std::vector<Rigid3d> poses{AgentCameraPose(1.0, 2.0, 0.0, 0.0, 1.5, 22.5)};
  // A 0.5 m cube standing on the floor straight ahead of the camera.
  Box3 place = Box3{Eigen::Vector3d(4.5, 2.0, 0.25), Eigen::Vector3d(0.5, 0.5, 0.5), 0.3};
};

TEST(PlaceSamplePoints, CentreOctantCentresAndBottomCentreFollowTheYaw) {
  const Box3 box{Eigen::Vector3d(1.0, 2.0, 0.5), Eigen::Vector3d(2.0, 1.0, 1.0), 0.5 * kPi};
  const auto points = PlaceSamplePoints(box);
  EXPECT_LT((points[0] - box.center).norm(), 1e-12);
  // Octant 0 is (-x, -y, -z) in the box's axes: its x axis is the frame's y after a quarter turn.
  EXPECT_LT((points[1] - Eigen::Vector3d(1.25, 1.5, 0.25)).norm(), 1e-12);
  EXPECT_LT((points[8] - Eigen::Vector3d(0.75, 2.5, 0.75)).norm(), 1e-12);
  EXPECT_LT((points[9] - Eigen::Vector3d(1.0, 2.0, 0.0)).norm(), 1e-12);
  for (const Eigen::Vector3d& p : points) EXPECT_TRUE(box.Contains(p, 1e-9));
}

TEST(PlaceVisibility, APlaceTheCameraLooksStraightAtIsSeen) {
  const Room room;
  const EmbreeRenderer renderer(room.environment.scene);
  const PlaceVisibility visibility(renderer, room.camera, room.poses);
  for (const Eigen::Vector3d& p : PlaceSamplePoints(room.place)) EXPECT_TRUE(visibility.SampleSeen(room.place, p));
  EXPECT_TRUE(visibility.PlaceSeen(room.place, kNumPlaceSamples));
}

TEST(PlaceVisibility, APlaceBehindAWallOrOutsideEveryFrustumIsNotSeen) {
  Room room;
  // Behind the camera, in the same room: outside the only frustum.
  const Box3 behind{Eigen::Vector3d(0.4, 2.0, 0.25), Eigen::Vector3d(0.5, 0.5, 0.5), 0.0};
  // Beyond the room's +y wall, inside the camera's horizontal field of view.
  const Box3 next_room{Eigen::Vector3d(4.5, 4.6, 0.25), Eigen::Vector3d(0.5, 0.5, 0.5), 0.0};
  {
    const EmbreeRenderer renderer(room.environment.scene);
    const PlaceVisibility visibility(renderer, room.camera, room.poses);
    EXPECT_FALSE(visibility.PlaceSeen(behind, 1));
    EXPECT_FALSE(visibility.PlaceSeen(next_room, 1));
    // A tour without poses sees nothing.
    const std::vector<Rigid3d> no_poses;
    EXPECT_FALSE(PlaceVisibility(renderer, room.camera, no_poses).PlaceSeen(room.place, 1));
  }
  // A wall across the room between the camera and the place hides it.
  fixtures::AddBoxInstance(&room.environment.scene, {3.0, 2.0, 1.25}, {0.1, 4.0, 2.5});
  const EmbreeRenderer renderer(room.environment.scene);
  const PlaceVisibility visibility(renderer, room.camera, room.poses);
  EXPECT_FALSE(visibility.PlaceSeen(room.place, 1));
}

TEST(PlaceVisibility, TheObjectStandingInItsPlaceDoesNotHideIt) {
  Room room;
  room.place.yaw = 0.0;
  SceneInstance object;
  auto mesh = std::make_shared<TriangleMesh>();
  AddBox(mesh.get(), room.place.size.cast<float>(), mesh->AddMaterial(Material()));
  object.mesh = mesh;
  object.world_from_mesh = Yaw3d(0.0, room.place.center);
  object.object_uid = 3;
  room.environment.scene.instances.push_back(object);
  const EmbreeRenderer renderer(room.environment.scene);
  const Eigen::Vector3d camera_center = room.poses[0].translation;
  const Eigen::Vector3d to_center = room.place.center - camera_center;
  // A ray all the way to the centre would stop on the object's own surface.
  ASSERT_TRUE(renderer.Occluded(camera_center, to_center.normalized(), to_center.norm() - kPlaceEntryMargin));
  const PlaceVisibility visibility(renderer, room.camera, room.poses);
  EXPECT_TRUE(visibility.SampleSeen(room.place, room.place.center));
  EXPECT_TRUE(visibility.PlaceSeen(room.place, kNumPlaceSamples));
}

TEST(PlaceVisibility, APartlyHiddenPlaceNeedsEnoughSamplesSeen) {
  Room room;
  room.place.yaw = 0.0;
  room.place.size = Eigen::Vector3d(0.5, 1.0, 0.5);
  // A plate over y in [0, 1.9] at x = 3 hides the samples at y = 1.75 (the four -y octants) and
  // leaves the centre, the bottom centre and the four +y octants (y >= 2) in view.
  fixtures::AddBoxInstance(&room.environment.scene, {3.0, 0.95, 1.25}, {0.05, 1.9, 2.5});
  const EmbreeRenderer renderer(room.environment.scene);
  const PlaceVisibility visibility(renderer, room.camera, room.poses);
  const auto points = PlaceSamplePoints(room.place);
  int seen = 0;
  for (int k = 0; k < kNumPlaceSamples; ++k) {
    const bool hidden = points[k].y() < 1.9;
    EXPECT_EQ(visibility.SampleSeen(room.place, points[k]), !hidden) << "sample " << k;
    seen += hidden ? 0 : 1;
  }
  ASSERT_EQ(seen, 6);
  EXPECT_TRUE(visibility.PlaceSeen(room.place, 6));
  EXPECT_FALSE(visibility.PlaceSeen(room.place, 7));
  // Another pose that sees the hidden side from beyond the plate completes the view.
  room.poses.push_back(AgentCameraPose(5.5, 0.5, 0.75 * kPi, 0.0, 1.5, 22.5));
  const PlaceVisibility more(renderer, room.camera, room.poses);
  EXPECT_TRUE(more.PlaceSeen(room.place, kNumPlaceSamples));
  const Box3 next_room{Eigen::Vector3d(4.5, 4.6, 0.25), Eigen::Vector3d::Constant(0.5), 0.0};
  EXPECT_EQ(more.PlacesSeen({room.place, next_room}, 7), (std::vector<bool>{true, false}));
}

}  // namespace
}  // namespace smnet::sim
