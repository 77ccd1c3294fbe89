#include "server/match/sight_lines.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/point_cloud.h"
#include "server/match/object_evidence.h"
#include "server/match/tour_geometry.h"

namespace smnet::match {
namespace {

// A 6 x 4 m room sampled every 2 cm: the floor (beyond x = 3 m only with `floor_beyond`, as a tour that
// also walked there would have it) and, with `partition`, a wall at x = 3 m, 2.5 m high, from y = 0 to 4.
PointCloud Room(bool partition = true, bool floor_beyond = true) {
  PointCloud cloud;
  for (double x = 0.0; x < 6.0; x += 0.02) {
    for (double y = 0.0; y < 4.0; y += 0.02) {
      if (x < 3.0 || floor_beyond) cloud.positions.emplace_back(x, y, 0.0);
    }
  }
  for (double y = 0.0; partition && y < 4.0; y += 0.02) {
    for (double z = 0.0; z < 2.5; z += 0.02) cloud.positions.emplace_back(3.0, y, z);
  }
  return cloud;
}

// A camera at `center` looking along +x (OpenCV axes: x right = -y, y down = -z, z forward = +x).
TourViews LookingAlongX(const Eigen::Vector3d& center) {
  Eigen::Matrix3d world_from_camera;
  world_from_camera << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  TourViews views;
  views.camera = PinholeCamera{320, 240, 160.0, 160.0, 159.5, 119.5};
  views.world_from_camera = {Rigid3d(Eigen::Quaterniond(world_from_camera), center)};
  return views;
}

Box3 Place(double x, double y) {
  Box3 box;
  box.center = Eigen::Vector3d(x, y, 0.25);
  box.size = Eigen::Vector3d(0.4, 0.4, 0.5);
  return box;
}

SightLines Lines(const PointCloud& cloud, const TourViews& views, const SightOptions& options = {}) {
  return SightLines(cloud.positions, Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(7, 5, 3), views, options);
}

TEST(SightLines, SeesAPlaceInViewAndNotOneBehindAWallOrBehindTheCamera) {
  const SightLines lines = Lines(Room(), LookingAlongX(Eigen::Vector3d(0.5, 2.0, 1.5)));
  EXPECT_TRUE(lines.PlaceSeen(Place(2.5, 2.0)));
  EXPECT_FALSE(lines.PlaceSeen(Place(4.5, 2.0)));  // behind the partition
  EXPECT_FALSE(lines.PlaceSeen(Place(0.2, 2.0)));  // below and behind the image
  // Far to the side: outside the 90 degree field of view.
  EXPECT_FALSE(lines.PlaceSeen(Place(1.0, 3.9)));
}

TEST(SightLines, RequireSurfaceAsksForAMeasuredSurfaceBehindThePlace) {
  // Without a partition and without floor beyond x = 3 m, the sight lines to a place at x = 4.5 m end on
  // nothing: the sensor returned no depth there.
  const TourViews views = LookingAlongX(Eigen::Vector3d(0.5, 2.0, 1.5));
  SightOptions surface;
  surface.require_surface = true;
  EXPECT_FALSE(Lines(Room(false, false), views, surface).PlaceSeen(Place(4.5, 2.0)));
  EXPECT_TRUE(Lines(Room(false, true), views, surface).PlaceSeen(Place(4.5, 2.0)));
  EXPECT_TRUE(Lines(Room(false, false), views).PlaceSeen(Place(4.5, 2.0)));
  // Beyond max_sight_m nothing is seen.
  SightOptions near;
  near.max_sight_m = 3.0;
  EXPECT_FALSE(Lines(Room(false, true), views, near).PlaceSeen(Place(4.5, 2.0)));
}

TEST(SightLines, LonePointsDoNotBlockAndASurfaceDoes) {
  // A sheet at x = 1.3 m, between the camera and the place, of points 6 cm apart: each alone in its 5 cm
  // voxel, as flying pixels are. It blocks nothing.
  const TourViews views = LookingAlongX(Eigen::Vector3d(0.5, 2.0, 1.5));
  PointCloud sparse = Room(), dense = Room();
  for (double y = 1.4; y < 2.6; y += 0.06) {
    for (double z = 0.0; z < 1.4; z += 0.06) sparse.positions.emplace_back(1.3, y, z);
  }
  EXPECT_TRUE(Lines(sparse, views).PlaceSeen(Place(2.5, 2.0)));
  // The same sheet sampled every 2 cm is a surface and hides the place.
  for (double y = 1.4; y < 2.6; y += 0.02) {
    for (double z = 0.0; z < 1.4; z += 0.02) dense.positions.emplace_back(1.3, y, z);
  }
  EXPECT_FALSE(Lines(dense, views).PlaceSeen(Place(2.5, 2.0)));
}

TEST(SightLines, TheOtherToursPosesDecideWhetherItSawAPlace) {
  // The floor beyond the partition holds points, so point coverage calls the place seen; the only pose
  // stands before the partition, so the sight lines call it not seen.
  const PointCloud room = Room();
  const TourGeometry own(room, TourGeometryOptions());
  const TourGeometry with_views(room, TourGeometryOptions(), LookingAlongX(Eigen::Vector3d(0.5, 2.0, 1.5)));
  EXPECT_TRUE(with_views.has_views());
  EvidenceOptions options;
  const PlaceEvidence sight = LookAtPlace(Place(4.5, 2.0), own, Place(4.5, 2.0), with_views, options);
  EXPECT_EQ(sight.verdict, PlaceVerdict::kNotSeen);
  EXPECT_TRUE(sight.by_sight_lines);
  EXPECT_EQ(LookAtPlace(Place(2.5, 2.0), own, Place(2.5, 2.0), with_views, options).verdict, PlaceVerdict::kSeenEmpty);
  options.use_sight_lines = false;
  const PlaceEvidence coverage = LookAtPlace(Place(4.5, 2.0), own, Place(4.5, 2.0), with_views, options);
  EXPECT_EQ(coverage.verdict, PlaceVerdict::kSeenEmpty);
  EXPECT_FALSE(coverage.by_sight_lines);
}

TEST(TourViews, ChecksNameWhatIsWrong) {
  TourViews views = LookingAlongX(Eigen::Vector3d::Zero());
  EXPECT_NO_THROW(views.Check());
  views.world_from_camera[0].translation.x() = std::nan("");
  EXPECT_THROW(
      {
        try {
          views.Check();
        } catch (const InputError& e) {
          EXPECT_STREQ(e.what(), "tour views: pose 0 is not finite");
          throw;
        }
      },
      InputError);
  views = LookingAlongX(Eigen::Vector3d::Zero());
  views.camera.fx = 0.0;
  EXPECT_THROW(views.Check(), InputError);
  EXPECT_NO_THROW(TourViews().Check());
}

}  // namespace
}  // namespace smnet::match
