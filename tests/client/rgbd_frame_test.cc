// Unprojection of RGB-D frames (a hand-computed pixel, the drop above the camera, bad frames) and the
// streaming first-point voxel grid.
#include "client/rgbd_frame.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "client/voxel_filter.h"
#include "common/error.h"
#include "tests/client/client_testing.h"

namespace smnet::client {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(UnprojectFrameTest, MapsAPixelAsComputedByHand) {
  PinholeCamera camera{640, 480, 500.0, 400.0, 319.5, 239.5};
  RgbdFrame frame;
  frame.width = 640;
  frame.height = 480;
  frame.depth_mm.assign(640 * 480, 0);
  frame.color.assign(640 * 480, Rgb(0, 0, 0));
  // Pixel (u = 400, v = 300) at 2.5 m: camera (2.5 * 80.5 / 500, 2.5 * 60.5 / 400, 2.5) = (0.4025, 0.378125, 2.5).
  frame.depth_mm[300 * 640 + 400] = 2500;
  frame.color[300 * 640 + 400] = Rgb(10, 20, 30);
  // Looking along world +x from (1, 2, 1.5): world = (1 + 2.5, 2 - 0.4025, 1.5 - 0.378125).
  const PointCloud cloud = UnprojectFrame(frame, camera, testing::LookingAlongX(Eigen::Vector3d(1.0, 2.0, 1.5)), 0.5);
  ASSERT_EQ(cloud.size(), 1u);
  EXPECT_NEAR(cloud.positions[0].x(), 3.5f, 1e-5f);
  EXPECT_NEAR(cloud.positions[0].y(), 1.5975f, 1e-5f);
  EXPECT_NEAR(cloud.positions[0].z(), 1.121875f, 1e-5f);
  EXPECT_EQ(cloud.colors[0], Rgb(10, 20, 30));
}

TEST(UnprojectFrameTest, DropsPointsMoreThanHalfAMetreAboveTheCamera) {
  // fy = 10, cy = 5 and 2 m of depth: row v is 2 (5 - v) / 10 m above the camera.
  PinholeCamera camera{4, 10, 10.0, 10.0, 1.5, 5.0};
  RgbdFrame frame;
  frame.width = 4;
  frame.height = 10;
  frame.depth_mm.assign(40, 0);
  frame.color.assign(40, Rgb(1, 2, 3));
  frame.depth_mm[2 * 4 + 1] = 2000;  // 0.6 m above: dropped
  frame.depth_mm[3 * 4 + 1] = 2000;  // 0.4 m above: kept
  frame.depth_mm[5 * 4 + 1] = 2000;  // level with the camera: kept
  frame.depth_mm[9 * 4 + 1] = 2000;  // 0.8 m below: kept
  const Rigid3d pose = testing::LookingAlongX(Eigen::Vector3d(0.0, 0.0, 1.2));
  const PointCloud cloud = UnprojectFrame(frame, camera, pose, 0.5);
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_NEAR(cloud.positions[0].z(), 1.6f, 1e-5f);
  EXPECT_NEAR(cloud.positions[1].z(), 1.2f, 1e-5f);
  EXPECT_NEAR(cloud.positions[2].z(), 0.4f, 1e-5f);
  EXPECT_EQ(UnprojectFrame(frame, camera, pose, 1.0).size(), 4u);
}

TEST(UnprojectFrameTest, RejectsFramesThatDoNotFit) {
  const PinholeCamera camera{4, 3, 2.0, 2.0, 1.5, 1.0};
  RgbdFrame frame = testing::FlatFrame(camera, 1000);
  frame.width = 5;
  EXPECT_THAT([&] { UnprojectFrame(frame, camera, Rigid3d(), 0.5); },
              ThrowsMessage<InputError>(HasSubstr("frame of 5x3 pixels for a camera of 4x3")));
  frame = testing::FlatFrame(camera, 1000);
  frame.color.pop_back();
  EXPECT_THAT([&] { UnprojectFrame(frame, camera, Rigid3d(), 0.5); },
              ThrowsMessage<InputError>(HasSubstr("11 colour values, expected 12")));
  frame = testing::FlatFrame(camera, 1000);
  Rigid3d bad;
  bad.translation.x() = std::nan("");
  EXPECT_THAT([&] { UnprojectFrame(frame, camera, bad, 0.5); },
              ThrowsMessage<InputError>(HasSubstr("world_from_camera is not finite")));
  PinholeCamera no_focal = camera;
  no_focal.fy = 0.0;
  EXPECT_THAT([&] { no_focal.Check(); }, ThrowsMessage<OptionsError>(HasSubstr("PinholeCamera.fy")));
}

TEST(FirstPointVoxelFilterTest, EmitsEachVoxelOnceKeepingItsFirstPoint) {
  FirstPointVoxelFilter filter;  // 3 cm
  PointCloud first;
  first.Add(Eigen::Vector3f(0.001f, 0.001f, 0.001f), Rgb(1, 0, 0));
  first.Add(Eigen::Vector3f(0.029f, 0.02f, 0.01f), Rgb(2, 0, 0));   // same voxel as the first: dropped
  first.Add(Eigen::Vector3f(0.031f, 0.0f, 0.0f), Rgb(3, 0, 0));     // the next voxel along x
  first.Add(Eigen::Vector3f(-0.001f, 0.0f, 0.0f), Rgb(4, 0, 0));    // voxel -1: floor, not truncation
  const PointCloud kept = filter.Filter(first);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept.colors[0], Rgb(1, 0, 0));
  EXPECT_EQ(kept.colors[1], Rgb(3, 0, 0));
  EXPECT_EQ(kept.colors[2], Rgb(4, 0, 0));
  // A later cloud: voxels already emitted stay emitted.
  PointCloud second;
  second.Add(Eigen::Vector3f(0.015f, 0.015f, 0.015f), Rgb(5, 0, 0));
  second.Add(Eigen::Vector3f(0.0f, 0.0f, 0.061f), Rgb(6, 0, 0));
  const PointCloud later = filter.Filter(second);
  ASSERT_EQ(later.size(), 1u);
  EXPECT_EQ(later.colors[0], Rgb(6, 0, 0));
  EXPECT_EQ(filter.num_voxels(), 4u);
}

TEST(FirstPointVoxelFilterTest, RejectsPointsOutsideTheGrid) {
  FirstPointVoxelFilter filter;
  EXPECT_THAT([&] { filter.Insert(Eigen::Vector3f(std::nanf(""), 0.0f, 0.0f)); },
              ThrowsMessage<InputError>(HasSubstr("is not finite")));
  EXPECT_THAT([&] { filter.Insert(Eigen::Vector3f(0.0f, 1e5f, 0.0f)); },
              ThrowsMessage<InputError>(HasSubstr("more than 2^20 voxels")));
  EXPECT_TRUE(filter.Insert(Eigen::Vector3f(-31000.0f, 31000.0f, 0.0f)));
}

}  // namespace
}  // namespace smnet::client
