// The shipped detector on a freshly generated small test episode of the world it was trained for, end to
// end: Sweet Home 3D furniture (its test models), the homes look and the realistic capture; the episode
// generator renders both tours, the detector runs its sliding windows with the product's options
// (configs/detector.yaml), and the objects found with their class (3D IoU >= 0.25) stay above the floors
// set from the measurement in models/detector-homes-2026.md.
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
    const std::vector<Detection> detected = detector.Detect(scene.cloud);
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

}  // namespace
}  // namespace smnet::detect
