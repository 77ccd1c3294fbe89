#include "server/detect/detection_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet::detect {
namespace {

using ::testing::HasSubstr;

Box3 RandomBox(std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, 2.0);
  std::uniform_real_distribution<double> size(0.1, 2.0), yaw(-M_PI, M_PI);
  Box3 box;
  box.center = Eigen::Vector3d(n(*rng), n(*rng), n(*rng));
  box.size = Eigen::Vector3d(size(*rng), size(*rng), size(*rng));
  box.yaw = yaw(*rng);
  return box;
}

DetectionSet ExampleDetections(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  DetectionSet set;
  set.classes = {"chair", "bed", "shoe"};
  for (int s = 0; s < 3; ++s) {
    DetectionScene scene;
    scene.id = "test-0000" + std::to_string(s) + "/a";
    for (int i = 0; i < 2 + s; ++i) {
      Detection d;
      d.box = RandomBox(&rng);
      d.label = (s + i) % 3;
      d.score = unit(rng) / 3.0;
      if (i % 2 == 0) d.class_probabilities = {unit(rng), unit(rng), unit(rng)};
      if (i % 3 == 1) d.descriptor = {unit(rng) - 0.5f, 1e-30f, -3e30f, 1e-40f, unit(rng)};
      d.candidate = i == 2;
      scene.detections.push_back(d);
    }
    set.scenes.push_back(scene);
  }
  set.scenes.push_back({"empty", {}});
  return set;
}

TruthSet ExampleTruth(uint32_t seed) {
  std::mt19937 rng(seed);
  TruthSet set;
  set.classes = {"chair", "bed", "shoe"};
  for (int s = 0; s < 2; ++s) {
    TruthScene scene;
    scene.id = "test-0000" + std::to_string(s) + "/b";
    for (int i = 0; i < 3; ++i) scene.boxes.push_back({RandomBox(&rng), (s + 2 * i) % 3});
    set.scenes.push_back(scene);
  }
  return set;
}

void ExpectSameBox(const Box3& a, const Box3& b) {
  EXPECT_EQ(a.center, b.center);
  EXPECT_EQ(a.size, b.size);
  EXPECT_EQ(a.yaw, b.yaw);
}

template <typename Function>
std::string ErrorOf(Function function) {
  try {
    function();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string DetectionsError(const std::string& json) {
  return ErrorOf([&] { DetectionSetFromJson(json, "pred.json"); });
}

std::string TruthError(const std::string& json) {
  return ErrorOf([&] { TruthSetFromJson(json, "gt.json"); });
}

// `text` with the first occurrence of `from` replaced by `to`.
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(DetectionIo, FilesRoundTripExactly) {
  const std::string dir = ::testing::TempDir() + "/smnet_detection_io_test";
  std::filesystem::create_directories(dir);
  const DetectionSet detections = ExampleDetections(1);
  const TruthSet truth = ExampleTruth(2);
  WriteDetectionSet(dir + "/pred.json", detections);
  WriteTruthSet(dir + "/gt.json", truth);
  EXPECT_FALSE(std::filesystem::exists(dir + "/pred.json.tmp"));

  const DetectionSet d = ReadDetectionSet(dir + "/pred.json");
  EXPECT_EQ(d.classes, detections.classes);
  ASSERT_EQ(d.scenes.size(), detections.scenes.size());
  for (size_t s = 0; s < d.scenes.size(); ++s) {
    EXPECT_EQ(d.scenes[s].id, detections.scenes[s].id);
    ASSERT_EQ(d.scenes[s].detections.size(), detections.scenes[s].detections.size());
    for (size_t i = 0; i < d.scenes[s].detections.size(); ++i) {
      const Detection& a = detections.scenes[s].detections[i];
      const Detection& b = d.scenes[s].detections[i];
      ExpectSameBox(a.box, b.box);
      EXPECT_EQ(a.label, b.label);
      EXPECT_EQ(a.score, b.score);
      EXPECT_EQ(a.class_probabilities, b.class_probabilities);
      EXPECT_EQ(a.descriptor, b.descriptor);
      EXPECT_EQ(a.candidate, b.candidate);
    }
  }

  const TruthSet t = ReadTruthSet(dir + "/gt.json");
  EXPECT_EQ(t.classes, truth.classes);
  ASSERT_EQ(t.scenes.size(), truth.scenes.size());
  for (size_t s = 0; s < t.scenes.size(); ++s) {
    EXPECT_EQ(t.scenes[s].id, truth.scenes[s].id);
    ASSERT_EQ(t.scenes[s].boxes.size(), truth.scenes[s].boxes.size());
    for (size_t i = 0; i < t.scenes[s].boxes.size(); ++i) {
      ExpectSameBox(t.scenes[s].boxes[i].box, truth.scenes[s].boxes[i].box);
      EXPECT_EQ(t.scenes[s].boxes[i].label, truth.scenes[s].boxes[i].label);
    }
  }
  EXPECT_THAT(ErrorOf([&] { ReadTruthSet(dir + "/missing.json"); }), HasSubstr("missing.json"));
  std::filesystem::remove_all(dir);
}

TEST(DetectionIo, LabelsAreWrittenAsNames) {
  const std::string text = DetectionSetToJson(ExampleDetections(3), -1);
  EXPECT_THAT(text, HasSubstr("\"schema\":\"smnet.detections\""));
  EXPECT_THAT(text, HasSubstr("\"label\":\"bed\""));
  EXPECT_THAT(TruthSetToJson(ExampleTruth(3), -1), HasSubstr("\"label\":\"shoe\""));
  // Floats are written with the fewest digits that read back exactly.
  DetectionSet set = ExampleDetections(3);
  set.scenes[0].detections[0].class_probabilities = {0.7f, 0.2f, 0.1f};
  EXPECT_THAT(DetectionSetToJson(set, -1), HasSubstr("\"class_probabilities\":[0.7,0.2,0.1]"));
}

TEST(DetectionIo, DetectionErrorsNameTheFileAndThePath) {
  const std::string text = DetectionSetToJson(ExampleDetections(4), -1);
  EXPECT_THAT(DetectionsError("{"), HasSubstr("pred.json: not valid JSON"));
  EXPECT_THAT(DetectionsError(Replace(text, "smnet.detections", "smnet.boxes")), HasSubstr("pred.json: $.schema"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"version\":1", "\"version\":2")), HasSubstr("unsupported version"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"label\":\"bed\"", "\"label\":\"sofa\"")),
              HasSubstr("$.scenes[0].detections[1].label: unknown class 'sofa'"));
  // JSON has no infinity or NaN; a number too large for a double is a parse error.
  EXPECT_THAT(DetectionsError(Replace(text, "\"score\":", "\"score\":1e999,\"was\":")),
              HasSubstr("pred.json: not valid JSON: [json.exception.out_of_range.406] number overflow"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"score\":", "\"score\":\"high\",\"was\":")),
              HasSubstr("pred.json: $.scenes[0].detections[0].score: expected a number"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"id\":\"test-00001/a\"", "\"id\":\"test-00000/a\"")),
              HasSubstr("$.scenes[1].id: duplicate scene id 'test-00000/a' (also $.scenes[0])"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"class_probabilities\":[", "\"class_probabilities\":[0.5,")),
              HasSubstr("$.scenes[0].detections[0].class_probabilities: expected an array of 3 items"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"descriptor\":[", "\"descriptor\":[1e300,")),
              HasSubstr("$.scenes[0].detections[1].descriptor[0]: is outside the range of a float"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"descriptor\":[", "\"descriptor\":[null,")),
              HasSubstr("$.scenes[0].detections[1].descriptor[0]: expected a number"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"classes\":[\"chair\",\"bed\",", "\"classes\":[\"chair\",\"chair\",")),
              HasSubstr("$.classes[1]: duplicate class 'chair' (also $.classes[0])"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"size\":[", "\"size\":[-1,")),
              HasSubstr("$.scenes[0].detections[0].box.size"));
  EXPECT_THAT(DetectionsError(Replace(text, "\"detections\":[", "\"detections\":{},\"x\":[")),
              HasSubstr("$.scenes[0].detections: expected an array"));
}

TEST(DetectionIo, ProbabilitiesOutOfRangeAreRejected) {
  DetectionSet set = ExampleDetections(5);
  const std::string text = DetectionSetToJson(set, -1);
  const size_t at = text.find("\"class_probabilities\":[") + std::string("\"class_probabilities\":[").size();
  std::string bad = text;
  bad.replace(at, bad.find(',', at) - at, "1.5");
  EXPECT_THAT(DetectionsError(bad), HasSubstr("$.scenes[0].detections[0].class_probabilities[0]: must be in [0, 1]"));
}

TEST(DetectionIo, TruthErrorsNameTheFileAndThePath) {
  const std::string text = TruthSetToJson(ExampleTruth(6), -1);
  EXPECT_THAT(TruthError(Replace(text, "smnet.boxes", "smnet.detections")), HasSubstr("gt.json: $.schema"));
  EXPECT_THAT(TruthError(Replace(text, "\"label\":\"bed\"", "\"label\":\"lamp\"")),
              HasSubstr("gt.json: $.scenes[0].boxes[2].label: unknown class 'lamp'"));
  EXPECT_THAT(TruthError(Replace(text, "\"label\":\"bed\"", "\"label\":1")),
              HasSubstr("$.scenes[0].boxes[2].label: expected a string"));
  EXPECT_THAT(TruthError(Replace(text, "\"id\":\"test-00001/b\"", "\"id\":\"test-00000/b\"")),
              HasSubstr("$.scenes[1].id: duplicate scene id"));
  EXPECT_THAT(TruthError(Replace(text, "\"id\":\"test-00000/b\"", "\"id\":\"\"")),
              HasSubstr("$.scenes[0].id: must not be empty"));
  EXPECT_THAT(TruthError(Replace(text, "\"yaw\":", "\"yaw\":-1e999,\"was\":")), HasSubstr("gt.json: not valid JSON"));
  EXPECT_THAT(TruthError(Replace(text, "\"classes\":[\"chair\",\"bed\",\"shoe\"]", "\"classes\":[]")),
              HasSubstr("$.classes: must name at least one class"));
  EXPECT_THAT(TruthError(Replace(text, "\"boxes\":", "\"objects\":")), HasSubstr("$.scenes[0]: missing field 'boxes'"));
}

TEST(DetectionIo, WritersRejectWhatCouldNotBeReadBack) {
  DetectionSet detections = ExampleDetections(7);
  detections.scenes[1].detections[0].label = 3;
  EXPECT_THAT(ErrorOf([&] { DetectionSetToJson(detections); }),
              HasSubstr("DetectionSetToJson: $.scenes[1].detections[0].label: 3 is not an index into the 3 classes"));
  detections = ExampleDetections(7);
  detections.scenes[0].detections[0].score = std::nan("");
  EXPECT_THAT(ErrorOf([&] { DetectionSetToJson(detections); }), HasSubstr("$.scenes[0].detections[0].score"));
  detections = ExampleDetections(7);
  detections.scenes[0].detections[0].class_probabilities.pop_back();
  EXPECT_THAT(ErrorOf([&] { DetectionSetToJson(detections); }),
              HasSubstr("$.scenes[0].detections[0].class_probabilities: has 2 values for 3 classes"));
  detections = ExampleDetections(7);
  detections.scenes[2].id = detections.scenes[0].id;
  EXPECT_THAT(ErrorOf([&] { DetectionSetToJson(detections); }), HasSubstr("$.scenes[2].id: duplicate scene id"));
  TruthSet truth = ExampleTruth(7);
  truth.scenes[0].boxes[2].box.size.x() = 0.0;
  EXPECT_THAT(ErrorOf([&] { WriteTruthSet(::testing::TempDir() + "/never.json", truth); }),
              HasSubstr("TruthSetToJson: $.scenes[0].boxes[2].box: invalid box"));
  EXPECT_FALSE(std::filesystem::exists(::testing::TempDir() + "/never.json"));
}

// Ground truth: two scenes; predictions use the classes in another order and name a class subset.
TEST(DetectionIo, EvaluateFilesMatchesScenesAndClassesByName) {
  Box3 a, b;
  b.center = Eigen::Vector3d(3.0, 0.0, 0.0);
  TruthSet truth;
  truth.classes = {"chair", "bed", "shoe"};
  truth.scenes = {{"s0", {{a, 0}, {b, 2}}}, {"s1", {{a, 1}}}};
  DetectionSet predictions;
  predictions.classes = {"shoe", "chair"};
  Detection chair;
  chair.box = a;
  chair.label = 1;
  chair.score = 0.9;
  chair.class_probabilities = {0.0f, 1.0f};
  Detection shoe = chair;
  shoe.box = b;
  shoe.label = 0;
  shoe.class_probabilities = {0.5f, 0.25f};
  predictions.scenes = {{"s0", {chair, shoe}}};

  const DetectionEvalSummary summary = EvaluateFiles(predictions, truth, DetectionEvalOptions());
  EXPECT_EQ(summary.num_scenes, 2);
  EXPECT_EQ(summary.num_ground_truth, (std::vector<int64_t>{1, 1, 1}));
  EXPECT_EQ(summary.num_predictions, (std::vector<int64_t>{1, 0, 1}));
  const ThresholdSummary& t = summary.thresholds[1];
  EXPECT_DOUBLE_EQ(t.average_precision[0], 1.0);
  EXPECT_DOUBLE_EQ(t.average_precision[1], 0.0);  // scene s1 has no predictions: its bed is missed
  EXPECT_DOUBLE_EQ(t.average_precision[2], 1.0);
  // OMQ: the chair has quality 1, the shoe sqrt(0.5) (its remapped probability of "shoe"), the bed is missed.
  EXPECT_NEAR(summary.omq.omq, (1.0 + std::sqrt(0.5)) / 3.0, 1e-12);
  EXPECT_EQ(summary.omq.false_negatives, 1);

  DetectionSet unknown_scene = predictions;
  unknown_scene.scenes.push_back({"s9", {}});
  EXPECT_THAT(ErrorOf([&] { EvaluateFiles(unknown_scene, truth, DetectionEvalOptions()); }),
              HasSubstr("$.scenes[1].id: scene 's9' is not in the ground truth"));
  DetectionSet unknown_class = predictions;
  unknown_class.classes[0] = "sofa";
  EXPECT_THAT(ErrorOf([&] { EvaluateFiles(unknown_class, truth, DetectionEvalOptions()); }),
              HasSubstr("$.classes[0]: class 'sofa' is not a ground-truth class"));
  DetectionSet bad_box = predictions;
  bad_box.scenes[0].detections[1].box.size.y() = -1.0;
  EXPECT_THAT(ErrorOf([&] { EvaluateFiles(bad_box, truth, DetectionEvalOptions()); }), HasSubstr("scene 's0'"));
}

TEST(DetectionIo, EvaluateFilesEqualsTheEvaluatorOnTheSameScenes) {
  const TruthSet truth = ExampleTruth(8);
  DetectionSet predictions;
  predictions.classes = truth.classes;
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2), unit(0.0, 1.0);
  DetectionEvaluator evaluator(DetectionEvalOptions{3, {0.25, 0.5}});
  for (const TruthScene& scene : truth.scenes) {
    DetectionScene out{scene.id, {}};
    for (const GroundTruthBox& box : scene.boxes) {
      Detection d;
      d.box = box.box;
      d.box.center += Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
      d.label = box.label;
      d.score = unit(rng);
      out.detections.push_back(d);
    }
    evaluator.AddScene(out.detections, scene.boxes);
    predictions.scenes.push_back(out);
  }
  // Prediction scenes in another order change nothing: scenes are added in the ground truth's order.
  std::reverse(predictions.scenes.begin(), predictions.scenes.end());
  const DetectionEvalSummary direct = evaluator.Summarize();
  const DetectionEvalSummary files = EvaluateFiles(predictions, truth, DetectionEvalOptions());
  for (size_t t = 0; t < 2; ++t) {
    EXPECT_EQ(files.thresholds[t].mean_average_precision, direct.thresholds[t].mean_average_precision);
  }
  EXPECT_EQ(files.omq.omq, direct.omq.omq);
}

}  // namespace
}  // namespace smnet::detect
