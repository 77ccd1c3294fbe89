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

TEST(RegisterStructureTest, RecoversTheTransformBetweenTheToursOfAnEpisode) {
  const sim::AssetLibrary assets(LoadOptionsFile<sim::CategoryCatalogOptions>("configs/categories.yaml", "catalog"));
  const sim::EpisodeOptions options = sim::LoadEpisodeOptions("configs/sim.yaml", "small");
  for (uint64_t seed : {12u, 11u}) {
    const sim::Episode episode = sim::GenerateEpisode(options, assets, sim::Split::kTest, seed, "registration");
    const auto start = std::chrono::steady_clock::now();
    const StructureRegistrationResult result =
        RegisterStructure(episode.a.cloud, episode.b.cloud, StructureRegistrationOptions());
    std::cout << "seed " << seed << ": " << result.BriefReport() << " in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s\n";
    ASSERT_TRUE(result.ok) << seed;
    const double yaw_error = std::abs(std::remainder(result.b_from_a.yaw - episode.b_from_a.yaw, 2 * M_PI));
    EXPECT_LT(yaw_error, 2.0 * M_PI / 180.0) << seed;
    EXPECT_LT((result.b_from_a.translation - episode.b_from_a.translation).head<2>().norm(), 0.15) << seed;
  }
}

TEST(RegisterStructureTest, FailsOnCloudsThatShareNoStructureAndRejectsBadOptions) {
  PointCloud few;
  for (int k = 0; k < 10; ++k) few.positions.emplace_back(0.3f * k, 0.0f, 0.0f);
  EXPECT_FALSE(RegisterStructure(few, few, StructureRegistrationOptions()).ok);
  StructureRegistrationOptions bad;
  bad.min_inlier_fraction = 1.5;
  EXPECT_THROW(RegisterStructure(few, few, bad), OptionsError);
}

}  // namespace
}  // namespace smnet::match
