// Tour alignment from the static structure: two tours of a generated episode, whose true b_from_a the
// generator knows, registered from their point clouds alone; and the failures it must report.
#include "server/match/structure_registration.h"

#include <chrono>
#include <cmath>
#include <iostream>

#include <gtest/gtest.h>

#include "common/error.h"
#include "sim/assets.h"
#include "sim/episode.h"

namespace smnet::match {
namespace {

TEST(StructureRegistrationTest, RecoversTheTransformBetweenTheToursOfAnEpisode) {
  const sim::AssetLibrary assets(LoadOptionsFile<sim::CategoryCatalogOptions>("configs/categories.yaml", "catalog"));
  const sim::EpisodeOptions options = sim::LoadEpisodeOptions("configs/sim.yaml", "small");
  for (uint64_t seed : {12u, 11u}) {
    const sim::Episode episode = sim::GenerateEpisode(options, assets, sim::Split::kTest, seed, "registration");
    const auto start = std::chrono::steady_clock::now();
    const StructureRegistrationResult result =
        StructureRegistration(episode.a.cloud, episode.b.cloud, StructureRegistrationOptions()).Register();
    std::cout << "seed " << seed << ": " << result.BriefReport() << " in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s\n";
    ASSERT_TRUE(result.ok) << seed;
    const double yaw_error = std::abs(std::remainder(result.b_from_a.yaw - episode.b_from_a.yaw, 2 * M_PI));
    EXPECT_LT(yaw_error, 2.0 * M_PI / 180.0) << seed;
    EXPECT_LT((result.b_from_a.translation - episode.b_from_a.translation).head<2>().norm(), 0.15) << seed;
  }
}

TEST(StructureRegistrationTest, RefinementCorrectsAnObjectStyleEstimateAndAlignReplacesAWrongOne) {
  const sim::AssetLibrary assets(LoadOptionsFile<sim::CategoryCatalogOptions>("configs/categories.yaml", "catalog"));
  const sim::EpisodeOptions options = sim::LoadEpisodeOptions("configs/sim.yaml", "small");
  const sim::Episode episode = sim::GenerateEpisode(options, assets, sim::Split::kTest, 12, "refinement");
  const StructureRegistration registration(episode.a.cloud, episode.b.cloud, StructureRegistrationOptions());
  // Off by 4 degrees and 0.3 m, as an alignment on detected object centres can be.
  const Yaw3d rough(episode.b_from_a.yaw + 4.0 * M_PI / 180.0,
                    episode.b_from_a.translation + Eigen::Vector3d(0.3, -0.2, 0.0));
  const StructureRegistrationResult refined = registration.Refine(rough);
  ASSERT_TRUE(refined.ok) << refined.BriefReport();
  EXPECT_LT(std::abs(std::remainder(refined.b_from_a.yaw - episode.b_from_a.yaw, 2 * M_PI)), 1.0 * M_PI / 180.0);
  EXPECT_LT((refined.b_from_a.translation - episode.b_from_a.translation).head<2>().norm(), 0.05);
  const Yaw3d wrong(episode.b_from_a.yaw + 0.5 * M_PI, episode.b_from_a.translation + Eigen::Vector3d(3.0, 0.0, 0.0));
  // A quarter turn away refines to about half of A on B's structure (0.53), the right transform to 0.9:
  // Align checks the weak refinement against a registration from scratch.
  const StructureRegistrationResult turned = registration.Refine(wrong);
  EXPECT_LT(turned.inlier_fraction, StructureRegistrationOptions().confident_inlier_fraction) << turned.BriefReport();
  EXPECT_GT(refined.inlier_fraction, StructureRegistrationOptions().confident_inlier_fraction);
  const StructureRegistrationResult aligned = registration.Align(wrong);
  ASSERT_TRUE(aligned.ok);
  EXPECT_LT(std::abs(std::remainder(aligned.b_from_a.yaw - episode.b_from_a.yaw, 2 * M_PI)), 2.0 * M_PI / 180.0);
}

TEST(StructureRegistrationTest, FailsOnCloudsThatShareNoStructureAndRejectsBadOptions) {
  PointCloud few;
  for (int k = 0; k < 10; ++k) few.positions.emplace_back(0.3f * k, 0.0f, 0.0f);
  const StructureRegistration registration(few, few, StructureRegistrationOptions());
  EXPECT_FALSE(registration.Register().ok);
  EXPECT_FALSE(registration.Refine(Yaw3d()).ok);
  StructureRegistrationOptions bad;
  bad.min_inlier_fraction = 1.5;
  EXPECT_THROW(StructureRegistration(few, few, bad), OptionsError);
}

}  // namespace
}  // namespace smnet::match
