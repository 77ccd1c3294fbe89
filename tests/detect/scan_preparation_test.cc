#include "server/detect/scan_preparation.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/point_cloud_ops.h"
#include "common/rigid_transform.h"
#include "tests/testing/synthetic.h"

namespace smnet::detect {
namespace {

// A 6 x 5 m room every `spacing` metres: floor at z = 0, four 2.6 m walls and a 2 x 1 m table top at 0.75 m.
PointCloud MakeRoom(double spacing) {
  PointCloud cloud = testing::MakeWalledCloud({{{0, 0}, {6, 0}}, {{6, 0}, {6, 5}}, {{6, 5}, {0, 5}}, {{0, 5}, {0, 0}}},
                                              {0, 0}, {6, 5}, [](double, double) { return true; }, spacing);
  Box3 table;
  table.center = Eigen::Vector3d(3.0, 2.5, 0.375);
  table.size = Eigen::Vector3d(2.0, 1.0, 0.75);
  testing::AddBoxSurface(table, spacing, Rgb(90, 60, 30), &cloud);
  return cloud;
}

Rigid3d Tilt(double degrees, const Eigen::Vector3d& axis) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized())), Eigen::Vector3d(0.3, -0.2, 0.45));
}

// Brute force: the median over every point of the distance to its nearest other distinct point.
double BruteMedianSpacing(const PointCloud& cloud) {
  std::vector<double> nearest;
  for (size_t i = 0; i < cloud.size(); ++i) {
    double best = 1e9;
    for (size_t j = 0; j < cloud.size(); ++j) {
      const double d = (cloud.positions[i] - cloud.positions[j]).norm();
      if (j != i && d > 0.0) best = std::min(best, d);
    }
    nearest.push_back(best);
  }
  std::nth_element(nearest.begin(), nearest.begin() + static_cast<std::ptrdiff_t>(nearest.size() / 2), nearest.end());
  return nearest[nearest.size() / 2];
}

TEST(ScanPreparation, MedianSpacingMatchesBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 300; ++i) cloud.Add(Eigen::Vector3f(u(rng), u(rng), 0.2f * u(rng)), Rgb(1, 2, 3));
  EXPECT_NEAR(MedianSpacing(cloud, 1000, 0.5), BruteMedianSpacing(cloud), 1e-6);
}

TEST(ScanPreparation, FindsTheFloorAndKeepsATourAsItIs) {
  VoxelGridOptions grid;
  const PointCloud tour = VoxelDownsample(MakeRoom(0.02), grid);
  const PreparedScan scan = PrepareScan(tour, {}, 1);
  EXPECT_FALSE(scan.levelled);
  EXPECT_NEAR(scan.floor_z, 0.0, 0.015);
  EXPECT_EQ(scan.dropped_isolated, 0);
  ASSERT_EQ(scan.cloud.size(), tour.size());
  for (size_t i = 0; i < tour.size(); ++i) ASSERT_EQ(scan.cloud.positions[i], tour.positions[i]) << i;
}

TEST(ScanPreparation, TheFloorIsTheLowestLargePlaneNotTheLargest) {
  // A floor seen only in a strip under a large, fully seen platform: the platform holds more points.
  PointCloud cloud;
  for (double x = 0; x < 6; x += 0.03) {
    for (double y = 0; y < 5; y += 0.03) {
      cloud.Add(Eigen::Vector3f(x, y, 0.9f), Rgb(50, 50, 50));
      if (y < 1.5) cloud.Add(Eigen::Vector3f(x, y, 0.0f), Rgb(90, 90, 90));
    }
  }
  const PreparedScan scan = PrepareScan(cloud, {}, 1);
  EXPECT_NEAR(scan.floor_z, 0.0, 0.01);
}

TEST(ScanPreparation, LevelsATiltedScanAndMapsBoxesBack) {
  VoxelGridOptions grid;
  const PointCloud room = VoxelDownsample(MakeRoom(0.02), grid);
  const Rigid3d tilted_from_room = Tilt(4.0, Eigen::Vector3d(1.0, 0.5, 0.0));
  const PreparedScan scan = PrepareScan(tilted_from_room.Apply(room), {}, 1);
  ASSERT_TRUE(scan.levelled);
  EXPECT_NEAR(scan.tilt_degrees, 4.0, 0.2);
  // Levelled, the floor is flat: the table top (0.75 m above it) is level too.
  const Eigen::Vector3d table = scan.levelled_from_scan * (tilted_from_room * Eigen::Vector3d(3.0, 2.5, 0.75));
  int top = 0;
  for (const Eigen::Vector3f& p : scan.cloud.positions) {
    if (std::abs(p.x() - table.x()) < 0.8 && std::abs(p.y() - table.y()) < 0.3 && p.z() > scan.floor_z + 0.5) {
      EXPECT_NEAR(p.z() - scan.floor_z, 0.75, 0.04);
      ++top;
    }
  }
  EXPECT_GT(top, 500);
  // A box round-trips through the levelled frame, its heading within the projection's error; its centre
  // keeps its height above the floor.
  Box3 box;
  box.center = tilted_from_room * Eigen::Vector3d(2.0, 1.0, 0.4);
  box.size = Eigen::Vector3d(0.5, 0.6, 0.8);
  box.yaw = 0.7;
  const Box3 levelled = ToLevelledFrame(scan, box);
  EXPECT_NEAR(levelled.center.z() - scan.floor_z, 0.4, 0.03);
  const Box3 back = ToScanFrame(scan, levelled);
  EXPECT_LT((back.center - box.center).norm(), 1e-6);
  EXPECT_NEAR(back.yaw, box.yaw, 0.005);
}

TEST(ScanPreparation, DropsIsolatedPointsAndPointsBelowTheFloorOrAboveTheCeiling) {
  VoxelGridOptions grid;
  PointCloud cloud = VoxelDownsample(MakeRoom(0.02), grid);
  const size_t room = cloud.size();
  cloud.Add(Eigen::Vector3f(3.0f, 2.0f, 1.8f), Rgb(255, 0, 0));    // a stray point in the air
  cloud.Add(Eigen::Vector3f(1.0f, 1.0f, -0.8f), Rgb(255, 0, 0));   // a reflection below the floor
  for (int i = 0; i < 50; ++i) cloud.Add(Eigen::Vector3f(2.0f + 0.03f * i, 2.0f, 3.6f), Rgb(0, 0, 255));  // above 3 m
  const PreparedScan scan = PrepareScan(cloud, {}, 1);
  EXPECT_EQ(scan.dropped_below_floor, 1);
  EXPECT_EQ(scan.dropped_above_ceiling, 50);
  EXPECT_EQ(scan.dropped_isolated, 1);
  EXPECT_EQ(scan.cloud.size(), room);
}

TEST(ScanPreparation, AveragesDenseScansInTheTrainingVoxelsAndKeepsSparseOnes) {
  VoxelGridOptions grid;
  const size_t reference = VoxelDownsample(MakeRoom(0.01), grid).size();
  for (double spacing : {0.01, 0.05, 0.1}) {
    SCOPED_TRACE(spacing);
    const PointCloud cloud = MakeRoom(spacing);
    const PreparedScan scan = PrepareScan(cloud, {}, 1);
    EXPECT_NEAR(scan.input_spacing, spacing, 0.25 * spacing);
    EXPECT_EQ(scan.prepared_points, static_cast<int64_t>(scan.cloud.size()));
    if (spacing < 0.03) {
      EXPECT_EQ(scan.cloud.size(), reference);
    } else {
      // About one point per voxel already (only the walls' bottom rows share voxels with the floor's edge):
      // nearly nothing merges, nothing is isolated.
      EXPECT_NEAR(static_cast<double>(scan.cloud.size()), static_cast<double>(cloud.size()), 0.03 * cloud.size());
      EXPECT_EQ(scan.dropped_isolated, 0);
    }
  }
}

TEST(ScanPreparation, BoxesRestOnTheFloorOrOnASurface) {
  const PointCloud room = MakeRoom(0.03);
  Box3 chair;
  chair.center = Eigen::Vector3d(1.0, 1.0, 0.45);
  chair.size = Eigen::Vector3d(0.5, 0.5, 0.9);
  EXPECT_TRUE(RestsOnSupport(room, 0.0, chair, true, 0.3));
  chair.center.z() = 1.9;  // "a chair" 1.45 m above the floor
  EXPECT_FALSE(RestsOnSupport(room, 0.0, chair, true, 0.3));
  // A small object on the table top (0.75 m) rests on it; the same object beside the table, in the air, not.
  Box3 cup;
  cup.size = Eigen::Vector3d(0.2, 0.2, 0.3);
  cup.center = Eigen::Vector3d(3.2, 2.4, 0.75 + 0.15 + 0.05);
  EXPECT_TRUE(RestsOnSupport(room, 0.0, cup, false, 0.3));
  EXPECT_FALSE(RestsOnSupport(room, 0.0, cup, true, 0.3));
  cup.center.x() = 1.0;
  EXPECT_FALSE(RestsOnSupport(room, 0.0, cup, false, 0.3));
  cup.center.z() = 0.2;  // near the floor
  EXPECT_TRUE(RestsOnSupport(room, 0.0, cup, false, 0.3));
}

TEST(ScanPreparation, OptionsNameTheBadField) {
  ScanPreparationOptions options;
  options.voxel_size = 0.001;
  try {
    options.Check();
    FAIL() << "expected OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find("voxel_size"), std::string::npos) << e.what();
  }
  options = {};
  options.max_height = -1.0;
  EXPECT_THROW(options.Check(), OptionsError);
}

}  // namespace
}  // namespace smnet::detect
