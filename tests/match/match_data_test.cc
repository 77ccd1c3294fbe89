// Matching episodes from a dataset on disk and object maps: identities by 3D IoU, true pairs, unmatched
// objects, and the scores of a perfect descriptor matcher and of the GTmatch oracle.
#include <filesystem>
#include <map>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "server/match/hungarian_matchers.h"
#include "server/match/tools/match_data.h"
#include "sim/assets.h"
#include "sim/episode.h"

namespace smnet::match {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A dataset of one small test episode, its tours rendered at low resolution (seconds).
const fs::path& DatasetDir() {
  static const fs::path dir = [] {
    const fs::path d = fs::temp_directory_path() / ("smnet_match_data_test_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    sim::EpisodeOptions options = sim::LoadEpisodeOptions("configs/sim.yaml", "small");
    options.camera = PinholeCamera::FromFov(96, 72, 90.0);
    options.tour.max_steps = 160;
    options.min_observed_voxels = 5;
    const sim::AssetLibrary assets(sim::DefaultCatalogOptions());
    const sim::Episode episode = sim::GenerateEpisode(options, assets, sim::Split::kTest, 41, "test-00000");
    sim::WriteEpisode(episode, (d / "test-00000").string());
    sim::DatasetManifest manifest;
    manifest.preset = "small";
    manifest.episodes.push_back({"test-00000", sim::Split::kTest, 41});
    sim::WriteManifest(manifest, d.string());
    return d;
  }();
  return dir;
}

// Object maps that found exactly the observed objects, each descriptor a one-hot of its uid (so that L2
// matching is perfect), plus one false positive in tour A far from every object.
detect::DetectionSet PerfectMaps(const sim::Episode& episode) {
  detect::DetectionSet set;
  set.classes = {"c0", "c1", "c2", "c3", "c4", "c5", "c6", "c7", "c8", "c9", "c10", "c11", "c12", "c13", "c14"};
  detect::DetectionScene a{"test-00000/a", {}}, b{"test-00000/b", {}};
  auto detection = [](const Box3& box, int label, int64_t uid) {
    detect::Detection d;
    d.box = box;
    d.label = label;
    d.score = 1.0;
    d.descriptor.assign(256, 0.0f);
    d.descriptor[static_cast<size_t>(uid % 256)] = 10.0f;
    return d;
  };
  for (const sim::ObjectTruth& o : episode.objects) {
    if (o.in_a && o.observed_a) a.detections.push_back(detection(o.box_a, o.category, o.uid));
    if (o.in_b && o.observed_b) b.detections.push_back(detection(o.box_b, o.category, o.uid));
  }
  Box3 nowhere;
  nowhere.center = Eigen::Vector3d(-50.0, -50.0, 0.5);
  a.detections.push_back(detection(nowhere, 0, 255));
  set.scenes = {a, b};
  return set;
}

TEST(MatchData, PairsFollowTheIdentitiesAndPerfectMatchersScoreFull) {
  const sim::Dataset dataset(DatasetDir().string());
  const sim::Episode episode = dataset.Load("test-00000", false);
  const detect::DetectionSet maps = PerfectMaps(episode);
  const MatchData data = LoadMatchData(dataset, sim::Split::kTest, maps, 0, {});
  ASSERT_EQ(data.episodes.size(), 1u);
  const MatchEpisode& e = data.episodes[0];
  const ReidEpisode& reid = data.reid[0];
  EXPECT_EQ(e.a.size(), maps.scenes[0].detections.size());
  std::map<int64_t, ObjectState> state;
  for (const sim::ObjectTruth& o : episode.objects) state[o.uid] = o.state;
  for (const auto& [i, j] : e.pairs) {
    EXPECT_EQ(reid.identity_a[static_cast<size_t>(i)], reid.identity_b[static_cast<size_t>(j)]);
    EXPECT_GE(reid.identity_a[static_cast<size_t>(i)], 0);
  }
  for (int i : e.unmatched_a) {
    const int64_t uid = reid.identity_a[static_cast<size_t>(i)];
    if (uid < 0) continue;
    // An unmatched A object was removed, or tour B did not see it.
    bool seen_in_b = false;
    for (const sim::ObjectTruth& o : episode.objects) seen_in_b |= o.uid == uid && o.in_b && o.observed_b;
    EXPECT_TRUE(state[uid] == ObjectState::kRemoved || !seen_in_b) << "uid " << uid;
  }
  EXPECT_EQ(reid.identity_a.back(), -1);  // the false positive has no identity
  EXPECT_EQ(e.unmatched_a.back(), static_cast<int>(e.a.size()) - 1);
  EXPECT_FALSE(e.pairs.empty());
  for (int j : e.unmatched_b) {
    const int64_t uid = reid.identity_b[static_cast<size_t>(j)];
    ASSERT_GE(uid, 0);
    // An unmatched B object was added, or tour A did not see it.
    bool seen_in_a = false;
    for (const sim::ObjectTruth& o : episode.objects) seen_in_a |= o.uid == uid && o.in_a && o.observed_a;
    EXPECT_TRUE(state[uid] == ObjectState::kAdded || !seen_in_a) << "uid " << uid;
  }

  const ReidAccumulator l2 = EvaluateMatcher(HungarianL2Matcher(), data, ChangeStep());
  EXPECT_DOUBLE_EQ(l2.Get(ReidMetric::kRank1, ReidGroup::kAll).mean, 1.0);
  const ReidAccumulator oracle = EvaluateGroundTruthMatches(data, ChangeStep());
  EXPECT_DOUBLE_EQ(oracle.Get(ReidMetric::kMatchingAccuracy, ReidGroup::kAll).mean, 1.0);
  EXPECT_DOUBLE_EQ(oracle.Get(ReidMetric::kRank1, ReidGroup::kAll).mean, 1.0);
  EXPECT_LT(oracle.Get(ReidMetric::kJointPrecision, ReidGroup::kAll).mean, 1.0);  // the false positive
}

TEST(MatchData, MissingToursAreNamed) {
  const sim::Dataset dataset(DatasetDir().string());
  detect::DetectionSet maps = PerfectMaps(dataset.Load("test-00000", false));
  maps.scenes.pop_back();
  try {
    LoadMatchData(dataset, sim::Split::kTest, maps, 0, {});
    FAIL() << "maps without tour b were accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("test-00000"));
  }
}

// Removes the dataset when the test program ends.
class DatasetCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    fs::remove_all(fs::temp_directory_path() / ("smnet_match_data_test_" + std::to_string(::getpid())));
  }
};
const ::testing::Environment* const kCleanup = ::testing::AddGlobalTestEnvironment(new DatasetCleanup);

}  // namespace
}  // namespace smnet::match
