#include "common/nms.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/box_iou.h"
#include "common/error.h"

namespace smnet {
namespace {

using ::testing::HasSubstr;

Box3 MakeBox(const Eigen::Vector3d& center, const Eigen::Vector3d& size, double yaw) {
  Box3 box;
  box.center = center;
  box.size = size;
  box.yaw = yaw;
  return box;
}

// Straightforward greedy suppression: take the best remaining box, suppress every later box it overlaps.
std::vector<size_t> BruteForceNms(const std::vector<Box3>& boxes, const std::vector<double>& scores,
                                  double iou_threshold, const std::vector<int>* labels) {
  std::vector<size_t> order(boxes.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t i, size_t j) {
    return scores[i] != scores[j] ? scores[i] > scores[j] : i < j;
  });
  std::vector<bool> suppressed(boxes.size(), false);
  std::vector<size_t> kept;
  for (size_t rank = 0; rank < order.size(); ++rank) {
    const size_t i = order[rank];
    if (suppressed[i]) continue;
    kept.push_back(i);
    for (size_t later = rank + 1; later < order.size(); ++later) {
      const size_t j = order[later];
      if (labels != nullptr && (*labels)[i] != (*labels)[j]) continue;
      if (BoxIoU3D(boxes[i], boxes[j]) > iou_threshold) suppressed[j] = true;
    }
  }
  return kept;
}

// A cluttered scene: boxes crowded into a small area so that many overlap, scores on a coarse grid so
// that some tie, labels in {0, 1, 2}; some boxes are exact copies of earlier ones.
struct Scene {
  std::vector<Box3> boxes;
  std::vector<double> scores;
  std::vector<int> labels;
};

Scene RandomScene(unsigned seed, int n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Scene scene;
  for (int i = 0; i < n; ++i) {
    if (i > 0 && unit(rng) < 0.1) {
      scene.boxes.push_back(scene.boxes[static_cast<size_t>(unit(rng) * i)]);
    } else {
      scene.boxes.push_back(MakeBox(Eigen::Vector3d(8 * unit(rng), 8 * unit(rng), unit(rng)),
                                    Eigen::Vector3d(0.3 + 2 * unit(rng), 0.3 + 2 * unit(rng), 0.3 + unit(rng)),
                                    2 * M_PI * unit(rng)));
    }
    scene.scores.push_back(std::round(20 * unit(rng)) / 20);
    scene.labels.push_back(static_cast<int>(3 * unit(rng)));
  }
  return scene;
}

NmsOptions Options(double iou_threshold, bool class_aware = false) {
  NmsOptions options;
  options.iou_threshold = iou_threshold;
  options.class_aware = class_aware;
  return options;
}

// True when box i comes before box j in the greedy order.
bool Precedes(const std::vector<double>& scores, size_t i, size_t j) {
  return scores[i] > scores[j] || (scores[i] == scores[j] && i < j);
}

template <typename Exception, typename Function>
std::string ThrownMessage(Function function) {
  try {
    function();
  } catch (const Exception& e) {
    return e.what();
  }
  ADD_FAILURE() << "nothing was thrown";
  return "";
}

TEST(NmsReference, MatchesBruteForceOnRandomScenes) {
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const Scene scene = RandomScene(seed, 300);
    for (const double threshold : {0.0, 0.1, 0.25, 0.5, 0.9}) {
      for (const bool class_aware : {false, true}) {
        const std::vector<size_t> kept = NonMaxSuppression3D(scene.boxes, scene.scores, Options(threshold, class_aware),
                                                             class_aware ? &scene.labels : nullptr);
        const std::vector<size_t> expected =
            BruteForceNms(scene.boxes, scene.scores, threshold, class_aware ? &scene.labels : nullptr);
        EXPECT_EQ(kept, expected) << "seed " << seed << " threshold " << threshold << " class_aware " << class_aware;
      }
    }
  }
}

TEST(NmsProperties, KeptBoxesDoNotOverlapAndSuppressedBoxesAreCovered) {
  for (unsigned seed = 10; seed <= 13; ++seed) {
    const Scene scene = RandomScene(seed, 200);
    for (const double threshold : {0.1, 0.25, 0.5}) {
      const std::vector<size_t> kept = NonMaxSuppression3D(scene.boxes, scene.scores, Options(threshold));
      for (size_t k = 1; k < kept.size(); ++k) EXPECT_TRUE(Precedes(scene.scores, kept[k - 1], kept[k]));
      std::vector<bool> is_kept(scene.boxes.size(), false);
      for (const size_t i : kept) is_kept[i] = true;
      for (const size_t i : kept) {
        for (const size_t j : kept) {
          if (i == j) continue;
          EXPECT_LE(BoxIoU3D(scene.boxes[i], scene.boxes[j]), threshold) << i << " and " << j << " kept";
        }
      }
      for (size_t j = 0; j < scene.boxes.size(); ++j) {
        if (is_kept[j]) continue;
        const bool covered = std::any_of(kept.begin(), kept.end(), [&](size_t i) {
          return Precedes(scene.scores, i, j) && BoxIoU3D(scene.boxes[i], scene.boxes[j]) > threshold;
        });
        EXPECT_TRUE(covered) << "box " << j << " suppressed without a better overlapping kept box";
      }
    }
  }
}

TEST(NmsProperties, ThresholdOneKeepsEveryBox) {
  const Scene scene = RandomScene(20, 150);
  std::vector<size_t> everything(scene.boxes.size());
  std::iota(everything.begin(), everything.end(), size_t{0});
  std::sort(everything.begin(), everything.end(), [&](size_t i, size_t j) { return Precedes(scene.scores, i, j); });
  EXPECT_EQ(NonMaxSuppression3D(scene.boxes, scene.scores, Options(1.0)), everything);
}

TEST(NmsProperties, EmptyInputKeepsNothing) {
  EXPECT_TRUE(NonMaxSuppression3D({}, {}, NmsOptions()).empty());
}

TEST(NmsIdenticalBoxes, KeepsOnlyTheHighestScore) {
  const Box3 box = MakeBox(Eigen::Vector3d(1, 2, 0), Eigen::Vector3d(2, 1, 1), 0.4);
  const std::vector<Box3> boxes(5, box);
  EXPECT_EQ(NonMaxSuppression3D(boxes, {0.3, 0.5, 0.9, 0.1, 0.7}, NmsOptions()), std::vector<size_t>{2});
}

TEST(NmsIdenticalBoxes, TiedScoresKeepTheLowestIndex) {
  const Box3 box = MakeBox(Eigen::Vector3d(1, 2, 0), Eigen::Vector3d(2, 1, 1), 0.4);
  const std::vector<Box3> boxes(4, box);
  EXPECT_EQ(NonMaxSuppression3D(boxes, {0.5, 0.8, 0.8, 0.8}, NmsOptions()), std::vector<size_t>{1});
  EXPECT_EQ(NonMaxSuppression3D(boxes, {0.8, 0.8, 0.8, 0.8}, NmsOptions()), std::vector<size_t>{0});
}

TEST(NmsClassAware, OnlySameLabelsSuppressEachOther) {
  const Box3 box = MakeBox(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 1, 1), 0.0);
  const Box3 moved = MakeBox(Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(1, 1, 1), 0.05);
  const std::vector<Box3> boxes = {box, moved, box, moved};
  const std::vector<double> scores = {0.9, 0.8, 0.7, 0.6};
  const std::vector<int> labels = {0, 1, 1, 0};
  EXPECT_EQ(NonMaxSuppression3D(boxes, scores, Options(0.25, true), &labels), (std::vector<size_t>{0, 1}));
  EXPECT_EQ(NonMaxSuppression3D(boxes, scores, Options(0.25, false), &labels), std::vector<size_t>{0});
  EXPECT_EQ(NonMaxSuppression3D(boxes, scores, Options(0.25, false)), std::vector<size_t>{0});
}

TEST(NmsBadInput, SizeMismatchThrows) {
  const std::vector<Box3> boxes(3);
  EXPECT_THAT(ThrownMessage<InputError>([&] { NonMaxSuppression3D(boxes, {0.1, 0.2}, NmsOptions()); }),
              HasSubstr("3 boxes but 2 scores"));
  const std::vector<int> labels = {0, 1};
  EXPECT_THAT(ThrownMessage<InputError>([&] {
                NonMaxSuppression3D(boxes, {0.1, 0.2, 0.3}, Options(0.25, true), &labels);
              }),
              HasSubstr("3 boxes but 2 labels"));
  EXPECT_THAT(ThrownMessage<InputError>([&] { NonMaxSuppression3D(boxes, {0.1, 0.2, 0.3}, Options(0.25, true)); }),
              HasSubstr("no labels"));
}

TEST(NmsBadInput, NanScoreThrows) {
  const std::vector<Box3> boxes(3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(ThrownMessage<InputError>([&] { NonMaxSuppression3D(boxes, {0.1, nan, 0.3}, NmsOptions()); }),
              HasSubstr("score 1 is NaN"));
}

TEST(NmsBadInput, ThresholdOutOfRangeThrows) {
  const std::vector<Box3> boxes(2);
  EXPECT_THAT(ThrownMessage<OptionsError>([&] { NonMaxSuppression3D(boxes, {0.1, 0.2}, Options(1.5)); }),
              HasSubstr("NmsOptions.iou_threshold = 1.5: must be in [0, 1]"));
  EXPECT_THROW(Options(-0.1).Check(), OptionsError);
  EXPECT_NO_THROW(Options(0.0).Check());
  EXPECT_NO_THROW(Options(1.0).Check());
}

TEST(NmsOptionsLoading, ReadsKeysAndChecksRange) {
  NmsOptions options;
  LoadOptions(OptionsNode::Parse("iou_threshold: 0.4\nclass_aware: true\n", "nms.yaml"), &options);
  EXPECT_EQ(options.iou_threshold, 0.4);
  EXPECT_TRUE(options.class_aware);

  NmsOptions defaults;
  LoadOptions(OptionsNode::Parse("", "nms.yaml"), &defaults);
  EXPECT_EQ(defaults.iou_threshold, 0.25);
  EXPECT_FALSE(defaults.class_aware);

  NmsOptions bad;
  EXPECT_THAT(ThrownMessage<OptionsError>(
                  [&] { LoadOptions(OptionsNode::Parse("iou_threshold: 1.5\n", "nms.yaml"), &bad); }),
              HasSubstr("NmsOptions.iou_threshold = 1.5: must be in [0, 1]"));
}

TEST(AlignBoxYaw, KeepsTheSolidBoxAndBringsItsYawWithin45Degrees) {
  const Scene scene = RandomScene(30, 60);
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> angle(-10.0, 10.0);
  for (const Box3& box : scene.boxes) {
    const double reference = angle(rng);
    const Box3 aligned = AlignBoxYaw(box, reference);
    EXPECT_LE(std::abs(WrapAngle(aligned.yaw - reference)), 0.25 * M_PI + 1e-9);
    EXPECT_NEAR(BoxIoU3D(aligned, box), 1.0, 1e-6) << "yaw " << box.yaw << " reference " << reference;
  }
  const Box3 half = AlignBoxYaw(MakeBox(Eigen::Vector3d::Zero(), Eigen::Vector3d(2, 1, 3), 0.0), M_PI);
  EXPECT_NEAR(half.yaw, M_PI, 1e-12);
  EXPECT_EQ(half.size, Eigen::Vector3d(2, 1, 3));
  const Box3 quarter = AlignBoxYaw(MakeBox(Eigen::Vector3d::Zero(), Eigen::Vector3d(2, 1, 3), 0.1), 0.5 * M_PI + 0.2);
  EXPECT_NEAR(quarter.yaw, 0.5 * M_PI + 0.1, 1e-12);
  EXPECT_EQ(quarter.size, Eigen::Vector3d(1, 2, 3));
}

TEST(FusionGroups, MatchesBruteForceOnRandomScenes) {
  for (unsigned seed = 40; seed <= 42; ++seed) {
    const Scene scene = RandomScene(seed, 200);
    const std::vector<size_t> kept = NonMaxSuppression3D(scene.boxes, scene.scores, Options(0.25));
    for (const double threshold : {0.1, 0.25, 0.6, 1.0}) {
      for (const bool class_aware : {false, true}) {
        const std::vector<std::vector<size_t>> groups =
            FusionGroups(scene.boxes, kept, threshold, class_aware ? &scene.labels : nullptr);
        ASSERT_EQ(groups.size(), kept.size());
        for (size_t g = 0; g < kept.size(); ++g) {
          std::vector<size_t> expected = {kept[g]};
          for (size_t j = 0; j < scene.boxes.size(); ++j) {
            if (j == kept[g] || (class_aware && scene.labels[j] != scene.labels[kept[g]])) continue;
            if (BoxIoU3D(scene.boxes[kept[g]], scene.boxes[j]) >= threshold) expected.push_back(j);
          }
          EXPECT_EQ(groups[g], expected) << "seed " << seed << " threshold " << threshold << " group " << g;
        }
      }
    }
  }
}

TEST(FuseBoxes, WeightsCentresSizesAndYawsInTheFirstBoxFrame) {
  const std::vector<Box3> boxes = {
      MakeBox(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 1, 1), 0.1),
      // The same solid as a box of yaw -0.1 and size (2, 1.4, 1), written turned by a quarter turn.
      MakeBox(Eigen::Vector3d(1, 2, 0.4), Eigen::Vector3d(1.4, 2, 1), -0.1 + 0.5 * M_PI),
      MakeBox(Eigen::Vector3d(9, 9, 9), Eigen::Vector3d(5, 5, 5), 1.0),
  };
  const std::vector<double> weights = {1.0, 3.0, 0.5};
  const Box3 fused = FuseBoxes(boxes, weights, {0, 1});
  EXPECT_TRUE(fused.center.isApprox(Eigen::Vector3d(0.75, 1.5, 0.3), 1e-12));
  EXPECT_TRUE(fused.size.isApprox(Eigen::Vector3d(2, 1.3, 1), 1e-12));
  EXPECT_NEAR(fused.yaw, -0.05, 1e-12);
  const Box3 alone = FuseBoxes(boxes, weights, {2});
  EXPECT_TRUE(alone.center.isApprox(boxes[2].center) && alone.size.isApprox(boxes[2].size));
  EXPECT_DOUBLE_EQ(alone.yaw, 1.0);
}

TEST(FuseBoxes, BadInputThrows) {
  const std::vector<Box3> boxes(2);
  EXPECT_THAT(ThrownMessage<InputError>([&] { FuseBoxes(boxes, {1.0, 1.0}, {}); }), HasSubstr("no members"));
  EXPECT_THAT(ThrownMessage<InputError>([&] { FuseBoxes(boxes, {1.0}, {0}); }), HasSubstr("2 boxes but 1 weights"));
  EXPECT_THAT(ThrownMessage<InputError>([&] { FuseBoxes(boxes, {1.0, 1.0}, {0, 2}); }),
              HasSubstr("member 2 is out of range"));
  EXPECT_THAT(ThrownMessage<InputError>([&] { FuseBoxes(boxes, {1.0, 0.0}, {0, 1}); }),
              HasSubstr("weight 1 is not positive"));
  EXPECT_THAT(ThrownMessage<OptionsError>([&] { FusionGroups(boxes, {0}, 0.0); }), HasSubstr("iou_threshold"));
  EXPECT_THAT(ThrownMessage<InputError>([&] { FusionGroups(boxes, {3}, 0.5); }), HasSubstr("kept index 3"));
}

}  // namespace
}  // namespace smnet
