// Verified tour alignment: the two tours of generated episodes, tour B turned by any yaw and shifted, are
// registered from their structure with no, a wrong, or a right object proposal; tours that share nothing
// are reported not aligned; and the geometry's floor, boxes and coverage on hand-made clouds.
#include "server/match/tour_registration.h"

#include <chrono>
#include <cmath>
#include <iostream>
#include <map>

#include <gtest/gtest.h>

#include "common/error.h"
#include "sim/assets.h"
#include "sim/episode.h"
#include "tests/testing/synthetic.h"

namespace smnet::match {
namespace {

constexpr double kDegrees = M_PI / 180.0;

const sim::Episode& SmallEpisode(uint64_t seed) {
  static std::map<uint64_t, sim::Episode> episodes;
  auto it = episodes.find(seed);
  if (it == episodes.end()) {
    const sim::AssetLibrary assets(LoadOptionsFile<sim::CategoryCatalogOptions>("configs/categories.yaml", "catalog"));
    const sim::EpisodeOptions options = sim::LoadEpisodeOptions("configs/sim.yaml", "small");
    it = episodes.emplace(seed, sim::GenerateEpisode(options, assets, sim::Split::kTest, seed, "registration")).first;
  }
  return it->second;
}

double YawError(const Yaw3d& x, const Yaw3d& y) { return std::abs(WrapAngle(x.yaw - y.yaw)); }

TEST(TourGeometryTest, FindsTheFloorCountsBoxesAndKnowsWhereItSawAnything) {
  PointCloud cloud;
  // A 4 x 4 m floor at z = 0.37 on a 2 cm grid, a wall along x = 0 up to 2.4 m, the front face of a
  // 0.4 m cube standing just above it.
  for (int i = 0; i < 200; ++i) {
    for (int j = 0; j < 200; ++j) cloud.Add(Eigen::Vector3f(0.02f * i, 0.02f * j, 0.37f), Rgb(100, 100, 100));
  }
  for (int j = 0; j < 200; ++j) {
    for (int k = 0; k < 120; ++k) cloud.Add(Eigen::Vector3f(0.0f, 0.02f * j, 0.37f + 0.02f * k), Rgb(200, 200, 200));
  }
  for (int i = 0; i < 20; ++i) {
    for (int k = 0; k < 20; ++k) cloud.Add(Eigen::Vector3f(2.01f + 0.02f * i, 2.01f, 0.41f + 0.02f * k), Rgb(255, 0, 0));
  }
  cloud.Add(Eigen::Vector3f(500.0f, 500.0f, -90.0f), Rgb(0, 0, 0));  // an isolated outlier
  TourGeometryOptions options;
  options.outlier_fraction = 0.0001;
  const TourGeometry geometry(cloud, options);
  EXPECT_NEAR(geometry.floor_z(), 0.37, 0.01);
  EXPECT_LT(geometry.num_points(), cloud.size());
  // The wall is structure; the floor is not.
  ASSERT_FALSE(geometry.structure().empty());
  for (const Eigen::Vector2d& p : geometry.structure()) EXPECT_TRUE(p.x() < 0.1 || (p.y() > 1.95 && p.y() < 2.05)) << p.transpose();
  Box3 cube;
  cube.center = Eigen::Vector3d(2.2, 2.2, 0.6);
  cube.size = Eigen::Vector3d(0.4, 0.4, 0.4);
  const BoxContents contents = geometry.Contents(cube, 0.0);
  EXPECT_EQ(contents.points, 400);
  EXPECT_NEAR(contents.mean_rgb.x(), 255.0, 1e-9);
  EXPECT_NEAR(contents.voxels, 8 * 8, 8);  // about 8 columns of 5 cm along x, 8 slabs of 5 cm
  EXPECT_TRUE(geometry.Covers(Eigen::Vector2d(1.0, 1.0)));
  EXPECT_FALSE(geometry.Covers(Eigen::Vector2d(10.0, 10.0)));
  EXPECT_GT(geometry.FootprintCoverage(cube, 0.1, 0.2, 1.0, 0.05), 0.9);
  EXPECT_GT(geometry.FootprintCoverage(cube, 0.1, 0.2, 1.0, 0.2), 0.9);
  cube.center.x() = 20.0;
  EXPECT_EQ(geometry.FootprintCoverage(cube, 0.1, 0.2, 1.0, 0.05), 0.0);

  TourGeometryOptions bad;
  bad.cell_m = 0.0;
  EXPECT_THROW(TourGeometry(cloud, bad), OptionsError);
}

struct Turn {
  double yaw_degrees;
  // The objects' proposal: none (no objects detected), off by half a turn (three objects matched wrongly),
  // or the truth off by 2 degrees and 0.15 m (thirty objects).
  enum { kNone, kWrong, kRough } proposal;
};

TEST(TourRegistrationTest, RecoversAnyYawWithNoWrongOrRoughObjectProposals) {
  const sim::Episode& episode = SmallEpisode(12);
  const TourGeometryOptions geometry_options;
  const TourGeometry a(episode.a.cloud, geometry_options);
  for (const double degrees : {0.0, 37.0, 90.0, 180.0, 271.0}) {
    const Yaw3d turn(degrees * kDegrees, Eigen::Vector3d(3.1, -1.7, 0.25));
    const Yaw3d truth = turn * episode.b_from_a;
    const auto start = std::chrono::steady_clock::now();
    const TourGeometry b(turn.Apply(episode.b.cloud), geometry_options);
    const TourRegistration registration(a, b, TourRegistrationOptions());
    TourRegistrationOptions raw;
    raw.icp_iterations = 0;
    for (const auto proposal : {Turn::kNone, Turn::kWrong, Turn::kRough}) {
      std::optional<Yaw3d> objects;
      if (proposal == Turn::kWrong) objects = Yaw3d(truth.yaw + M_PI, truth.translation + Eigen::Vector3d(4.6, 0, 0));
      if (proposal == Turn::kRough) objects = Yaw3d(truth.yaw + 2 * kDegrees, truth.translation + Eigen::Vector3d(0.1, -0.11, 0));
      const TourRegistrationResult result = registration.Align(objects);
      std::cout << degrees << " deg, proposal " << proposal << ": " << result.BriefReport() << " ("
                << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s)\n";
      ASSERT_TRUE(result.ok) << degrees << " " << proposal;
      EXPECT_LT(YawError(result.b_from_a, truth), 1.0 * kDegrees) << degrees << " " << proposal;
      EXPECT_LT((result.b_from_a.translation - truth.translation).norm(), 0.05) << degrees << " " << proposal;
      if (proposal == Turn::kWrong) {
        EXPECT_EQ(result.source, TourRegistrationResult::Source::kStructure);
      }
      if (proposal == Turn::kRough) {
        EXPECT_EQ(result.source, TourRegistrationResult::Source::kObjects);
      }
    }
    // A wrong proposal checked on its own is refused; a rough one is refined onto the truth.
    EXPECT_FALSE(registration.Verify(Yaw3d(truth.yaw + M_PI, truth.translation)).ok);
    const TourRegistrationResult verified = registration.Verify(Yaw3d(truth.yaw - 2 * kDegrees, truth.translation));
    ASSERT_TRUE(verified.ok) << verified.BriefReport();
    EXPECT_LT(YawError(verified.b_from_a, truth), 1.0 * kDegrees);
  }
}

TEST(TourRegistrationTest, ToursThatShareNothingAreNotAligned) {
  // Two different environments: whatever fits best is not supported.
  const TourGeometry a(SmallEpisode(12).a.cloud, TourGeometryOptions());
  const TourGeometry b(SmallEpisode(11).b.cloud, TourGeometryOptions());
  const TourRegistrationResult result = TourRegistration(a, b, TourRegistrationOptions()).Align(std::nullopt);
  std::cout << result.BriefReport() << "\n";
  EXPECT_FALSE(result.ok);
  EXPECT_FALSE(result.failure.empty());
  EXPECT_EQ(result.b_from_a.translation, Eigen::Vector3d::Zero());
}

TEST(TourRegistrationTest, FailsOnCloudsWithoutStructureAndRejectsBadOptions) {
  PointCloud few;
  for (int k = 0; k < 10; ++k) few.positions.emplace_back(0.3f * k, 0.0f, 0.0f);
  const TourGeometry geometry(few, TourGeometryOptions());
  const TourRegistration registration(geometry, geometry, TourRegistrationOptions());
  EXPECT_FALSE(registration.Align(std::nullopt).ok);
  EXPECT_FALSE(registration.Verify(Yaw3d()).ok);
  TourRegistrationOptions bad;
  bad.min_inlier_fraction = 1.5;
  EXPECT_THROW(TourRegistration(geometry, geometry, bad), OptionsError);
}


TEST(TourRegistrationTest, RefinesARoughEstimateOntoTheTruth) {
  const Yaw3d truth(0.6, Eigen::Vector3d(2.0, -1.0, 0.0));
  const TourGeometry a(testing::MakeFlatCloud(), TourGeometryOptions());
  const TourGeometry b(truth.Apply(testing::MakeFlatCloud()), TourGeometryOptions());
  const TourRegistration registration(a, b, TourRegistrationOptions());
  const TourRegistrationResult verified =
      registration.Verify(Yaw3d(truth.yaw + 2 * kDegrees, truth.translation + Eigen::Vector3d(0.15, -0.1, 0.0)));
  ASSERT_TRUE(verified.ok) << verified.BriefReport();
  EXPECT_LT(YawError(verified.b_from_a, truth), 0.2 * kDegrees) << verified.BriefReport();
  EXPECT_LT((verified.b_from_a.translation - truth.translation).norm(), 0.02) << verified.BriefReport();
  const TourRegistrationResult aligned = registration.Align(std::nullopt);
  ASSERT_TRUE(aligned.ok) << aligned.BriefReport();
  EXPECT_LT(YawError(aligned.b_from_a, truth), 0.2 * kDegrees) << aligned.BriefReport();
  EXPECT_LT((aligned.b_from_a.translation - truth.translation).norm(), 0.02) << aligned.BriefReport();
}

}  // namespace
}  // namespace smnet::match
