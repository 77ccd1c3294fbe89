// The detector around VoteNet: caching allocator, proposal decoding against a slow reference, the model
// file, sliding-window detection and box descriptors, and training with checkpoints and resumption.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "common/box_iou.h"
#include "common/error.h"
#include "common/file_io.h"
#include "server/detect/cpu_allocator.h"
#include "server/detect/detector.h"
#include "server/detect/detector_model.h"
#include "server/detect/detector_trainer.h"
#include "server/detect/votenet_decode.h"
#include "tests/detect/tiny_votenet.h"

namespace smnet::detect {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

DetectorModel TinyModel(uint64_t seed) {
  torch::manual_seed(seed);
  DetectorModel model;
  model.net = VoteNet(TinyVoteNetOptions());
  model.net->eval();
  model.class_names = {"chair", "bag", "shoe"};
  return model;
}

// A labelled room: a floor of `floor_points` points over [0, 8] x [0, 6] m and `num_boxes` boxes of the
// three classes (sides and top sampled, each class its own colour), non-overlapping. Deterministic.
LabeledScene MakeBoxScene(int num_boxes, int floor_points, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  LabeledScene scene;
  scene.id = "synthetic-" + std::to_string(seed);
  for (int i = 0; i < floor_points; ++i) {
    scene.cloud.positions.emplace_back(8.0 * u(rng), 6.0 * u(rng), 0.003 * (u(rng) - 0.5));
    scene.cloud.colors.push_back({120, 110, 100});
  }
  const std::array<Eigen::Vector3d, 3> sizes = {Eigen::Vector3d(0.6, 0.4, 0.8), Eigen::Vector3d(0.5, 0.5, 0.5),
                                                Eigen::Vector3d(1.0, 0.6, 0.4)};
  const std::array<Rgb, 3> colors = {Rgb{200, 40, 40}, Rgb{40, 200, 40}, Rgb{40, 40, 200}};
  while (static_cast<int>(scene.boxes.size()) < num_boxes) {
    const int label = static_cast<int>(scene.boxes.size()) % 3;
    Box3 box;
    box.size = sizes[static_cast<size_t>(label)];
    box.center = Eigen::Vector3d(1.0 + 6.0 * u(rng), 1.0 + 4.0 * u(rng), 0.5 * box.size.z());
    box.yaw = 2.0 * M_PI * u(rng) - M_PI;
    bool clear = true;
    for (const LabeledBox& other : scene.boxes) clear &= (other.box.center - box.center).head<2>().norm() > 1.4;
    if (!clear) continue;
    scene.boxes.push_back({box, label});
    const double c = std::cos(box.yaw), s = std::sin(box.yaw);
    for (int i = 0; i < 1500; ++i) {
      // A point on the top or one of the four sides, in the box frame, then rotated into the room.
      Eigen::Vector3d q(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      const int face = static_cast<int>(u(rng) * 5.0);
      if (face == 4) {
        q.z() = 0.5;
      } else if (face < 2) {
        q.x() = face == 0 ? -0.5 : 0.5;
      } else {
        q.y() = face == 2 ? -0.5 : 0.5;
      }
      q = q.cwiseProduct(box.size);
      scene.cloud.positions.emplace_back(box.center.x() + c * q.x() - s * q.y(), box.center.y() + s * q.x() + c * q.y(),
                                         box.center.z() + q.z());
      scene.cloud.colors.push_back(colors[static_cast<size_t>(label)]);
    }
  }
  return scene;
}

DetectorOptions TinyDetectorOptions() {
  DetectorOptions options;
  options.window_points = 1024;
  options.min_window_points = 100;
  options.batch_size = 3;
  options.score_threshold = 0.0;
  return options;
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("smnet_detector_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(CachingCpuAllocator, ReusesFreedLargeBlocksAndKeepsValues) {
  InstallCachingCpuAllocator();
  InstallCachingCpuAllocator();  // idempotent
  const CachingCpuAllocatorStats before = GetCachingCpuAllocatorStats();
  for (int round = 0; round < 4; ++round) {
    torch::Tensor a = torch::full({1 << 19}, static_cast<float>(round));  // 2 MiB
    torch::Tensor b = a * 2.0f;
    EXPECT_EQ(b[12345].item<float>(), 2.0f * round);
  }
  const CachingCpuAllocatorStats after = GetCachingCpuAllocatorStats();
  EXPECT_GE(after.allocations - before.allocations, 8);
  EXPECT_GE(after.cache_hits - before.cache_hits, 6);
  EXPECT_GT(after.bytes_cached, 0);
  torch::Tensor empty = torch::empty({0});
  EXPECT_EQ(empty.numel(), 0);
}

TEST(DecodeProposals, MatchesASlowDecodeOfTheRawOutputs) {
  DetectorModel model = TinyModel(1);
  torch::Tensor input = torch::rand({2, 1024, 7});
  input.slice(2, 0, 2).mul_(4.0).sub_(2.0);
  torch::NoGradGuard no_grad;
  const VoteNetOutput out = model.net->forward(input);
  const torch::Tensor mean_sizes = model.net->mean_sizes();
  const int64_t b = 1;
  const std::vector<Detection> detections = DecodeProposals(out, mean_sizes, b, DescriptorSource::kSeeds);
  ASSERT_EQ(detections.size(), 32u);
  for (int64_t p : {0, 7, 31}) {
    const Detection& d = detections[static_cast<size_t>(p)];
    const auto objectness = out.objectness_logits[b][p];
    const double expected_score = 1.0 / (1.0 + std::exp(objectness[0].item<double>() - objectness[1].item<double>()));
    EXPECT_NEAR(d.score, expected_score, 1e-6);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(d.box.center[c], out.center[b][p][c].item<double>(), 1e-6);
    const int64_t bin = out.heading_scores[b][p].argmax().item<int64_t>();
    EXPECT_NEAR(d.box.yaw, HeadingBinToAngle(static_cast<int>(bin), out.heading_residuals[b][p][bin].item<double>(), 12), 1e-6);
    const int64_t cluster = out.size_scores[b][p].argmax().item<int64_t>();
    for (int c = 0; c < 3; ++c) {
      const double size = mean_sizes[cluster][c].item<double>() + out.size_residuals[b][p][cluster][c].item<double>();
      EXPECT_NEAR(d.box.size[c], std::max(size, 0.01), 1e-5);
    }
    EXPECT_EQ(d.label, out.semantic_scores[b][p].argmax().item<int64_t>());
    // The descriptor: mean over the distinct seeds grouped into the proposal.
    std::set<int64_t> seeds;
    for (int64_t k = 0; k < out.proposal_seed_indices.size(2); ++k) seeds.insert(out.proposal_seed_indices[b][p][k].item<int64_t>());
    ASSERT_EQ(d.descriptor.size(), 64u);
    for (int f : {0, 33, 63}) {
      double sum = 0.0;
      for (int64_t s : seeds) sum += out.seed_features[b][f][s].item<double>();
      EXPECT_NEAR(d.descriptor[static_cast<size_t>(f)], sum / static_cast<double>(seeds.size()), 1e-5);
    }
  }
  EXPECT_EQ(DecodeProposals(out, mean_sizes, 0, DescriptorSource::kProposal)[0].descriptor.size(), 32u);
  EXPECT_TRUE(DecodeProposals(out, mean_sizes, 0, DescriptorSource::kNone)[0].descriptor.empty());
}

TEST(DetectorModelFile, RoundTripsWeightsOptionsAndClassNames) {
  const fs::path dir = TempDir("model");
  DetectorModel model = TinyModel(2);
  model.net->train();
  for (int i = 0; i < 2; ++i) model.net->forward(torch::rand({2, 512, 7}));  // moves the batch-norm statistics
  model.net->eval();
  SaveDetectorModel(model, (dir / "m.pt").string());
  DetectorModel loaded = LoadDetectorModel((dir / "m.pt").string(), torch::kCPU);
  EXPECT_EQ(loaded.class_names, model.class_names);
  EXPECT_EQ(VoteNetOptionsToYaml(loaded.net->options()), VoteNetOptionsToYaml(model.net->options()));
  const torch::Tensor input = torch::rand({1, 512, 7});
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(loaded.net->forward(input).center, model.net->forward(input).center));
  fs::remove_all(dir);
}

std::string LoadError(const std::string& path) {
  try {
    LoadDetectorModel(path, torch::kCPU);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(DetectorModelFile, BadFilesAreInputErrorsNamingTheFile) {
  const fs::path dir = TempDir("bad_model");
  const std::string missing = (dir / "missing.pt").string();
  EXPECT_THAT(LoadError(missing), HasSubstr("missing.pt"));
  const std::string garbage = (dir / "garbage.pt").string();
  WriteFileAtomically(garbage, std::string("this is not a model"));
  EXPECT_THAT(LoadError(garbage), HasSubstr("garbage.pt"));
  // A LibTorch archive of something else.
  const std::string other = (dir / "other.pt").string();
  torch::save(torch::ones({3}), other);
  EXPECT_THAT(LoadError(other), HasSubstr("not a detector model"));
  // A truncated model file.
  SaveDetectorModel(TinyModel(3), (dir / "good.pt").string());
  const std::string bytes = ReadFileToString((dir / "good.pt").string());
  const std::string truncated = (dir / "truncated.pt").string();
  WriteFileAtomically(truncated, bytes.substr(0, bytes.size() / 2));
  EXPECT_THAT(LoadError(truncated), HasSubstr("truncated.pt"));
  EXPECT_THROW(Detector((dir / "garbage.pt").string(), TinyDetectorOptions()), InputError);
  fs::remove_all(dir);
}

TEST(Detector, SlidingWindowsGiveSortedSuppressedRepeatableDetections) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  const Detector detector(TinyModel(4), TinyDetectorOptions());
  DetectionSummary summary;
  const std::vector<Detection> detections = detector.Detect(scene.cloud, &summary);
  // 8 x 6 m with 4 x 4 m windows at stride 2: 3 x 2 window columns, one 3 m layer (the scene is 0.8 m tall).
  EXPECT_EQ(summary.windows_planned, 6);
  EXPECT_EQ(summary.windows_run, 6);
  EXPECT_EQ(summary.proposals, 6 * 32);
  EXPECT_NEAR(summary.scan.frame.floor_z, 0.0, 0.01);
  EXPECT_GT(summary.prepare_seconds, 0.0);
  EXPECT_LT(summary.prepare_seconds, summary.seconds);
  ASSERT_FALSE(detections.empty());
  EXPECT_EQ(summary.detections, static_cast<int>(detections.size()));
  EXPECT_LE(summary.detections + summary.dropped_floating, summary.above_threshold);
  for (size_t i = 0; i < detections.size(); ++i) {
    EXPECT_TRUE(detections[i].box.IsValid());
    EXPECT_EQ(detections[i].descriptor.size(), 64u);
    EXPECT_EQ(detections[i].class_probabilities.size(), 3u);
    if (i > 0) {
      EXPECT_GE(detections[i - 1].score, detections[i].score);
    }
    for (size_t j = 0; j < i; ++j) EXPECT_LE(BoxIoU3D(detections[i].box, detections[j].box), 0.05 + 1e-9);
  }
  const std::vector<Detection> again = detector.Detect(scene.cloud);
  ASSERT_EQ(again.size(), detections.size());
  for (size_t i = 0; i < again.size(); ++i) EXPECT_EQ(again[i].score, detections[i].score);
  EXPECT_EQ(detector.descriptor_dim(), 64);
}

TEST(Detector, LeanEngineOnOneThreadGivesTheTorchEnginesDetections) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  DetectorOptions options = TinyDetectorOptions();
  options.engine = "torch";
  const std::vector<Detection> want = Detector(TinyModel(4), options).Detect(scene.cloud);
  options.engine = "lean";
  options.threads = 1;
  const std::vector<Detection> got = Detector(TinyModel(4), options).Detect(scene.cloud);
  ASSERT_FALSE(want.empty());
  ASSERT_EQ(got.size(), want.size());
  // An untrained model's scores nearly tie, so detections are paired by place, not by rank.
  for (const Detection& w : want) {
    const Detection* match = nullptr;
    for (const Detection& g : got) {
      if (g.label == w.label && (g.box.center - w.box.center).norm() < 1e-3) match = &g;
    }
    ASSERT_NE(match, nullptr) << "no lean detection at " << w.box.center.transpose();
    EXPECT_NEAR(match->score, w.score, 1e-4);
  }
  // The engine is named when it is unknown or cannot run where the options say.
  options.engine = "fast";
  EXPECT_THROW(options.Check(), OptionsError);
  options.engine = "lean";
  options.device = "cuda";
  try {
    options.Check();
    FAIL() << "lean on cuda accepted";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("engine"));
  }
}

TEST(Detector, ThresholdEmptyCloudAndBadPoints) {
  const LabeledScene scene = MakeBoxScene(2, 5000, 8);
  DetectorOptions options = TinyDetectorOptions();
  options.score_threshold = 1.0;
  const Detector strict(TinyModel(5), options);
  DetectionSummary summary;
  for (const Detection& d : strict.Detect(scene.cloud, &summary)) EXPECT_GE(d.score, 1.0);
  EXPECT_TRUE(strict.Detect(PointCloud()).empty());
  PointCloud bad = scene.cloud;
  bad.positions[17].y() = std::numeric_limits<float>::quiet_NaN();
  try {
    strict.Detect(bad);
    FAIL() << "a NaN point was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("point 17"));
  }
  options.window_stride.x() = 5.0;  // larger than the window
  EXPECT_THROW(Detector(TinyModel(5), options), OptionsError);
}

TEST(Detector, FloorClassesRestOnTheFloorAndUnknownOnesAreNamed) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  const DetectorModel model = TinyModel(4);
  DetectorOptions options = TinyDetectorOptions();
  DetectionSummary all;
  const size_t unfiltered = Detector(model, options).Detect(scene.cloud, &all).size();
  options.floor_classes = model.class_names;
  DetectionSummary summary;
  const std::vector<Detection> resting = Detector(model, options).Detect(scene.cloud, &summary);
  // The untrained model's boxes float at random heights: some are dropped, and every one kept stands on the floor.
  EXPECT_GT(summary.dropped_floating, 0);
  EXPECT_EQ(resting.size() + static_cast<size_t>(summary.dropped_floating), unfiltered);
  for (const Detection& d : resting) EXPECT_LE(std::abs(d.box.ZMin() - summary.scan.frame.floor_z), options.max_rest_gap + 1e-9);
  options.floor_classes = {"sofa"};
  try {
    Detector detector(model, options);
    FAIL() << "an unknown floor class was accepted";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'sofa'"));
  }
}

TEST(Detector, ProposalMarginKeepsOnlyProposalsCentredInsideTheirWindow) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  DetectorOptions options = TinyDetectorOptions();
  DetectionSummary whole, inner;
  Detector(TinyModel(4), options).Detect(scene.cloud, &whole);
  options.proposal_margin = 1.0;  // the largest for 4 m windows at stride 2: the kept 2 x 2 m cells tile the plane
  Detector(TinyModel(4), options).Detect(scene.cloud, &inner);
  EXPECT_EQ(inner.proposals, whole.proposals);
  EXPECT_LT(inner.above_threshold, whole.above_threshold);
  EXPECT_GT(inner.above_threshold, 0);
  options.proposal_margin = 1.01;
  try {
    Detector(TinyModel(4), options);
    FAIL() << "a margin that leaves gaps between the windows was accepted";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("proposal_margin"));
  }
}

TEST(Detector, BoxFusionMovesBoxesAndKeepsScoresLabelsAndDescriptors) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  DetectorOptions options = TinyDetectorOptions();
  const std::vector<Detection> plain = Detector(TinyModel(4), options).Detect(scene.cloud);
  options.fusion_iou = 1.0;  // only exact copies join a group, so no box moves
  const std::vector<Detection> copies = Detector(TinyModel(4), options).Detect(scene.cloud);
  options.fusion_iou = 0.1;
  const std::vector<Detection> fused = Detector(TinyModel(4), options).Detect(scene.cloud);
  ASSERT_FALSE(plain.empty());
  ASSERT_EQ(fused.size(), plain.size());
  ASSERT_EQ(copies.size(), plain.size());
  int moved = 0;
  for (size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(fused[i].score, plain[i].score);
    EXPECT_EQ(fused[i].label, plain[i].label);
    EXPECT_EQ(fused[i].descriptor, plain[i].descriptor);
    EXPECT_TRUE(fused[i].box.IsValid());
    EXPECT_NEAR((copies[i].box.center - plain[i].box.center).norm(), 0.0, 1e-9);
    EXPECT_NEAR((copies[i].box.size - plain[i].box.size).norm(), 0.0, 1e-9);
    if ((fused[i].box.center - plain[i].box.center).norm() > 1e-6) ++moved;
  }
  EXPECT_GT(moved, 0);
  options.fusion_iou = 1.5;
  EXPECT_THROW(Detector(TinyModel(4), options), OptionsError);
}

// The scores of the tiny model's detections of `scene` under `options`, ascending.
std::vector<double> SortedScores(const LabeledScene& scene, const DetectorOptions& options) {
  std::vector<double> scores;
  for (const Detection& d : Detector(TinyModel(4), options).Detect(scene.cloud)) scores.push_back(d.score);
  std::sort(scores.begin(), scores.end());
  return scores;
}

// Proposals between fusion_min_score and score_threshold move the fused boxes and nothing else: the
// detections are those above the threshold, in order, with their scores, labels and descriptors.
TEST(Detector, FusionMinScoreLetsWeakerProposalsMoveBoxesButNotBecomeDetections) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  DetectorOptions options = TinyDetectorOptions();
  const std::vector<double> scores = SortedScores(scene, options);
  ASSERT_GE(scores.size(), 4u);
  options.score_threshold = scores[scores.size() / 2];
  options.fusion_iou = 0.1;
  const std::vector<Detection> strong_only = Detector(TinyModel(4), options).Detect(scene.cloud);
  options.fusion_min_score = 0.0;
  DetectionSummary summary;
  const std::vector<Detection> with_weak = Detector(TinyModel(4), options).Detect(scene.cloud, &summary);
  ASSERT_FALSE(strong_only.empty());
  ASSERT_EQ(with_weak.size(), strong_only.size());
  int moved = 0;
  for (size_t i = 0; i < with_weak.size(); ++i) {
    EXPECT_GE(with_weak[i].score, options.score_threshold);
    EXPECT_EQ(with_weak[i].score, strong_only[i].score);
    EXPECT_EQ(with_weak[i].label, strong_only[i].label);
    EXPECT_EQ(with_weak[i].descriptor, strong_only[i].descriptor);
    if ((with_weak[i].box.center - strong_only[i].box.center).norm() > 1e-6) ++moved;
  }
  EXPECT_GT(moved, 0);
  EXPECT_LT(summary.above_threshold, summary.proposals);
  // Without fusion the weaker proposals change nothing at all.
  options.fusion_iou = 0.0;
  const std::vector<Detection> unfused_weak = Detector(TinyModel(4), options).Detect(scene.cloud);
  options.fusion_min_score = 1.0;
  const std::vector<Detection> unfused = Detector(TinyModel(4), options).Detect(scene.cloud);
  ASSERT_EQ(unfused_weak.size(), unfused.size());
  for (size_t i = 0; i < unfused.size(); ++i) {
    EXPECT_EQ(unfused_weak[i].score, unfused[i].score);
    EXPECT_NEAR((unfused_weak[i].box.center - unfused[i].box.center).norm(), 0.0, 1e-12);
  }
  options.fusion_min_score = -0.1;
  EXPECT_THROW(Detector(TinyModel(4), options), OptionsError);
}

// Candidates are the detections a threshold of candidate_min_score gives, those below score_threshold
// marked: the others are the detections of score_threshold alone, unchanged.
TEST(Detector, CandidatesAreTheDetectionsOfTheLowerThresholdMarked) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  DetectorOptions options = TinyDetectorOptions();
  const std::vector<double> scores = SortedScores(scene, options);
  ASSERT_GE(scores.size(), 4u);
  const double threshold = scores[scores.size() / 2], lower = scores.front();
  options.fusion_iou = 0.1;
  options.fusion_min_score = lower;
  options.score_threshold = lower;
  const std::vector<Detection> all = Detector(TinyModel(4), options).Detect(scene.cloud);
  options.score_threshold = threshold;
  const std::vector<Detection> strong = Detector(TinyModel(4), options).Detect(scene.cloud);
  options.candidate_min_score = lower;
  DetectionSummary summary;
  const std::vector<Detection> marked = Detector(TinyModel(4), options).Detect(scene.cloud, &summary);
  ASSERT_EQ(marked.size(), all.size());
  ASSERT_LT(strong.size(), all.size());
  std::vector<const Detection*> objects;
  for (size_t i = 0; i < marked.size(); ++i) {
    EXPECT_EQ(marked[i].candidate, all[i].score < threshold);
    EXPECT_EQ(marked[i].score, all[i].score);
    EXPECT_NEAR((marked[i].box.center - all[i].box.center).norm(), 0.0, 1e-12);
    if (!marked[i].candidate) objects.push_back(&marked[i]);
  }
  ASSERT_EQ(objects.size(), strong.size());
  for (size_t i = 0; i < strong.size(); ++i) {
    EXPECT_FALSE(strong[i].candidate);
    EXPECT_EQ(objects[i]->score, strong[i].score);
    EXPECT_NEAR((objects[i]->box.center - strong[i].box.center).norm(), 0.0, 1e-12);
  }
  EXPECT_EQ(summary.detections, static_cast<int>(strong.size()));
  EXPECT_EQ(summary.candidates, static_cast<int>(all.size() - strong.size()));
  // Candidates come from the proposals the fusion keeps.
  options.fusion_min_score = 1.0;
  try {
    Detector(TinyModel(4), options);
    ADD_FAILURE() << "expected an OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("DetectorOptions.candidate_min_score"));
  }
}

TEST(Detector, NumProposalsOverridesTheModelsVoteClusters) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  DetectorOptions options = TinyDetectorOptions();
  options.num_proposals = 16;
  DetectionSummary summary;
  Detector(TinyModel(4), options).Detect(scene.cloud, &summary);
  EXPECT_EQ(summary.proposals, 6 * 16);
  options.num_proposals = 100000;
  EXPECT_THROW(Detector(TinyModel(4), options), OptionsError);
}

// The scene's points inside [0, 4] x [0, 4] m plus two floor corners, so that one 4 x 4 m window centred at
// (2, 2) covers it exactly; with `mirrored` every x becomes 4 - x (the same window, mirrored about its centre).
PointCloud OneWindowCloud(const PointCloud& scene, bool mirrored) {
  PointCloud cloud;
  for (size_t i = 0; i < scene.size(); ++i) {
    const Eigen::Vector3f& p = scene.positions[i];
    if (p.x() < 0.0f || p.x() > 4.0f || p.y() > 4.0f) continue;
    cloud.positions.emplace_back(mirrored ? 4.0f - p.x() : p.x(), p.y(), p.z());
    cloud.colors.push_back(scene.colors[i]);
  }
  for (const Eigen::Vector3f& corner : {Eigen::Vector3f(0.0f, 0.0f, 0.0f), Eigen::Vector3f(4.0f, 4.0f, 0.0f)}) {
    cloud.positions.push_back(corner);
    cloud.colors.push_back({120, 110, 100});
  }
  return cloud;
}

TEST(Detector, MirroredViewsAddTheDetectionsOfTheMirroredWindowMappedBack) {
  const LabeledScene scene = MakeBoxScene(4, 20000, 7);
  DetectorOptions options = TinyDetectorOptions();
  options.nms.iou_threshold = 1.0;  // keep every proposal, to compare the two sets one to one
  // Mirrored, the cloud must stay the same points in the same order: no voxels (their grid is not
  // symmetric about x = 2), one preparation cell (two would swap), no dropped corners, no resting rule.
  options.scan.voxel_size = 0.0;
  options.scan.cell_size = 8.0;
  options.scan.min_neighbours = 0;
  options.max_rest_gap = 10.0;
  const DetectorModel model = TinyModel(4);
  std::vector<Detection> expected = Detector(model, options).Detect(OneWindowCloud(scene.cloud, false));
  for (Detection d : Detector(model, options).Detect(OneWindowCloud(scene.cloud, true))) {
    d.box.center.x() = 4.0 - d.box.center.x();
    d.box.yaw = WrapAngle(M_PI - d.box.yaw);
    expected.push_back(d);
  }
  options.mirror_views = 2;
  DetectionSummary summary;
  const std::vector<Detection> both = Detector(model, options).Detect(OneWindowCloud(scene.cloud, false), &summary);
  EXPECT_EQ(summary.windows_run, 1);
  EXPECT_EQ(summary.proposals, 2 * 32);
  ASSERT_EQ(both.size(), expected.size());
  // Each expected detection is one of the two views' (scores can tie, so match rather than sort).
  std::vector<bool> used(both.size(), false);
  for (size_t i = 0; i < expected.size(); ++i) {
    const Detection& e = expected[i];
    bool found = false;
    for (size_t j = 0; j < both.size() && !found; ++j) {
      const Detection& d = both[j];
      found = !used[j] && d.label == e.label && std::abs(d.score - e.score) < 1e-4 &&
              (d.box.center - e.box.center).norm() < 1e-3 && (d.box.size - e.box.size).norm() < 1e-3 &&
              std::abs(WrapAngle(d.box.yaw - e.box.yaw)) < 1e-3;
      if (found) used[j] = true;
    }
    EXPECT_TRUE(found) << "detection " << i << " of the two views is missing";
  }
  options.mirror_views = 3;
  try {
    Detector(model, options);
    FAIL() << "three views were accepted";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("mirror_views"));
  }
}

// The box scene with a perfectly flat floor (z = 0 exactly) and no box point within 30 cm of it, so that
// any part of it holding floor points finds the whole scene's floor plane to the last bit (no plane
// within the tilt limit through a box point holds enough floor points to compete, and the floor's
// inliers are all at z = 0), split into `parts` strips along x (a walk).
std::vector<std::shared_ptr<const PointCloud>> WalkedParts(const PointCloud& scene, int parts) {
  std::vector<std::pair<float, size_t>> by_x;
  for (size_t i = 0; i < scene.size(); ++i) by_x.emplace_back(scene.positions[i].x(), i);
  std::sort(by_x.begin(), by_x.end());
  std::vector<std::shared_ptr<const PointCloud>> out;
  for (int k = 0; k < parts; ++k) {
    auto part = std::make_shared<PointCloud>();
    for (size_t n = by_x.size() * k / parts; n < by_x.size() * (k + 1) / parts; ++n) {
      Eigen::Vector3f p = scene.positions[by_x[n].second];
      if (std::abs(p.z()) < 0.002f) p.z() = 0.0f;
      if (p.z() > 0.0f && p.z() < 0.3f) continue;
      part->Add(p, scene.colors[by_x[n].second]);
    }
    out.push_back(part);
  }
  return out;
}

PointCloud Concatenate(const std::vector<std::shared_ptr<const PointCloud>>& parts) {
  PointCloud cloud;
  for (const auto& part : parts) cloud.Append(*part);
  return cloud;
}

void ExpectSameDetections(const std::vector<Detection>& got, const std::vector<Detection>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].label, want[i].label) << i;
    EXPECT_EQ(got[i].score, want[i].score) << i;
    EXPECT_EQ(got[i].box.center, want[i].box.center) << i;
    EXPECT_EQ(got[i].box.size, want[i].box.size) << i;
    EXPECT_EQ(got[i].box.yaw, want[i].box.yaw) << i;
    EXPECT_EQ(got[i].descriptor, want[i].descriptor) << i;
  }
}

// Streaming with the lean engine, whose windows are computed each on its own: a window's outputs do not
// depend on which others share its batch, so the stream's detections are Detect's to the last bit.
DetectorOptions StreamedOptions() {
  DetectorOptions options = TinyDetectorOptions();
  options.engine = "lean";
  options.stream.frame_points = 15000;
  options.stream.settle_points = 3000;
  return options;
}

TEST(DetectionStream, WindowsRunWhileTheCloudArrivesAndFinishGivesDetectsDetections) {
  const LabeledScene scene = MakeBoxScene(6, 40000, 11);
  const std::vector<std::shared_ptr<const PointCloud>> parts = WalkedParts(scene.cloud, 12);
  const Detector detector(TinyModel(4), StreamedOptions());
  DetectionSummary whole_summary;
  const std::vector<Detection> want = detector.Detect(Concatenate(parts), &whole_summary);
  ASSERT_FALSE(want.empty());
  DetectionStream stream(detector);
  int early = 0;
  for (uint32_t k = 0; k < parts.size(); ++k) {
    stream.Add(k, parts[k]);
    early += stream.RunReady(100);
  }
  EXPECT_GT(stream.windows_run_early(), 0);
  EXPECT_GE(early, stream.windows_run_early());  // and the windows too empty to run
  DetectionSummary summary;
  const std::vector<Detection> got = stream.Finish(&summary);
  // Walked along x, the windows behind the walker were run early on their final points and reused.
  EXPECT_GT(summary.windows_reused, 0);
  EXPECT_LT(summary.windows_reused, summary.windows_run);
  EXPECT_EQ(summary.windows_run, whole_summary.windows_run);
  EXPECT_EQ(summary.proposals, whole_summary.proposals);
  ExpectSameDetections(got, want);
}

TEST(DetectionStream, PartsInAnyOrderGiveTheSameDetections) {
  const LabeledScene scene = MakeBoxScene(6, 40000, 11);
  const std::vector<std::shared_ptr<const PointCloud>> parts = WalkedParts(scene.cloud, 12);
  const Detector detector(TinyModel(4), StreamedOptions());
  const std::vector<Detection> want = detector.Detect(Concatenate(parts));
  std::vector<uint32_t> order(parts.size());
  for (uint32_t k = 0; k < order.size(); ++k) order[k] = k;
  std::shuffle(order.begin(), order.end(), std::mt19937(5));
  DetectionStream stream(detector);
  for (uint32_t k : order) {
    stream.Add(k, parts[k]);
    stream.RunReady(2);
  }
  // A part sent again with the same points changes nothing.
  stream.Add(order.front(), parts[order.front()]);
  EXPECT_EQ(stream.points(), static_cast<int64_t>(Concatenate(parts).size()));
  DetectionSummary summary;
  const std::vector<Detection> got = stream.Finish(&summary);
  EXPECT_EQ(summary.scan.frame.floor_z, 0.0);
  ExpectSameDetections(got, want);
}

TEST(DetectionStream, AFloorThatMovesRunsEveryWindowAgainInTheWholeCloudsFrame) {
  const LabeledScene scene = MakeBoxScene(6, 40000, 11);
  std::vector<std::shared_ptr<const PointCloud>> parts = WalkedParts(scene.cloud, 12);
  // The last part is a larger floor 10 cm lower (the first parts' floor was a platform): the floor the
  // stream estimated early is 10 cm off.
  auto lower = std::make_shared<PointCloud>();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = 0; i < 60000; ++i) lower->Add(Eigen::Vector3f(8.0f * u(rng), 6.0f * u(rng), -0.1f), Rgb(90, 90, 90));
  parts.push_back(lower);
  const Detector detector(TinyModel(4), StreamedOptions());
  DetectionSummary whole_summary;
  const std::vector<Detection> want = detector.Detect(Concatenate(parts), &whole_summary);
  EXPECT_LT(whole_summary.scan.frame.floor_z, -0.05);
  DetectionStream stream(detector);
  for (uint32_t k = 0; k < parts.size(); ++k) {
    stream.Add(k, parts[k]);
    stream.RunReady(100);
  }
  EXPECT_GT(stream.windows_run_early(), 0);
  DetectionSummary summary;
  const std::vector<Detection> got = stream.Finish(&summary);
  EXPECT_EQ(summary.windows_reused, 0);
  EXPECT_EQ(summary.scan.frame.floor_z, whole_summary.scan.frame.floor_z);
  ExpectSameDetections(got, want);
}

// The frame procedure measures the spacing of the first kSpacingPoints points once and reuses it at its
// later steps; a part replaced among those points is measured again, so the stream's frame stays Detect's.
TEST(DetectionStream, APartReplacedAmongTheMeasuredPointsIsMeasuredAgain) {
  const LabeledScene scene = MakeBoxScene(6, 700000, 11);
  std::vector<std::shared_ptr<const PointCloud>> parts = WalkedParts(scene.cloud, 8);
  DetectorOptions options = StreamedOptions();
  options.stream.frame_points = 300000;  // steps at 300k and 600k points, then the whole cloud
  const Detector detector(TinyModel(4), options);
  DetectionSummary before;
  detector.Detect(Concatenate(parts), &before);
  auto sparse = std::make_shared<PointCloud>();
  for (size_t i = 0; i < parts[0]->size(); i += 9) sparse->Add(parts[0]->positions[i], parts[0]->colors[i]);
  DetectionStream stream(detector);
  for (uint32_t k = 0; k < parts.size(); ++k) {
    stream.Add(k, parts[k]);
    stream.RunReady(4);
  }
  stream.Add(0, sparse);
  parts[0] = sparse;
  DetectionSummary whole_summary;
  const std::vector<Detection> want = detector.Detect(Concatenate(parts), &whole_summary);
  ASSERT_NE(whole_summary.scan.frame.spacing, before.scan.frame.spacing);
  DetectionSummary summary;
  const std::vector<Detection> got = stream.Finish(&summary);
  EXPECT_EQ(summary.scan.frame.spacing, whole_summary.scan.frame.spacing);
  EXPECT_TRUE(summary.scan.frame == whole_summary.scan.frame);
  ExpectSameDetections(got, want);
}

TEST(DetectionStream, RejectsBadPartsAndOptions) {
  const Detector detector(TinyModel(4), StreamedOptions());
  DetectionStream stream(detector);
  auto bad = std::make_shared<PointCloud>();
  bad->Add(Eigen::Vector3f(0.0f, std::nanf(""), 0.0f), Rgb(1, 2, 3));
  EXPECT_THROW(stream.Add(0, bad), InputError);
  EXPECT_EQ(stream.points(), 0);
  EXPECT_TRUE(stream.Finish().empty());
  DetectorOptions options = StreamedOptions();
  options.stream.floor_tolerance = -1.0;
  try {
    options.Check();
    FAIL() << "a negative floor tolerance was accepted";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("floor_tolerance"));
  }
}

TEST(Detector, DescribesGivenBoxesFromTheSeedsInside) {
  const LabeledScene scene = MakeBoxScene(3, 20000, 9);
  const Detector detector(TinyModel(6), TinyDetectorOptions());
  std::vector<Box3> boxes;
  for (const LabeledBox& box : scene.boxes) boxes.push_back(box.box);
  Box3 nowhere;
  nowhere.center = Eigen::Vector3d(7.9, 5.9, 2.0);  // above the room: no seed inside, the nearest 8 stand in
  nowhere.size = Eigen::Vector3d(0.05, 0.05, 0.05);
  boxes.push_back(nowhere);
  const std::vector<std::vector<float>> descriptors = detector.DescribeBoxes(scene.cloud, boxes);
  ASSERT_EQ(descriptors.size(), boxes.size());
  for (const std::vector<float>& d : descriptors) {
    ASSERT_EQ(d.size(), 64u);
    double norm = 0.0;
    for (float v : d) norm += std::abs(v);
    EXPECT_GT(norm, 0.0);
  }
  EXPECT_NE(descriptors[0], descriptors[1]);
  EXPECT_EQ(detector.DescribeBoxes(scene.cloud, boxes), descriptors);
  Box3 invalid;
  invalid.size.x() = -1.0;
  EXPECT_THROW(detector.DescribeBoxes(scene.cloud, {invalid}), InputError);
}

DetectorTrainerOptions TinyTrainerOptions() {
  DetectorTrainerOptions options;
  options.model = TinyVoteNetOptions();
  options.crop.num_points = 1024;
  options.epochs = 2;
  options.batch_size = 2;
  options.warmup_steps = 2;
  options.log_every_steps = 2;
  options.val_scenes = 1;
  options.val_detector = TinyDetectorOptions();
  options.threads = 1;
  return options;
}

std::vector<torch::Tensor> Weights(const std::string& path) {
  std::vector<torch::Tensor> weights;
  for (const torch::Tensor& t : LoadDetectorModel(path, torch::kCPU).net->parameters()) weights.push_back(t.clone());
  return weights;
}

TEST(DetectorTrainer, ResumedRunEqualsUninterruptedRun) {
  const std::vector<LabeledScene> train = {MakeBoxScene(4, 8000, 11), MakeBoxScene(4, 8000, 12)};
  const std::vector<LabeledScene> val = {MakeBoxScene(3, 8000, 13)};
  const std::vector<std::string> classes = {"chair", "bag", "shoe"};
  const fs::path straight = TempDir("straight"), resumed = TempDir("resumed");
  const DetectorTrainingSummary full = TrainDetector(train, val, classes, TinyTrainerOptions(), straight.string());
  EXPECT_TRUE(full.finished);
  EXPECT_EQ(full.steps, 8);  // 8 crops of batch 2 per epoch, 2 epochs
  EXPECT_TRUE(std::isfinite(full.val_map25));

  DetectorTrainerOptions interrupted = TinyTrainerOptions();
  interrupted.stop_after_steps = 3;
  const DetectorTrainingSummary first = TrainDetector(train, val, classes, interrupted, resumed.string());
  EXPECT_FALSE(first.finished);
  EXPECT_EQ(first.steps, 3);
  EXPECT_FALSE(fs::exists(resumed / "model.pt"));
  const DetectorTrainingSummary second = TrainDetector(train, val, classes, TinyTrainerOptions(), resumed.string());
  EXPECT_EQ(second.resumed_at_step, 3);
  EXPECT_TRUE(second.finished);

  const std::vector<torch::Tensor> a = Weights((straight / "model.pt").string());
  const std::vector<torch::Tensor> b = Weights((resumed / "model.pt").string());
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(torch::allclose(a[i], b[i], 1e-5, 1e-6)) << "parameter " << i;
  // The resumed log holds each step once: the same train rows as the uninterrupted one.
  auto steps = [](const fs::path& csv) {
    std::ifstream in(csv);
    std::string line;
    std::vector<std::string> rows;
    while (std::getline(in, line)) rows.push_back(line.substr(0, line.find(',', line.find(',', line.find(',') + 1) + 1)));
    return rows;
  };
  EXPECT_EQ(steps(resumed / "log.csv"), steps(straight / "log.csv"));
  EXPECT_EQ(steps(straight / "log.csv").size(), 1u + 4u + 2u);  // header, 4 train rows, 2 val rows
  fs::remove_all(straight);
  fs::remove_all(resumed);
}

// Sliding-window crops at any yaw: a window is only kept when points lie where every rotation of its crop
// covers them, so a scene with points only near a window's corners trains instead of failing mid-run.
TEST(DetectorTrainer, SlidingCropsTrainWhateverTheRotation) {
  LabeledScene scene = MakeBoxScene(2, 6000, 21);
  // A cluster far out, where the grid's windows hold it only in their corners.
  for (int i = 0; i < 600; ++i) {
    scene.cloud.positions.emplace_back(11.9f + 0.0001f * i, 9.9f, 0.5f);
    scene.cloud.colors.push_back({90, 90, 90});
  }
  DetectorTrainerOptions options = TinyTrainerOptions();
  options.crops = "sliding";
  options.crop.rotate = true;
  options.crop.max_rotation = M_PI;
  options.epochs = 1;
  options.val_detector.min_window_points = 400;
  const fs::path dir = TempDir("sliding");
  const DetectorTrainingSummary summary = TrainDetector({scene}, {}, {"chair", "bag", "shoe"}, options, dir.string());
  EXPECT_TRUE(summary.finished);
  EXPECT_GT(summary.steps, 0);
  fs::remove_all(dir);
}

// A labelled box with no point of its own (the sensor dropped it) centres no object-centred crop, so its
// empty crop cannot stop the run; the other boxes each still centre one crop per epoch.
TEST(DetectorTrainer, BoxesWithoutPointsCentreNoCrop) {
  LabeledScene scene = MakeBoxScene(3, 6000, 41);
  Box3 lost;
  lost.center = Eigen::Vector3d(40.0, 40.0, 0.4);
  lost.size = Eigen::Vector3d(0.5, 0.5, 0.8);
  scene.boxes.push_back({lost, 0});
  DetectorTrainerOptions options = TinyTrainerOptions();
  options.batch_size = 1;
  options.epochs = 2;
  const fs::path dir = TempDir("pointless-box");
  const DetectorTrainingSummary summary = TrainDetector({scene}, {}, {"chair", "bag", "shoe"}, options, dir.string());
  EXPECT_TRUE(summary.finished);
  EXPECT_EQ(summary.total_steps, 3 * 2);
  fs::remove_all(dir);
}

// Fine-tuning with a fixed backbone starts from the given model and changes only the voting and proposal
// modules, so every seed feature (the descriptors the matchers learned) is the initial model's.
TEST(DetectorTrainer, FineTuningAFixedBackboneKeepsTheInitialSeedFeatures) {
  const std::vector<LabeledScene> train = {MakeBoxScene(4, 8000, 31)};
  const std::vector<std::string> classes = {"chair", "bag", "shoe"};
  const fs::path dir = TempDir("frozen");
  const std::string init_path = (dir / "init.pt").string();
  SaveDetectorModel(TinyModel(5), init_path);
  DetectorTrainerOptions options = TinyTrainerOptions();
  options.init_model = init_path;
  options.freeze_backbone = true;
  options.val_scenes = 0;
  options.learning_rate = 0.01;
  ASSERT_TRUE(TrainDetector(train, {}, classes, options, (dir / "tuned").string()).finished);

  DetectorModel init = LoadDetectorModel(init_path, torch::kCPU);
  DetectorModel tuned = LoadDetectorModel((dir / "tuned" / "model.pt").string(), torch::kCPU);
  EXPECT_TRUE(torch::equal(tuned.net->mean_sizes(), init.net->mean_sizes()));
  const auto before = init.net->named_parameters(), after = tuned.net->named_parameters();
  const auto buffers_before = init.net->named_buffers(), buffers_after = tuned.net->named_buffers();
  auto in_head = [](const std::string& name) {
    return name.rfind("voting.", 0) == 0 || name.rfind("proposal.", 0) == 0;
  };
  int changed = 0;
  for (const auto& item : before) {
    const std::string& name = item.key();
    const bool head = in_head(name);
    const bool same = torch::equal(item.value(), after[name]);
    if (!head) {
      EXPECT_TRUE(same) << name << " of the fixed backbone changed";
    }
    changed += head && !same;
  }
  EXPECT_GT(changed, 0) << "no voting or proposal parameter trained";
  for (const auto& item : buffers_before) {
    const std::string& name = item.key();
    if (!in_head(name)) {
      EXPECT_TRUE(torch::equal(item.value(), buffers_after[name])) << name << " (batch-norm statistics) changed";
    }
  }
  torch::manual_seed(3);
  const torch::Tensor crop = torch::rand({1, 1024, 7});
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(tuned.net->forward(crop).seed_features, init.net->forward(crop).seed_features));
  fs::remove_all(dir);
}

TEST(DetectorTrainer, RejectsAFixedBackboneWithoutAnInitialModelAndAnInitialModelThatDoesNotFit) {
  const std::vector<LabeledScene> train = {MakeBoxScene(4, 8000, 32)};
  const fs::path dir = TempDir("init");
  const std::string init_path = (dir / "init.pt").string();
  SaveDetectorModel(TinyModel(6), init_path);
  DetectorTrainerOptions options = TinyTrainerOptions();
  options.freeze_backbone = true;
  try {
    options.Check();
    FAIL() << "a fixed random backbone was accepted";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("freeze_backbone"));
  }
  options.init_model = init_path;
  options.val_scenes = 0;
  try {
    TrainDetector(train, {}, {"chair", "bag", "lamp"}, options, (dir / "a").string());
    FAIL() << "a model of other classes was fine-tuned";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("classes"));
  }
  options.model.num_heading_bins = 6;
  try {
    TrainDetector(train, {}, {"chair", "bag", "shoe"}, options, (dir / "b").string());
    FAIL() << "a model of other options was fine-tuned";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("init_model"));
  }
  options = TinyTrainerOptions();
  options.init_model = (dir / "missing.pt").string();
  EXPECT_THROW(TrainDetector(train, {}, {"chair", "bag", "shoe"}, options, (dir / "c").string()), InputError);
  fs::remove_all(dir);
}

TEST(DetectorTrainer, RejectsBadLabelsAndCheckpointsOfOtherOptions) {
  const std::vector<std::string> classes = {"chair", "bag", "shoe"};
  std::vector<LabeledScene> train = {MakeBoxScene(4, 8000, 14)};
  const fs::path dir = TempDir("bad");
  DetectorTrainerOptions options = TinyTrainerOptions();
  options.val_scenes = 0;
  options.stop_after_steps = 1;
  TrainDetector(train, {}, classes, options, dir.string());
  options.model.num_heading_bins = 6;
  try {
    TrainDetector(train, {}, classes, options, dir.string());
    FAIL() << "a checkpoint of other options was resumed";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("other model options"));
  }
  train[0].boxes[1].label = 3;
  EXPECT_THROW(TrainDetector(train, {}, classes, TinyTrainerOptions(), (dir / "x").string()), InputError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace smnet::detect
