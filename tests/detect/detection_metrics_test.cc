#include "server/detect/detection_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/box_iou.h"
#include "common/error.h"
#include "common/options.h"

namespace smnet::detect {
namespace {

using ::testing::HasSubstr;

Box3 MakeBox(double x, double y, double z, double size = 1.0, double yaw = 0.0) {
  Box3 box;
  box.center = Eigen::Vector3d(x, y, z);
  box.size = Eigen::Vector3d::Constant(size);
  box.yaw = yaw;
  return box;
}

Detection MakeDetection(const Box3& box, int label, double score, std::vector<float> class_probabilities = {}) {
  Detection d;
  d.box = box;
  d.label = label;
  d.score = score;
  d.class_probabilities = std::move(class_probabilities);
  return d;
}

DetectionEvalOptions Options(int num_classes) {
  DetectionEvalOptions options;
  options.num_classes = num_classes;
  return options;
}

struct Scene {
  std::vector<Detection> predictions;
  std::vector<GroundTruthBox> truth;
};

DetectionEvalSummary Evaluate(const std::vector<Scene>& scenes, const DetectionEvalOptions& options) {
  DetectionEvaluator evaluator(options);
  for (const Scene& scene : scenes) evaluator.AddScene(scene.predictions, scene.truth);
  return evaluator.Summarize();
}

// The slow reference: rank the class's predictions by score (stable), match each against every unused
// same-class box of its scene by computing the IoU directly, then compute precision and recall at every
// rank and sum, at every rank where recall changes, the recall step times the largest precision at that
// rank or any later one.
double ReferenceAveragePrecision(const std::vector<Scene>& scenes, int label, double threshold) {
  struct Ranked {
    size_t scene;
    const Detection* detection;
  };
  std::vector<Ranked> ranked;
  std::vector<std::vector<bool>> used(scenes.size());
  int num_truth = 0;
  for (size_t s = 0; s < scenes.size(); ++s) {
    for (const Detection& d : scenes[s].predictions) {
      if (d.label == label) ranked.push_back({s, &d});
    }
    used[s].assign(scenes[s].truth.size(), false);
    for (const GroundTruthBox& t : scenes[s].truth) num_truth += t.label == label;
  }
  if (num_truth == 0) return std::numeric_limits<double>::quiet_NaN();
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const Ranked& a, const Ranked& b) { return a.detection->score > b.detection->score; });
  std::vector<double> precision, recall;
  int tp = 0;
  for (size_t k = 0; k < ranked.size(); ++k) {
    const Scene& scene = scenes[ranked[k].scene];
    int best = -1;
    double best_iou = 0.0;
    for (size_t g = 0; g < scene.truth.size(); ++g) {
      if (scene.truth[g].label != label || used[ranked[k].scene][g]) continue;
      const double iou = BoxIoU3D(ranked[k].detection->box, scene.truth[g].box);
      if (iou > best_iou) {
        best_iou = iou;
        best = static_cast<int>(g);
      }
    }
    if (best >= 0 && best_iou >= threshold) {
      used[ranked[k].scene][best] = true;
      ++tp;
    }
    precision.push_back(static_cast<double>(tp) / static_cast<double>(k + 1));
    recall.push_back(static_cast<double>(tp) / num_truth);
  }
  double ap = 0.0;
  for (size_t k = 0; k < ranked.size(); ++k) {
    const double previous_recall = k == 0 ? 0.0 : recall[k - 1];
    if (recall[k] == previous_recall) continue;
    const double best_precision = *std::max_element(precision.begin() + static_cast<long>(k), precision.end());
    ap += (recall[k] - previous_recall) * best_precision;
  }
  return ap;
}

// Seeded random scenes: ground-truth boxes in a 6 x 6 m room, predictions jittered copies of some of them
// (sometimes with the wrong label, sometimes twice) plus clutter; class 3 never has ground truth.
std::vector<Scene> RandomScenes(int num_scenes, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> position(0.0, 6.0), size(0.3, 1.5), yaw(-M_PI, M_PI), jitter(-0.25, 0.25),
      unit(0.0, 1.0);
  std::uniform_int_distribution<int> truth_label(0, 2), any_label(0, 3), count(0, 8);
  std::vector<Scene> scenes(num_scenes);
  for (Scene& scene : scenes) {
    const int num_truth = count(rng);
    for (int i = 0; i < num_truth; ++i) {
      GroundTruthBox t;
      t.box = MakeBox(position(rng), position(rng), 0.5, size(rng), yaw(rng));
      t.box.size.z() = size(rng);
      t.label = truth_label(rng);
      scene.truth.push_back(t);
      const int copies = unit(rng) < 0.2 ? 0 : (unit(rng) < 0.2 ? 2 : 1);
      for (int c = 0; c < copies; ++c) {
        Box3 box = t.box;
        box.center += Eigen::Vector3d(jitter(rng), jitter(rng), 0.5 * jitter(rng));
        box.size *= 1.0 + jitter(rng);
        box.yaw += jitter(rng);
        scene.predictions.push_back(MakeDetection(box, unit(rng) < 0.15 ? any_label(rng) : t.label, unit(rng)));
      }
    }
    const int clutter = count(rng) / 2;
    for (int i = 0; i < clutter; ++i) {
      scene.predictions.push_back(
          MakeDetection(MakeBox(position(rng), position(rng), 0.5, size(rng), yaw(rng)), any_label(rng), unit(rng)));
    }
  }
  return scenes;
}

TEST(DetectionMetrics, PerfectPredictionsHaveApOne) {
  std::vector<Scene> scenes(2);
  scenes[0].truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(3, 0, 0.5, 0.5, 0.3), 1}};
  scenes[1].truth = {{MakeBox(1, 1, 0.5, 2.0), 0}};
  for (Scene& scene : scenes) {
    for (const GroundTruthBox& t : scene.truth) scene.predictions.push_back(MakeDetection(t.box, t.label, 0.9));
  }
  const DetectionEvalSummary summary = Evaluate(scenes, Options(2));
  ASSERT_EQ(summary.thresholds.size(), 2u);
  for (const ThresholdSummary& t : summary.thresholds) {
    EXPECT_DOUBLE_EQ(t.average_precision[0], 1.0);
    EXPECT_DOUBLE_EQ(t.average_precision[1], 1.0);
    EXPECT_DOUBLE_EQ(t.mean_average_precision, 1.0);
    EXPECT_DOUBLE_EQ(t.precision, 1.0);
    EXPECT_DOUBLE_EQ(t.recall, 1.0);
  }
  EXPECT_EQ(summary.num_ground_truth, (std::vector<int64_t>{2, 1}));
  EXPECT_EQ(summary.num_predictions, (std::vector<int64_t>{2, 1}));
  EXPECT_DOUBLE_EQ(summary.omq.omq, 1.0);
}

TEST(DetectionMetrics, FalsePositiveRankedFirstHalvesAp) {
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}};
  scene.predictions = {MakeDetection(MakeBox(5, 5, 0.5), 0, 0.9), MakeDetection(MakeBox(0, 0, 0.5), 0, 0.8)};
  const DetectionEvalSummary summary = Evaluate({scene}, Options(1));
  EXPECT_DOUBLE_EQ(summary.thresholds[0].average_precision[0], 0.5);
  EXPECT_DOUBLE_EQ(summary.thresholds[0].precision, 0.5);
  // Ranked last, the same false positive costs nothing.
  scene.predictions[0].score = 0.7;
  EXPECT_DOUBLE_EQ(Evaluate({scene}, Options(1)).thresholds[0].average_precision[0], 1.0);
}

TEST(DetectionMetrics, DuplicatesAreFalsePositives) {
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(3, 0, 0.5), 0}};
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9), MakeDetection(MakeBox(0.05, 0, 0.5), 0, 0.8),
                       MakeDetection(MakeBox(3, 0, 0.5), 0, 0.7)};
  const ThresholdSummary t = Evaluate({scene}, Options(1)).thresholds[1];
  // Ranks: TP (recall 1/2, precision 1), FP (1/2, 1/2), TP (1, 2/3).
  EXPECT_DOUBLE_EQ(t.average_precision[0], 0.5 * 1.0 + 0.5 * 2.0 / 3.0);
  EXPECT_EQ(t.true_positives, 2);
  EXPECT_EQ(t.false_positives, 1);
}

TEST(DetectionMetrics, MatchesTheBestUnusedBox) {
  // Two overlapping boxes A (x = 0) and B (x = 0.2). The second prediction overlaps A most, but A is used,
  // so it matches B (IoU 0.88 / 1.12 > 0.5) and is a true positive.
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(0.2, 0, 0.5), 0}};
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9), MakeDetection(MakeBox(0.08, 0, 0.5), 0, 0.8)};
  ASSERT_GT(BoxIoU3D(scene.predictions[1].box, scene.truth[0].box),
            BoxIoU3D(scene.predictions[1].box, scene.truth[1].box));
  const DetectionEvalSummary summary = Evaluate({scene}, Options(1));
  EXPECT_DOUBLE_EQ(summary.thresholds[1].average_precision[0], 1.0);
  EXPECT_EQ(summary.thresholds[1].false_positives, 0);
}

TEST(DetectionMetrics, ThresholdDecidesTruePositives) {
  // Shifted by 0.5 m along x: IoU 0.5 / 1.5 = 1/3, a hit at 0.25 and a miss at 0.5.
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}};
  scene.predictions = {MakeDetection(MakeBox(0.5, 0, 0.5), 0, 0.9)};
  const DetectionEvalSummary summary = Evaluate({scene}, Options(1));
  EXPECT_DOUBLE_EQ(summary.thresholds[0].average_precision[0], 1.0);
  EXPECT_DOUBLE_EQ(summary.thresholds[1].average_precision[0], 0.0);
  EXPECT_DOUBLE_EQ(summary.thresholds[1].recall, 0.0);
}

TEST(DetectionMetrics, BoxesOnlyMatchWithinTheirScene) {
  std::vector<Scene> scenes(2);
  scenes[0].truth = {{MakeBox(0, 0, 0.5), 0}};
  scenes[0].predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.8)};
  scenes[1].truth = {{MakeBox(4, 4, 0.5), 0}};
  // Where scene 0's box is, but in scene 1: a false positive, ranked first.
  scenes[1].predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9)};
  const DetectionEvalSummary summary = Evaluate(scenes, Options(1));
  // Ranks: FP (recall 0), TP (recall 1/2, precision 1/2).
  EXPECT_DOUBLE_EQ(summary.thresholds[0].average_precision[0], 0.25);
  EXPECT_EQ(summary.num_scenes, 2);
}

TEST(DetectionMetrics, ClassesWithoutGroundTruthAreExcluded) {
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(3, 0, 0.5), 2}};
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9), MakeDetection(MakeBox(6, 0, 0.5), 1, 0.95)};
  const ThresholdSummary t = Evaluate({scene}, Options(4)).thresholds[0];
  EXPECT_DOUBLE_EQ(t.average_precision[0], 1.0);
  EXPECT_TRUE(std::isnan(t.average_precision[1]));
  EXPECT_DOUBLE_EQ(t.average_precision[2], 0.0);
  EXPECT_TRUE(std::isnan(t.average_precision[3]));
  EXPECT_DOUBLE_EQ(t.mean_average_precision, 0.5);
  // The class-1 prediction still counts against the overall precision.
  EXPECT_DOUBLE_EQ(t.precision, 0.5);
  EXPECT_DOUBLE_EQ(t.recall, 0.5);
}

TEST(DetectionMetrics, PerClassProposalsRankEachPredictionInEveryClass) {
  // A class-1 object predicted as class 0 (p = 0.6 / 0.4), a correct class-0 prediction, and one without
  // class probabilities, which joins its label's ranking only.
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 1}, {MakeBox(3, 0, 0.5), 0}};
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9, {0.6f, 0.4f}),
                       MakeDetection(MakeBox(3, 0, 0.5), 0, 0.5, {1.0f, 0.0f}),
                       MakeDetection(MakeBox(6, 0, 0.5), 1, 0.2)};
  const DetectionEvalSummary by_label = Evaluate({scene}, Options(2));
  // Class 0: FP (0.9), TP (0.5); class 1: FP (0.2) only.
  EXPECT_DOUBLE_EQ(by_label.thresholds[0].average_precision[0], 0.5);
  EXPECT_DOUBLE_EQ(by_label.thresholds[0].average_precision[1], 0.0);
  DetectionEvalOptions options = Options(2);
  options.per_class_proposals = true;
  const DetectionEvalSummary per_class = Evaluate({scene}, options);
  // Class 0: FP (0.54), TP (0.5); class 1: TP (0.36), FP (0.2), FP (0.0).
  EXPECT_DOUBLE_EQ(per_class.thresholds[0].average_precision[0], 0.5);
  EXPECT_DOUBLE_EQ(per_class.thresholds[0].average_precision[1], 1.0);
  EXPECT_DOUBLE_EQ(per_class.thresholds[0].mean_average_precision, 0.75);
  EXPECT_EQ(per_class.num_predictions, (std::vector<int64_t>{2, 3}));
  EXPECT_DOUBLE_EQ(per_class.omq.omq, by_label.omq.omq);
}

TEST(DetectionMetrics, NothingToEvaluateIsUndefined) {
  DetectionEvaluator evaluator(Options(2));
  evaluator.AddScene({}, {});
  const DetectionEvalSummary summary = evaluator.Summarize();
  EXPECT_TRUE(std::isnan(summary.thresholds[0].mean_average_precision));
  EXPECT_TRUE(std::isnan(summary.thresholds[0].precision));
  EXPECT_TRUE(std::isnan(summary.thresholds[0].recall));
  EXPECT_TRUE(std::isnan(summary.omq.omq));
  EXPECT_TRUE(std::isnan(summary.omq.mean_scene_omq));
  EXPECT_TRUE(std::isnan(summary.omq.average_pairwise_quality));
}

TEST(DetectionMetrics, ApMatchesSlowReferenceOnRandomScenes) {
  for (uint32_t seed = 1; seed <= 5; ++seed) {
    const std::vector<Scene> scenes = RandomScenes(12, seed);
    DetectionEvalOptions options = Options(4);
    options.iou_thresholds = {0.1, 0.25, 0.5, 0.75};
    const DetectionEvalSummary summary = Evaluate(scenes, options);
    for (size_t t = 0; t < options.iou_thresholds.size(); ++t) {
      for (int c = 0; c < 4; ++c) {
        const double expected = ReferenceAveragePrecision(scenes, c, options.iou_thresholds[t]);
        const double got = summary.thresholds[t].average_precision[c];
        if (std::isnan(expected)) {
          EXPECT_TRUE(std::isnan(got)) << "seed " << seed << " class " << c;
        } else {
          EXPECT_NEAR(got, expected, 1e-12)
              << "seed " << seed << " threshold " << options.iou_thresholds[t] << " class " << c;
        }
      }
    }
    // The random scenes are not trivial: some AP is strictly between 0 and 1.
    const double ap = summary.thresholds[2].mean_average_precision;
    EXPECT_GT(ap, 0.0);
    EXPECT_LT(ap, 1.0);
  }
}

TEST(DetectionMetrics, ApDoesNotDependOnSceneOrder) {
  std::vector<Scene> scenes = RandomScenes(15, 99);
  const DetectionEvalSummary before = Evaluate(scenes, Options(4));
  std::mt19937 rng(3);
  std::shuffle(scenes.begin(), scenes.end(), rng);
  const DetectionEvalSummary after = Evaluate(scenes, Options(4));
  for (size_t t = 0; t < before.thresholds.size(); ++t) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_DOUBLE_EQ(before.thresholds[t].average_precision[c], after.thresholds[t].average_precision[c]);
    }
    EXPECT_DOUBLE_EQ(before.thresholds[t].mean_average_precision, after.thresholds[t].mean_average_precision);
  }
  EXPECT_NEAR(before.omq.omq, after.omq.omq, 1e-12);
}

TEST(DetectionMetrics, OmqOfAPerfectMapIsOne) {
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(3, 0, 0.5), 1}};
  scene.predictions = {MakeDetection(MakeBox(3, 0, 0.5), 1, 0.4, {0.0f, 1.0f}),
                       MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9)};
  const OmqSummary omq = Evaluate({scene}, Options(2)).omq;
  EXPECT_DOUBLE_EQ(omq.omq, 1.0);
  EXPECT_DOUBLE_EQ(omq.mean_scene_omq, 1.0);
  EXPECT_DOUBLE_EQ(omq.average_pairwise_quality, 1.0);
  EXPECT_EQ(omq.true_positives, 2);
  EXPECT_EQ(omq.false_positives, 0);
  EXPECT_EQ(omq.false_negatives, 0);
}

TEST(DetectionMetrics, OmqFalsePositiveCostsItsConfidence) {
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}};
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9),
                       MakeDetection(MakeBox(5, 0, 0.5), 1, 0.9, {0.2f, 0.5f, 0.3f})};
  const OmqSummary omq = Evaluate({scene}, Options(3)).omq;
  EXPECT_DOUBLE_EQ(omq.omq, 1.0 / (1.0 + 0.5));
  EXPECT_EQ(omq.false_positives, 1);
  EXPECT_DOUBLE_EQ(omq.false_positive_cost, 0.5);
  // Without class probabilities a false positive costs 1.
  scene.predictions[1].class_probabilities.clear();
  EXPECT_DOUBLE_EQ(Evaluate({scene}, Options(3)).omq.omq, 0.5);
}

TEST(DetectionMetrics, OmqPairQualityIsTheGeometricMeanOfIouAndLabelProbability) {
  // Shifted by 1/3 m along x: IoU (2/3) / (4/3) = 1/2, with the right label at probability 1.
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 1}};
  scene.predictions = {MakeDetection(MakeBox(1.0 / 3.0, 0, 0.5), 1, 0.9, {0.0f, 1.0f})};
  OmqSummary omq = Evaluate({scene}, Options(2)).omq;
  EXPECT_NEAR(omq.omq, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(omq.average_spatial_quality, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(omq.average_label_quality, 1.0);
  // A perfect box whose probability of the true class is 1/4 has quality 1/2.
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9, {0.75f, 0.25f})};
  omq = Evaluate({scene}, Options(2)).omq;
  EXPECT_DOUBLE_EQ(omq.omq, 0.5);
  EXPECT_EQ(omq.true_positives, 1);
  // A wrong label without probabilities has quality 0: a false positive and a false negative.
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9)};
  omq = Evaluate({scene}, Options(2)).omq;
  EXPECT_DOUBLE_EQ(omq.omq, 0.0);
  EXPECT_EQ(omq.true_positives, 0);
  EXPECT_EQ(omq.false_positives, 1);
  EXPECT_EQ(omq.false_negatives, 1);
}

TEST(DetectionMetrics, OmqUsesTheOptimalAssignment) {
  // Prediction 0 overlaps box 0 best, but only prediction 0 overlaps box 1: greedy matching would leave
  // box 1 unmatched; the optimal assignment matches both.
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(0.6, 0, 0.5), 0}};
  scene.predictions = {MakeDetection(MakeBox(0.2, 0, 0.5), 0, 0.9), MakeDetection(MakeBox(-0.5, 0, 0.5), 0, 0.8)};
  ASSERT_EQ(BoxIoU3D(scene.predictions[1].box, scene.truth[1].box), 0.0);
  const OmqSummary omq = Evaluate({scene}, Options(1)).omq;
  EXPECT_EQ(omq.true_positives, 2);
  const double expected = std::sqrt(BoxIoU3D(scene.predictions[0].box, scene.truth[1].box)) +
                          std::sqrt(BoxIoU3D(scene.predictions[1].box, scene.truth[0].box));
  EXPECT_NEAR(omq.omq, expected / 2.0, 1e-12);
}

TEST(DetectionMetrics, OmqIsPooledOverScenesAndAlsoAveragedPerScene) {
  std::vector<Scene> scenes(2);
  scenes[0].truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(2, 0, 0.5), 0}, {MakeBox(4, 0, 0.5), 0}};
  for (const GroundTruthBox& t : scenes[0].truth) scenes[0].predictions.push_back(MakeDetection(t.box, 0, 0.9));
  scenes[1].truth = {{MakeBox(0, 0, 0.5), 0}};
  const OmqSummary omq = Evaluate(scenes, Options(1)).omq;
  EXPECT_DOUBLE_EQ(omq.omq, 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(omq.mean_scene_omq, 0.5);
  EXPECT_EQ(omq.false_negatives, 1);
}

TEST(DetectionMetrics, RejectsBadInputAndAddsNothing) {
  DetectionEvaluator evaluator(Options(2));
  const auto error = [&](const std::vector<Detection>& predictions, const std::vector<GroundTruthBox>& truth) {
    try {
      evaluator.AddScene(predictions, truth);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const Box3 good = MakeBox(0, 0, 0.5);
  Box3 flat = good;
  flat.size.z() = 0.0;
  EXPECT_THAT(error({MakeDetection(good, 2, 0.5)}, {}), HasSubstr("scene 0, prediction 0: label 2 is not in [0, 2)"));
  EXPECT_THAT(error({MakeDetection(good, 0, 0.5), MakeDetection(flat, 0, 0.5)}, {}),
              HasSubstr("prediction 1: invalid box"));
  EXPECT_THAT(error({MakeDetection(good, 0, std::numeric_limits<double>::quiet_NaN())}, {}),
              HasSubstr("score is not finite"));
  EXPECT_THAT(error({MakeDetection(good, 0, 0.5, {1.0f})}, {}), HasSubstr("1 class probabilities for 2 classes"));
  EXPECT_THAT(error({MakeDetection(good, 0, 0.5, {1.5f, 0.0f})}, {}), HasSubstr("not in [0, 1]"));
  EXPECT_THAT(error({}, {{good, -1}}), HasSubstr("ground-truth box 0: label -1"));
  EXPECT_THAT(error({}, {{good, 0}, {flat, 0}}), HasSubstr("ground-truth box 1: invalid box"));
  const DetectionEvalSummary summary = evaluator.Summarize();
  EXPECT_EQ(summary.num_scenes, 0);
  EXPECT_EQ(summary.num_ground_truth, (std::vector<int64_t>{0, 0}));
}

TEST(DetectionMetrics, OptionsAreChecked) {
  EXPECT_THAT([] { DetectionEvaluator evaluator(Options(0)); },
              ::testing::ThrowsMessage<OptionsError>(HasSubstr("DetectionEvalOptions.num_classes = 0")));
  DetectionEvalOptions options;
  options.iou_thresholds = {0.25, 0.0};
  EXPECT_THAT([&] { options.Check(); },
              ::testing::ThrowsMessage<OptionsError>(HasSubstr("DetectionEvalOptions.iou_thresholds[1] = 0")));
  options.iou_thresholds = {};
  EXPECT_THROW(options.Check(), OptionsError);
  options.iou_thresholds = {1.0};
  EXPECT_NO_THROW(options.Check());

  DetectionEvalOptions loaded;
  LoadOptions(OptionsNode::Parse("num_classes: 4\niou_thresholds: [0.5, 0.7]\n", "eval.yaml"), &loaded);
  EXPECT_EQ(loaded.num_classes, 4);
  EXPECT_EQ(loaded.iou_thresholds, (std::vector<double>{0.5, 0.7}));
  EXPECT_THROW(LoadOptions(OptionsNode::Parse("iou_thresholds: [1.5]\n", "eval.yaml"), &loaded), OptionsError);
}

TEST(DetectionMetrics, LabelSummaryTakesEachBoxsBestScoringOverlapOfAnyLabel) {
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(3, 0, 0.5), 0}, {MakeBox(6, 0, 0.5), 1}, {MakeBox(9, 0, 0.5), 1}};
  scene.predictions = {
      MakeDetection(MakeBox(0, 0, 0.5), 1, 0.9),         // box 0 found, labelled 1: wrong
      MakeDetection(MakeBox(0.1, 0, 0.5), 0, 0.5),       // box 0 again, lower: ignored
      MakeDetection(MakeBox(3.5, 0, 0.5), 0, 0.8),       // box 1 at IoU 1/3: found, right
      MakeDetection(MakeBox(6, 0, 0.5), 1, 0.7),         // box 2: found, right
      MakeDetection(MakeBox(9.9, 0, 0.5), 1, 0.95)};     // box 3 at IoU 0.1/1.9: not found
  const DetectionEvalSummary summary = Evaluate({scene}, Options(2));
  const LabelSummary& labels = summary.labels;
  EXPECT_DOUBLE_EQ(labels.iou_threshold, 0.25);
  EXPECT_EQ(labels.found, (std::vector<int64_t>{2, 1}));
  EXPECT_EQ(labels.confusion, (std::vector<std::vector<int64_t>>{{1, 1}, {0, 1}}));
  EXPECT_DOUBLE_EQ(labels.accuracy, 2.0 / 3.0);
  const std::string report = summary.BriefReport({"chair", "bag"});
  EXPECT_THAT(report, HasSubstr("label accuracy@25               0.6667  (of 3 boxes found"));
  EXPECT_THAT(report, HasSubstr("chair as bag 1/2"));
  EXPECT_THAT(Evaluate({}, Options(2)).BriefReport({}), HasSubstr("label accuracy@25               -"));
}

TEST(DetectionMetrics, LabelSummaryGivesTheMedianErrorsOfTheFoundBoxes) {
  // Yaw errors 0.1 (a half turn off), 0.2, 0.3 and 0.4 rad; centre errors 0, 0.3, 0.1 and 0.2 m; size
  // errors ln 1.1, 0, ln 1.2 and ln 1.3: each median is the mean of the two middle values.
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}, {MakeBox(3, 0, 0.5), 0}, {MakeBox(6, 0, 0.5), 1}, {MakeBox(9, 0, 0.5), 1}};
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5, 1.1, M_PI + 0.1), 0, 0.9),
                       MakeDetection(MakeBox(3.3, 0, 0.5, 1.0, -0.2), 1, 0.8),
                       MakeDetection(MakeBox(6, 0.1, 0.5, 1.2, 0.3), 1, 0.7),
                       MakeDetection(MakeBox(9, 0, 0.7, 1.3, 0.4), 1, 0.6)};
  const DetectionEvalSummary summary = Evaluate({scene}, Options(2));
  const LabelSummary& labels = summary.labels;
  ASSERT_EQ(labels.found, (std::vector<int64_t>{2, 2}));
  EXPECT_NEAR(labels.median_yaw_error_deg, 0.25 * 180.0 / M_PI, 1e-9);
  EXPECT_NEAR(labels.median_center_error, 0.15, 1e-9);
  EXPECT_NEAR(labels.median_size_error, 0.5 * (std::log(1.1) + std::log(1.2)), 1e-9);
  EXPECT_THAT(summary.BriefReport({"chair", "bag"}), HasSubstr("yaw 14.3239 deg, centre 0.1500 m, size 0.1388"));
  const LabelSummary nothing_found = Evaluate({}, Options(2)).labels;
  EXPECT_TRUE(std::isnan(nothing_found.median_yaw_error_deg));
  EXPECT_TRUE(std::isnan(nothing_found.median_center_error));
  EXPECT_TRUE(std::isnan(nothing_found.median_size_error));
}

TEST(DetectionMetrics, BriefReportListsClassesAndMetrics) {
  Scene scene;
  scene.truth = {{MakeBox(0, 0, 0.5), 0}};
  scene.predictions = {MakeDetection(MakeBox(0, 0, 0.5), 0, 0.9), MakeDetection(MakeBox(4, 0, 0.5), 1, 0.5)};
  const DetectionEvalSummary summary = Evaluate({scene}, Options(2));
  const std::string report = summary.BriefReport({"chair", "potted_plant"});
  EXPECT_THAT(report, HasSubstr("AP@25"));
  EXPECT_THAT(report, HasSubstr("AP@50"));
  EXPECT_THAT(report, HasSubstr("chair"));
  EXPECT_THAT(report, HasSubstr("potted_plant        0        -        -"));
  EXPECT_THAT(report, HasSubstr("mAP@25"));
  EXPECT_THAT(report, HasSubstr("1.0000  (over 1 of 2 classes)"));
  EXPECT_THAT(report, HasSubstr("OMQ"));
  EXPECT_THAT(report, HasSubstr("0.5000"));
  EXPECT_THAT(summary.BriefReport({}), HasSubstr("class 1"));
  EXPECT_THROW(summary.BriefReport({"chair"}), InputError);
}

}  // namespace
}  // namespace smnet::detect
