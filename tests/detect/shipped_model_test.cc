// The shipped detector on a freshly generated small test episode of the world it was trained for, end to
// end: Sweet Home 3D furniture (its test models), the homes look and the realistic capture; the episode
// generator renders both tours, the detector runs its sliding windows with the product's options
// (configs/detector.yaml), and the objects found with their class (3D IoU >= 0.25) stay above the floors
// set from the measurement in models/detector-homes-2026.md.
#include <algorithm>
#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/box_iou.h"
#include "common/options.h"
#include "server/detect/detection_metrics.h"
#include "server/detect/detector.h"
#include "server/detect/tools/episode_scenes.h"
#include "sim/assets.h"
#include "sim/episode.h"
#include "tests/testing/furniture_catalogs.h"
#include "tests/testing/homes_episodes.h"

namespace smnet::detect {
namespace {

constexpr const char* kModel = "models/detector-homes-2026.pt";

TEST(ShippedDetector, FindsTheObjectsOfAGeneratedTestEpisode) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const sim::AssetLibrary assets(smnet::testing::HomesCatalogOptions());
  const sim::EpisodeOptions episode_options = smnet::testing::SmallHomesEpisodeOptions();
  const sim::Episode episode = sim::GenerateEpisode(episode_options, assets, sim::Split::kTest, 777, "test-shipped");
  const DetectorOptions options = LoadOptionsFile<DetectorOptions>("configs/detector.yaml", "detector");
  const Detector detector(kModel, options);
  EXPECT_EQ(detector.class_names(), CatalogClassNames("configs/categories.yaml"));
  EXPECT_EQ(detector.descriptor_dim(), 256);

  int truth = 0, found = 0, detections = 0, correct = 0;
  for (const LabeledScene& scene : EpisodeScenes(episode)) {
    // The map's objects: the candidates below the threshold are not detections of the product.
    const std::vector<Detection> detected = WithoutCandidates(detector.Detect(scene.cloud));
    detections += static_cast<int>(detected.size());
    std::vector<char> used(detected.size(), 0);
    for (const LabeledBox& box : scene.boxes) {
      ++truth;
      for (size_t i = 0; i < detected.size(); ++i) {
        if (!used[i] && detected[i].label == box.label && BoxIoU3D(detected[i].box, box.box) >= 0.25) {
          used[i] = 1;
          ++found;
          break;
        }
      }
    }
    for (char u : used) correct += u;
  }
  ASSERT_GT(truth, 10);
  const double recall = static_cast<double>(found) / truth;
  const double precision = detections > 0 ? static_cast<double>(correct) / detections : 0.0;
  RecordProperty("recall", std::to_string(recall));
  RecordProperty("precision", std::to_string(precision));
  EXPECT_GE(recall, SHIPPED_MIN_RECALL) << found << " of " << truth << " objects found";
  EXPECT_GE(precision, SHIPPED_MIN_PRECISION) << correct << " of " << detections << " detections correct";
}

// The product's engine (lean, configs/detector.yaml) against the LibTorch reference on both tours of the
// same episode: the same detections, each box, score and descriptor equal within float rounding.
// Streamed in 20 parts swept along x (as a device walking from one end of the home to the other sends
// it: a small home's rendered frames each see most of it), a generated tour's windows run while it
// arrives, and its detections are those of the whole tour, in the same point order, to the last bit.
TEST(ShippedDetector, AStreamedTourGivesTheWholeToursDetections) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const sim::AssetLibrary assets(smnet::testing::HomesCatalogOptions());
  const sim::Episode episode =
      sim::GenerateEpisode(smnet::testing::SmallHomesEpisodeOptions(), assets, sim::Split::kTest, 777, "test-stream");
  DetectorOptions options = LoadOptionsFile<DetectorOptions>("configs/detector.yaml", "detector");
  LabeledScene scene = EpisodeScenes(episode).front();
  std::vector<size_t> by_x(scene.cloud.size());
  for (size_t i = 0; i < by_x.size(); ++i) by_x[i] = i;
  std::stable_sort(by_x.begin(), by_x.end(), [&](size_t a, size_t b) {
    return scene.cloud.positions[a].x() < scene.cloud.positions[b].x();
  });
  scene.cloud = scene.cloud.Select(by_x);
  options.stream.frame_points = static_cast<int64_t>(scene.cloud.size() / 4);
  options.stream.settle_points = static_cast<int64_t>(scene.cloud.size() / 10);
  const Detector detector(kModel, options);
  const std::vector<Detection> want = detector.Detect(scene.cloud);
  ASSERT_FALSE(want.empty());
  DetectionStream stream(detector);
  const size_t parts = 20;
  for (size_t k = 0; k < parts; ++k) {
    std::vector<size_t> rows;
    for (size_t i = scene.cloud.size() * k / parts; i < scene.cloud.size() * (k + 1) / parts; ++i) rows.push_back(i);
    stream.Add(static_cast<uint32_t>(k), std::make_shared<const PointCloud>(scene.cloud.Select(rows)));
    while (stream.RunReady(8) > 0) {
    }
  }
  DetectionSummary summary;
  const std::vector<Detection> got = stream.Finish(&summary);
  EXPECT_GT(summary.windows_reused, 0) << summary.BriefReport() << "; " << stream.windows_run_early() << " run early";
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].label, want[i].label);
    EXPECT_EQ(got[i].score, want[i].score);
    EXPECT_EQ(got[i].box.center, want[i].box.center);
    EXPECT_EQ(got[i].descriptor, want[i].descriptor);
  }
}

TEST(ShippedDetector, LeanEngineGivesTheTorchEnginesDetections) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const sim::AssetLibrary assets(smnet::testing::HomesCatalogOptions());
  const sim::Episode episode =
      sim::GenerateEpisode(smnet::testing::SmallHomesEpisodeOptions(), assets, sim::Split::kTest, 777, "test-shipped");
  DetectorOptions options = LoadOptionsFile<DetectorOptions>("configs/detector.yaml", "detector");
  EXPECT_EQ(options.engine, "lean");
  const Detector lean(kModel, options);
  options.engine = "torch";
  const Detector reference(kModel, options);
  int compared = 0;
  for (const LabeledScene& scene : EpisodeScenes(episode)) {
    const std::vector<Detection> want = reference.Detect(scene.cloud);
    const std::vector<Detection> got = lean.Detect(scene.cloud);
    ASSERT_EQ(got.size(), want.size());
    for (const Detection& w : want) {
      const Detection* match = nullptr;
      for (const Detection& g : got) {
        if (g.label == w.label && (g.box.center - w.box.center).norm() < 0.005) match = &g;
      }
      ASSERT_NE(match, nullptr) << "no lean detection at the reference's " << w.box.center.transpose();
      EXPECT_LT((match->box.size - w.box.size).cwiseAbs().maxCoeff(), 0.005);
      EXPECT_LT(std::abs(std::remainder(match->box.yaw - w.box.yaw, 2.0 * 3.14159265358979323846)), 0.01);
      EXPECT_NEAR(match->score, w.score, 1e-3);
      ASSERT_EQ(match->descriptor.size(), w.descriptor.size());
      for (size_t c = 0; c < w.descriptor.size(); ++c) EXPECT_NEAR(match->descriptor[c], w.descriptor[c], 1e-3);
      ++compared;
    }
  }
  EXPECT_GT(compared, 10);
}

}  // namespace
}  // namespace smnet::detect
