#include "server/detect/votenet_model.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/box3.h"
#include "common/error.h"
#include "common/options.h"
#include "server/detect/votenet_loss.h"
#include "tests/detect/tiny_votenet.h"

namespace smnet::detect {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

// [B, N, 7] points uniform in a 4 x 4 x 2 m crop, random colours, height = z.
torch::Tensor RandomPoints(int64_t b, int64_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  torch::Tensor points = torch::empty({b, n, kVoteNetInputColumns});
  auto a = points.accessor<float, 3>();
  for (int64_t i = 0; i < b; ++i) {
    for (int64_t j = 0; j < n; ++j) {
      a[i][j][0] = 4.0f * u(rng) - 2.0f;
      a[i][j][1] = 4.0f * u(rng) - 2.0f;
      a[i][j][2] = 2.0f * u(rng);
      for (int c = 3; c < 6; ++c) a[i][j][c] = u(rng);
      a[i][j][6] = a[i][j][2];
    }
  }
  return points;
}

// One crop: a grey floor and three coloured boxes standing on it (all faces but the bottom sampled),
// points labelled with their box. Returns the points [1, N, 7] and fills `labels`.
torch::Tensor SyntheticCrop(int64_t n, uint64_t seed, CropLabels* labels) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  labels->boxes.clear();
  labels->classes = {0, 1, 2};
  const double yaws[3] = {0.3, -1.0, 2.5};
  const Eigen::Vector3d centres[3] = {{-1.0, -0.8, 0.4}, {0.9, -0.6, 0.25}, {0.2, 1.1, 0.2}};
  const Eigen::Vector3d sizes[3] = {{0.6, 0.4, 0.8}, {0.5, 0.5, 0.5}, {1.0, 0.6, 0.4}};
  const float colours[3][3] = {{0.9f, 0.1f, 0.1f}, {0.1f, 0.8f, 0.2f}, {0.2f, 0.3f, 0.9f}};
  for (int k = 0; k < 3; ++k) {
    Box3 box;
    box.center = centres[k];
    box.size = sizes[k];
    box.yaw = yaws[k];
    labels->boxes.push_back(box);
  }
  torch::Tensor points = torch::empty({1, n, kVoteNetInputColumns});
  auto a = points.accessor<float, 3>();
  labels->point_instance.assign(n, -1);
  for (int64_t j = 0; j < n; ++j) {
    Eigen::Vector3d p;
    float rgb[3] = {0.5f, 0.5f, 0.5f};
    // Two thirds of the points on the boxes, the rest on the floor around them.
    const int k = static_cast<int>(u(rng) * 4.5);
    if (k < 3) {
      const Box3& box = labels->boxes[k];
      // A point on one of the five visible faces in the box frame, then to the crop frame.
      Eigen::Vector3d local(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      const int face = static_cast<int>(u(rng) * 5);
      if (face == 4) {
        local.z() = 0.5;
      } else {
        local[face / 2] = face % 2 == 0 ? -0.5 : 0.5;
      }
      local = local.cwiseProduct(box.size);
      const double c = std::cos(box.yaw), s = std::sin(box.yaw);
      p = box.center + Eigen::Vector3d(c * local.x() - s * local.y(), s * local.x() + c * local.y(), local.z());
      for (int i = 0; i < 3; ++i) rgb[i] = colours[k][i];
      labels->point_instance[j] = k;
    } else {
      p = Eigen::Vector3d(4.0 * u(rng) - 2.0, 4.0 * u(rng) - 2.0, 0.0);
    }
    for (int i = 0; i < 3; ++i) a[0][j][i] = static_cast<float>(p[i]);
    for (int i = 0; i < 3; ++i) a[0][j][3 + i] = rgb[i];
    a[0][j][6] = static_cast<float>(p.z());
  }
  return points;
}

void ExpectShape(const torch::Tensor& t, std::vector<int64_t> sizes, const char* name) {
  ASSERT_TRUE(t.defined()) << name;
  EXPECT_EQ(t.sizes(), torch::IntArrayRef(sizes)) << name;
}

void ExpectOutputShapes(const VoteNetOptions& options, const VoteNetOutput& out, int64_t b, int64_t n) {
  const int64_t s = options.NumSeeds(), f = options.SeedFeatureDim(), p = options.num_proposals;
  const int64_t k = options.proposal_num_samples, nh = options.num_heading_bins, nc = options.NumClasses();
  ExpectShape(out.seed_xyz, {b, s, 3}, "seed_xyz");
  ExpectShape(out.seed_features, {b, f, s}, "seed_features");
  ExpectShape(out.seed_indices, {b, s}, "seed_indices");
  ExpectShape(out.vote_xyz, {b, s, 3}, "vote_xyz");
  ExpectShape(out.vote_features, {b, f, s}, "vote_features");
  ExpectShape(out.proposal_xyz, {b, p, 3}, "proposal_xyz");
  ExpectShape(out.proposal_seed_indices, {b, p, k}, "proposal_seed_indices");
  ExpectShape(out.proposal_seed_mask, {b, p, k}, "proposal_seed_mask");
  ExpectShape(out.proposal_features, {b, options.proposal_mlp.back(), p}, "proposal_features");
  ExpectShape(out.center, {b, p, 3}, "center");
  ExpectShape(out.objectness_logits, {b, p, 2}, "objectness_logits");
  ExpectShape(out.heading_scores, {b, p, nh}, "heading_scores");
  ExpectShape(out.heading_residuals, {b, p, nh}, "heading_residuals");
  ExpectShape(out.size_scores, {b, p, nc}, "size_scores");
  ExpectShape(out.size_residuals, {b, p, nc, 3}, "size_residuals");
  ExpectShape(out.semantic_scores, {b, p, nc}, "semantic_scores");
  EXPECT_GE(out.seed_indices.min().item<int64_t>(), 0);
  EXPECT_LT(out.seed_indices.max().item<int64_t>(), n);
  EXPECT_GE(out.proposal_seed_indices.min().item<int64_t>(), 0);
  EXPECT_LT(out.proposal_seed_indices.max().item<int64_t>(), s);
}

TEST(VoteNetOptions, PresetsPassCheckAndKeepTheDescriptorWidth) {
  EXPECT_NO_THROW(VoteNetOptions().Check());
  EXPECT_NO_THROW(VoteNetOptions::Reference().Check());
  const VoteNetOptions reference = VoteNetOptions::Reference();
  EXPECT_EQ(reference.sa[0].num_centroids, 2048);
  EXPECT_EQ(reference.NumSeeds(), 1024);
  EXPECT_EQ(reference.SeedFeatureDim(), 256);
  EXPECT_EQ(reference.num_proposals, 256);
  EXPECT_EQ(VoteNetOptions::Cpu().SeedFeatureDim(), 256);
}

TEST(VoteNetOptions, CheckNamesTheBadField) {
  VoteNetOptions options;
  options.sa[1].num_centroids = options.sa[0].num_centroids + 1;
  try {
    options.Check();
    FAIL() << "expected OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("sa2.num_centroids"));
  }
  options = VoteNetOptions();
  options.sa[2].radius = -1.0;
  EXPECT_THROW(options.Check(), OptionsError);
  options = VoteNetOptions();
  options.num_proposals = options.NumSeeds() + 1;
  EXPECT_THROW(options.Check(), OptionsError);
  options = VoteNetOptions();
  options.mean_sizes[3][1] = 0.0;
  EXPECT_THROW(options.Check(), OptionsError);
}

TEST(VoteNetOptions, ReadsPresetThenOverrides) {
  const OptionsNode node = OptionsNode::Parse(
      "model:\n  preset: reference\n  use_color: false\n  sa2: {num_samples: 24, mlp: [96, 96, 192]}\n"
      "  num_proposals: 200\n  mean_sizes: [1, 2, 3, 0.5, 0.5, 0.5]\n",
      "detector.yaml");
  VoteNetOptions options;
  LoadOptions(node.Child("model"), &options);
  EXPECT_EQ(options.sa[0].num_centroids, 2048);
  EXPECT_EQ(options.sa[1].num_samples, 24);
  EXPECT_EQ(options.sa[1].mlp, (std::vector<int>{96, 96, 192}));
  EXPECT_EQ(options.sa[1].num_centroids, 1024);
  EXPECT_FALSE(options.use_color);
  EXPECT_EQ(options.num_proposals, 200);
  ASSERT_EQ(options.NumClasses(), 2);
  EXPECT_EQ(options.mean_sizes[0][2], 3.0);

  auto error_of = [](const std::string& yaml) -> std::string {
    try {
      VoteNetOptions o;
      LoadOptions(OptionsNode::Parse(yaml, "detector.yaml").Child("model"), &o);
    } catch (const OptionsError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_THAT(error_of("model:\n  preset: gpu\n"), HasSubstr("preset"));
  EXPECT_THAT(error_of("model:\n  sa1: {radius: 0.2, nsample: 3}\n"), HasSubstr("nsample"));
  EXPECT_THAT(error_of("model:\n  fp1_mlp: [256, 2.5]\n"), HasSubstr("whole numbers"));
  EXPECT_THAT(error_of("model:\n  mean_sizes: [1, 2]\n"), HasSubstr("mean_sizes"));
}

TEST(VoteNetLossOptions, ReadsAndChecksThresholds) {
  VoteNetLossOptions options;
  LoadOptions(OptionsNode::Parse("loss:\n  near_threshold: 0.25\n  scale: 1\n", "detector.yaml").Child("loss"),
              &options);
  EXPECT_EQ(options.near_threshold, 0.25);
  EXPECT_EQ(options.far_threshold, 0.6);
  EXPECT_EQ(options.scale, 1.0);
  options.far_threshold = 0.2;
  try {
    options.Check();
    FAIL() << "expected OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("far_threshold"));
  }
}

TEST(VoteNetHeading, BinsMatchTheReferenceAndRoundTrip) {
  int bin = -1;
  double residual = 0.0;
  AngleToHeadingBin(0.3, 12, &bin, &residual);
  EXPECT_EQ(bin, 1);
  EXPECT_NEAR(residual, 0.3 - kPi / 6.0, 1e-12);
  AngleToHeadingBin(-0.1, 12, &bin, &residual);
  EXPECT_EQ(bin, 0);
  EXPECT_NEAR(residual, -0.1, 1e-12);
  for (double angle = -7.0; angle < 7.0; angle += 0.37) {
    AngleToHeadingBin(angle, 12, &bin, &residual);
    ASSERT_GE(bin, 0);
    ASSERT_LT(bin, 12);
    EXPECT_LE(std::abs(residual), kPi / 12.0 + 1e-12);
    EXPECT_NEAR(HeadingBinToAngle(bin, residual, 12), WrapAngle(angle), 1e-9) << angle;
  }
}

TEST(VoteNetModel, CpuPresetOutputShapesAndInvariants) {
  torch::manual_seed(1);
  const VoteNetOptions options = VoteNetOptions::Cpu();
  VoteNet model(options);
  model->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor points = RandomPoints(2, 2048, 7);
  const VoteNetOutput out = model->forward(points);
  ExpectOutputShapes(options, out, 2, 2048);

  // Seeds are input points, and their indices say which.
  const torch::Tensor xyz = points.slice(2, 0, 3);
  const torch::Tensor seed_points = xyz.gather(1, out.seed_indices.unsqueeze(-1).expand({-1, -1, 3}));
  EXPECT_TRUE(torch::equal(seed_points, out.seed_xyz));
  // Votes have unit-norm features.
  EXPECT_TRUE(torch::allclose(out.vote_features.norm(2, 1), torch::ones({2, options.NumSeeds()}), 1e-4, 1e-4));
  // Every grouped vote lies within the proposal radius of its cluster centre, and the mask marks each
  // distinct vote once.
  const int64_t p = options.num_proposals, k = options.proposal_num_samples;
  const torch::Tensor grouped = out.vote_xyz.gather(1, out.proposal_seed_indices.reshape({2, p * k, 1}).expand({-1, -1, 3}))
                                    .view({2, p, k, 3});
  const torch::Tensor dist = (grouped - out.proposal_xyz.unsqueeze(2)).norm(2, 3);
  EXPECT_LT(dist.max().item<float>(), static_cast<float>(options.proposal_radius) + 1e-4f);
  auto idx = out.proposal_seed_indices.accessor<int64_t, 3>();
  auto mask = out.proposal_seed_mask.accessor<bool, 3>();
  for (int64_t i = 0; i < 2; ++i) {
    for (int64_t j = 0; j < p; ++j) {
      std::vector<int64_t> distinct;
      for (int64_t s = 0; s < k; ++s) {
        const bool seen = std::find(distinct.begin(), distinct.end(), idx[i][j][s]) != distinct.end();
        EXPECT_EQ(mask[i][j][s], !seen);
        if (!seen) distinct.push_back(idx[i][j][s]);
      }
    }
  }
  // Crops do not interact: the second crop alone gives its outputs of the batch.
  const VoteNetOutput alone = model->forward(points.slice(0, 1, 2));
  EXPECT_TRUE(torch::equal(alone.seed_indices[0], out.seed_indices[1]));
  EXPECT_TRUE(torch::allclose(alone.seed_features[0], out.seed_features[1], 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(alone.objectness_logits[0], out.objectness_logits[1], 1e-4, 1e-5));
  // Decoded residuals are the normalised ones scaled.
  EXPECT_TRUE(torch::allclose(out.heading_residuals, out.heading_residuals_normalized * (kPi / 12.0)));
  EXPECT_TRUE(torch::allclose(out.size_residuals,
                              out.size_residuals_normalized * model->mean_sizes().view({1, 1, -1, 3})));
}

// The maximum of |a - b| over the maximum of |b| (and 1e-3): a scale-free difference of two outputs.
double RelativeDifference(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>() / std::max(b.abs().max().item<double>(), 1e-3);
}

TEST(VoteNetModel, LeanEngineComputesWhatTheTorchForwardComputes) {
  for (const bool use_color : {true, false}) {
    VoteNetOptions options = VoteNetOptions::Cpu();
    options.use_color = use_color;
    options.mean_sizes = {{0.6, 0.4, 0.8}, {0.5, 0.5, 0.5}, {1.0, 0.6, 0.4}};
    torch::manual_seed(5);
    VoteNet model(options);
    // Batch-norm statistics away from 0 and 1, so that folding them is tested.
    {
      torch::NoGradGuard no_grad;
      for (auto& b : model->named_buffers()) {
        if (b.key().find("running_mean") != std::string::npos) b.value().uniform_(-0.2, 0.2);
        if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
      }
      // One-dimensional weights are batch-norm scales (convolution weights have more dimensions).
      for (auto& p : model->named_parameters()) {
        const std::string& key = p.key();
        if (p.value().dim() == 1 && key.size() > 6 && key.compare(key.size() - 6, 6, "weight") == 0) {
          p.value().uniform_(0.5, 1.5);
        }
      }
    }
    model->eval();
    torch::NoGradGuard no_grad;
    CropLabels labels;
    const torch::Tensor points = torch::cat({RandomPoints(1, 4096, 11), SyntheticCrop(4096, 12, &labels)});
    const VoteNetOutput want = model->forward(points);
    const VoteNetOutput got = LeanForward(MakeLeanVoteNet(model), points, model->mean_sizes());
    ExpectOutputShapes(options, got, 2, 4096);
    // Sampling and grouping see the same coordinates, so they pick the same points.
    EXPECT_TRUE(torch::equal(got.seed_indices, want.seed_indices));
    EXPECT_TRUE(torch::equal(got.seed_xyz, want.seed_xyz));
    EXPECT_TRUE(torch::equal(got.proposal_seed_indices, want.proposal_seed_indices));
    EXPECT_TRUE(torch::equal(got.proposal_seed_mask, want.proposal_seed_mask));
    const std::pair<const char*, std::pair<torch::Tensor, torch::Tensor>> fields[] = {
        {"seed_features", {got.seed_features, want.seed_features}},
        {"vote_xyz", {got.vote_xyz, want.vote_xyz}},
        {"vote_features", {got.vote_features, want.vote_features}},
        {"proposal_xyz", {got.proposal_xyz, want.proposal_xyz}},
        {"proposal_features", {got.proposal_features, want.proposal_features}},
        {"center", {got.center, want.center}},
        {"objectness_logits", {got.objectness_logits, want.objectness_logits}},
        {"heading_scores", {got.heading_scores, want.heading_scores}},
        {"heading_residuals", {got.heading_residuals, want.heading_residuals}},
        {"size_scores", {got.size_scores, want.size_scores}},
        {"size_residuals", {got.size_residuals, want.size_residuals}},
        {"semantic_scores", {got.semantic_scores, want.semantic_scores}},
    };
    for (const auto& [name, pair] : fields) {
      EXPECT_LT(RelativeDifference(pair.first, pair.second), 1e-4) << name << " use_color " << use_color;
    }
  }
}

TEST(VoteNetModel, IsMirrorImageAcceptsOnlyWholeColumnsOfXAndYNegated) {
  const torch::Tensor a = RandomPoints(1, 600, 21)[0];
  const int n = static_cast<int>(a.size(0));
  const auto mirrored = [&](const torch::Tensor& b) {
    return IsMirrorImage(a.data_ptr<float>(), b.data_ptr<float>(), n);
  };
  EXPECT_TRUE(mirrored(a.clone()));
  for (const std::vector<int64_t>& columns : std::vector<std::vector<int64_t>>{{0}, {1}, {0, 1}}) {
    torch::Tensor b = a.clone();
    for (const int64_t c : columns) b.select(1, c).neg_();
    EXPECT_TRUE(mirrored(b)) << columns.size();
  }
  torch::Tensor half = a.clone();
  half.slice(0, 0, n / 2).select(1, 0).neg_();  // only some rows: distances change
  EXPECT_FALSE(mirrored(half));
  for (const int64_t c : {2, 3, 6}) {
    torch::Tensor b = a.clone();
    b.select(1, c).neg_();
    EXPECT_FALSE(mirrored(b)) << "column " << c;
  }
  torch::Tensor one = a.clone();
  one[n - 1][4] = one[n - 1][4].item<float>() + 0.5f;
  EXPECT_FALSE(mirrored(one));
}

TEST(VoteNetModel, LeanEngineGivesAMirroredViewWhatItGivesItAlone) {
  torch::manual_seed(8);
  VoteNet model(TinyVoteNetOptions());
  model->eval();
  const LeanVoteNet lean = MakeLeanVoteNet(model);
  // A crop, its x mirror, its x and y mirror, and another crop: the mirrors reuse the first's geometry.
  const torch::Tensor first = RandomPoints(1, 512, 22), other = RandomPoints(1, 512, 23);
  torch::Tensor x = first.clone(), xy = first.clone();
  x.select(2, 0).neg_();
  xy.select(2, 0).neg_();
  xy.select(2, 1).neg_();
  const torch::Tensor batch = torch::cat({first, x, xy, other});
  const VoteNetOutput together = LeanForward(lean, batch, model->mean_sizes());
  for (int64_t b = 0; b < batch.size(0); ++b) {
    const VoteNetOutput alone = LeanForward(lean, batch.slice(0, b, b + 1), model->mean_sizes());
    EXPECT_TRUE(torch::equal(together.seed_indices[b], alone.seed_indices[0])) << b;
    EXPECT_TRUE(torch::equal(together.seed_xyz[b], alone.seed_xyz[0])) << b;
    EXPECT_TRUE(torch::equal(together.seed_features[b], alone.seed_features[0])) << b;
    EXPECT_TRUE(torch::equal(together.proposal_seed_indices[b], alone.proposal_seed_indices[0])) << b;
    EXPECT_TRUE(torch::equal(together.center[b], alone.center[0])) << b;
    EXPECT_TRUE(torch::equal(together.objectness_logits[b], alone.objectness_logits[0])) << b;
  }
  // A mirror image samples the same points: its seeds are the first crop's, mirrored.
  EXPECT_TRUE(torch::equal(together.seed_indices[1], together.seed_indices[0]));
  EXPECT_TRUE(torch::equal(together.seed_xyz[1].select(1, 0), -together.seed_xyz[0].select(1, 0)));
}

TEST(VoteNetModel, LeanEngineRejectsWhatTheTorchForwardRejects) {
  torch::manual_seed(6);
  VoteNet model(TinyVoteNetOptions());
  model->eval();
  const LeanVoteNet lean = MakeLeanVoteNet(model);
  torch::Tensor bad = RandomPoints(1, 512, 13);
  bad[0][7][2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(LeanForward(lean, bad, model->mean_sizes()), InputError);
  EXPECT_THROW(LeanForward(lean, RandomPoints(1, 100, 14), model->mean_sizes()), InputError);
  EXPECT_THROW(LeanForward(lean, torch::zeros({1, 512, 6}), model->mean_sizes()), InputError);
  // A model file whose tensors do not fit its options is named.
  std::map<std::string, NamedTensor> tensors;
  try {
    LeanVoteNet missing(TinyVoteNetOptions(), tensors);
    FAIL() << "no tensors accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("sa1.mlp.layers.0.weight"));
  }
}

TEST(VoteNetModel, ReferencePresetRunsOnATinyInput) {
  torch::manual_seed(2);
  const VoteNetOptions options = VoteNetOptions::Reference();
  VoteNet model(options);
  model->eval();
  torch::NoGradGuard no_grad;
  const VoteNetOutput out = model->forward(RandomPoints(1, 2048, 8));
  ExpectOutputShapes(options, out, 1, 2048);
  EXPECT_TRUE(torch::isfinite(out.objectness_logits).all().item<bool>());
}

TEST(VoteNetModel, ColourIsIgnoredOnlyWithoutUseColor) {
  const torch::Tensor points = RandomPoints(1, 512, 9);
  torch::Tensor recoloured = points.clone();
  recoloured.slice(2, 3, 6).copy_(1.0 - points.slice(2, 3, 6));
  torch::NoGradGuard no_grad;
  for (bool use_color : {false, true}) {
    VoteNetOptions options = TinyVoteNetOptions();
    options.use_color = use_color;
    torch::manual_seed(3);
    VoteNet model(options);
    model->eval();
    const bool same = torch::equal(model->forward(points).objectness_logits,
                                   model->forward(recoloured).objectness_logits);
    EXPECT_EQ(same, !use_color) << "use_color " << use_color;
  }
}

TEST(VoteNetModel, SaveAndLoadGiveIdenticalOutputs) {
  torch::manual_seed(4);
  const VoteNetOptions options = TinyVoteNetOptions();
  VoteNet model(options);
  // Train-mode passes move the batch-norm statistics away from their initial values.
  for (int i = 0; i < 3; ++i) model->forward(RandomPoints(2, 512, 10 + i));
  model->eval();
  std::stringstream archive;
  torch::save(model, archive);

  torch::manual_seed(5);
  VoteNet loaded(options);
  loaded->eval();
  const torch::Tensor points = RandomPoints(2, 512, 20);
  torch::NoGradGuard no_grad;
  const VoteNetOutput expected = model->forward(points);
  EXPECT_FALSE(torch::equal(loaded->forward(points).objectness_logits, expected.objectness_logits));
  torch::load(loaded, archive);
  const VoteNetOutput actual = loaded->forward(points);
  EXPECT_TRUE(torch::equal(actual.seed_features, expected.seed_features));
  EXPECT_TRUE(torch::equal(actual.vote_xyz, expected.vote_xyz));
  EXPECT_TRUE(torch::equal(actual.center, expected.center));
  EXPECT_TRUE(torch::equal(actual.objectness_logits, expected.objectness_logits));
  EXPECT_TRUE(torch::equal(actual.size_residuals, expected.size_residuals));
  EXPECT_TRUE(torch::equal(actual.semantic_scores, expected.semantic_scores));
}

std::string InputErrorOf(VoteNet& model, const torch::Tensor& points) {
  try {
    model->forward(points);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(VoteNetModel, BadInputThrowsInputError) {
  torch::manual_seed(6);
  VoteNet model(TinyVoteNetOptions());
  model->eval();
  torch::NoGradGuard no_grad;
  EXPECT_THAT(InputErrorOf(model, torch::zeros({1, 512, 6})), HasSubstr("[batch, points, 7]"));
  EXPECT_THAT(InputErrorOf(model, torch::zeros({512, 7})), HasSubstr("[batch, points, 7]"));
  EXPECT_THAT(InputErrorOf(model, torch::zeros({1, 0, 7})), HasSubstr("empty"));
  EXPECT_THAT(InputErrorOf(model, torch::zeros({0, 512, 7})), HasSubstr("empty"));
  EXPECT_THAT(InputErrorOf(model, torch::zeros({1, 100, 7})), HasSubstr("fewer than the 256 centroids"));
  EXPECT_THAT(InputErrorOf(model, torch::zeros({1, 512, 7}, torch::kDouble)), HasSubstr("float32"));
  torch::Tensor nan_points = RandomPoints(1, 512, 11);
  nan_points[0][17][1] = std::nanf("");
  EXPECT_THAT(InputErrorOf(model, nan_points), HasSubstr("NaN"));
  torch::Tensor inf_points = RandomPoints(1, 512, 11);
  inf_points[0][3][6] = INFINITY;
  EXPECT_THAT(InputErrorOf(model, inf_points), HasSubstr("infinite"));
}

// A hand-built output whose every loss term has a closed form: one box (plus a padded one), three
// proposals 0.1 m (positive), 0.45 m (unsupervised) and 1 m (negative) from it, all scores zero.
TEST(VoteNetLoss, TermsMatchHandComputedValues) {
  const int64_t nh = 12, nc = 2;
  VoteNetOutput out;
  out.seed_xyz = torch::tensor({0.0f, 0.0f, 0.0f, 5.0f, 5.0f, 0.0f}).view({1, 2, 3});
  out.seed_indices = torch::tensor({0, 1}, torch::kInt64).view({1, 2});
  out.vote_xyz = torch::tensor({1.1f, 2.2f, 0.7f, 3.0f, 3.0f, 3.0f}).view({1, 2, 3});
  out.proposal_xyz = torch::tensor({1.1f, 2.0f, 1.0f, 1.0f, 2.45f, 1.0f, 1.0f, 2.0f, 2.0f}).view({1, 3, 3});
  out.center = out.proposal_xyz.clone();
  out.objectness_logits = torch::zeros({1, 3, 2});
  out.heading_scores = torch::zeros({1, 3, nh});
  out.heading_residuals_normalized = torch::zeros({1, 3, nh});
  out.size_scores = torch::zeros({1, 3, nc});
  out.size_residuals_normalized = torch::zeros({1, 3, nc, 3});
  out.semantic_scores = torch::zeros({1, 3, nc});
  VoteNetTargets targets;
  // The padded box sits on the negative proposal: were the mask ignored, that proposal would be positive.
  targets.box_center = torch::tensor({1.0f, 2.0f, 1.0f, 1.0f, 2.0f, 2.0f}).view({1, 2, 3});
  targets.box_size = torch::tensor({2.0f, 1.0f, 0.5f, 1.0f, 1.0f, 1.0f}).view({1, 2, 3});
  targets.box_yaw = torch::tensor({0.3f, 0.0f}).view({1, 2});
  targets.box_class = torch::tensor({0, 1}, torch::kInt64).view({1, 2});
  targets.box_mask = torch::tensor({1.0f, 0.0f}).view({1, 2});
  targets.point_instance = torch::tensor({0, -1}, torch::kInt64).view({1, 2});
  const torch::Tensor mean_sizes = torch::ones({nc, 3});

  const VoteNetLosses l = ComputeVoteNetLoss(out, targets, mean_sizes);
  const double ln2 = std::log(2.0);
  EXPECT_NEAR(l.vote.item<double>(), 0.1 + 0.2 + 0.3, 1e-5);
  EXPECT_NEAR(l.objectness.item<double>(), (0.8 * ln2 + 0.2 * ln2) / 2.0, 1e-5);
  EXPECT_NEAR(l.center.item<double>(), 0.01 + 0.01, 1e-5);
  EXPECT_NEAR(l.heading_class.item<double>(), std::log(12.0), 1e-5);
  const double heading_label = (0.3 - kPi / 6.0) / (kPi / 12.0);
  EXPECT_NEAR(l.heading_residual.item<double>(), 0.5 * heading_label * heading_label, 1e-5);
  EXPECT_NEAR(l.size_class.item<double>(), ln2, 1e-5);
  EXPECT_NEAR(l.size_residual.item<double>(), (0.5 + 0.0 + 0.125) / 3.0, 1e-5);
  EXPECT_NEAR(l.semantic.item<double>(), ln2, 1e-5);
  const double box = 0.02 + 0.1 * std::log(12.0) + 0.5 * heading_label * heading_label + 0.1 * ln2 + 0.625 / 3.0;
  EXPECT_NEAR(l.box.item<double>(), box, 1e-5);
  EXPECT_NEAR(l.total.item<double>(), 10.0 * (0.6 + 0.5 * 0.5 * ln2 + box + 0.1 * ln2), 1e-4);
  EXPECT_NEAR(l.positive_ratio.item<double>(), 1.0 / 3.0, 1e-6);
  const auto values = l.Values();
  ASSERT_EQ(values.size(), 12u);
  EXPECT_EQ(values[9].first, "total");
  EXPECT_NEAR(values[9].second, l.total.item<double>(), 1e-9);
}

TEST(VoteNetLoss, RejectsTargetsThatDoNotFit) {
  torch::manual_seed(7);
  VoteNet model(TinyVoteNetOptions());
  const VoteNetOutput out = model->forward(RandomPoints(1, 512, 12));
  CropLabels crop;
  crop.boxes.resize(1);
  crop.classes = {1};
  crop.point_instance.assign(512, -1);
  const VoteNetTargets good = MakeVoteNetTargets({crop}, torch::kCPU);
  EXPECT_NO_THROW(ComputeVoteNetLoss(out, good, model->mean_sizes()));

  VoteNetTargets bad_class = good;
  bad_class.box_class = torch::full({1, 1}, 3, torch::kInt64);
  EXPECT_THROW(ComputeVoteNetLoss(out, bad_class, model->mean_sizes()), InputError);
  VoteNetTargets few_points = good;
  few_points.point_instance = torch::full({1, 100}, -1, torch::kInt64);
  EXPECT_THROW(ComputeVoteNetLoss(out, few_points, model->mean_sizes()), InputError);
  VoteNetTargets two_crops = MakeVoteNetTargets({crop, crop}, torch::kCPU);
  EXPECT_THROW(ComputeVoteNetLoss(out, two_crops, model->mean_sizes()), InputError);

  CropLabels wrong = crop;
  wrong.point_instance[5] = 1;
  EXPECT_THROW(MakeVoteNetTargets({wrong}, torch::kCPU), InputError);
  wrong = crop;
  wrong.classes.clear();
  EXPECT_THROW(MakeVoteNetTargets({wrong}, torch::kCPU), InputError);
  wrong = crop;
  wrong.point_instance.resize(511);
  EXPECT_THROW(MakeVoteNetTargets({crop, wrong}, torch::kCPU), InputError);
  // A crop without boxes still gets one padded slot.
  CropLabels empty;
  empty.point_instance.assign(512, -1);
  const VoteNetTargets padded = MakeVoteNetTargets({empty}, torch::kCPU);
  EXPECT_EQ(padded.box_mask.sizes(), torch::IntArrayRef({1, 1}));
  EXPECT_EQ(padded.box_mask.sum().item<float>(), 0.0f);
  EXPECT_TRUE(torch::isfinite(ComputeVoteNetLoss(out, padded, model->mean_sizes()).total).item<bool>());
}

TEST(VoteNetTraining, TinyModelOverfitsOneCrop) {
  torch::manual_seed(8);
  const VoteNetOptions options = TinyVoteNetOptions();
  VoteNet model(options);
  CropLabels labels;
  const torch::Tensor points = SyntheticCrop(1024, 13, &labels);
  const VoteNetTargets targets = MakeVoteNetTargets({labels}, torch::kCPU);
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(3e-3));
  const int steps = 300;
  double first = 0.0, last = 0.0;
  std::ostringstream curve;
  for (int step = 0; step < steps; ++step) {
    const VoteNetLosses losses = ComputeVoteNetLoss(model->forward(points), targets, model->mean_sizes());
    adam.zero_grad();
    losses.total.backward();
    adam.step();
    const double total = losses.total.item<double>();
    ASSERT_TRUE(std::isfinite(total)) << "step " << step;
    if (step == 0) first = total;
    if (step % 50 == 0) curve << " " << step << ":" << total;
    last = total;
  }
  std::cout << "[ overfit  ] total loss by step" << curve.str() << " " << steps << ":" << last << "\n";
  EXPECT_LT(last, first / 10.0);
}

}  // namespace
}  // namespace smnet::detect
