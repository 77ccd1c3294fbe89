#include "server/detect/votenet_model.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>
#include <string>

#include <tbb/parallel_for.h>

#include "common/error.h"
#include "common/options.h"
#include "server/detect/pointnet_ops.h"
#include "server/torch_io/model_archive.h"

namespace smnet::detect {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Floats in the largest temporary of one eval-mode set-abstraction block (8 MB): fresh pages cost
// about 3 ms per MB in page faults on the 2-core VMs, reused heap blocks nothing.
constexpr int64_t kEvalBlockFloats = int64_t{1} << 21;

// Copies xyz [B, N, 3] to a contiguous float CPU tensor for the index ops.
torch::Tensor CpuXyz(const torch::Tensor& xyz) {
  return xyz.detach().to(torch::kCPU, torch::kFloat).contiguous();
}

// Furthest point sampling of each cloud of xyz [B, N, 3]: [B, m] int64 on xyz's device.
torch::Tensor BatchFurthestPointSample(const torch::Tensor& xyz, int m) {
  const torch::Tensor cpu = CpuXyz(xyz);
  const int64_t b = cpu.size(0), n = cpu.size(1);
  torch::Tensor out = torch::empty({b, m}, torch::kInt64);
  const float* data = cpu.data_ptr<float>();
  int64_t* result = out.data_ptr<int64_t>();
  // One cloud per task: FurthestPointSample is sequential.
  at::parallel_for(0, b, 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const std::vector<int32_t> idx = FurthestPointSample(data + i * n * 3, static_cast<int>(n), m);
      std::copy(idx.begin(), idx.end(), result + i * m);
    }
  });
  return out.to(xyz.device());
}

// Ball query of centres [B, M, 3] in xyz [B, N, 3]: [B, M, k] int64 on xyz's device.
torch::Tensor BatchBallQuery(const torch::Tensor& xyz, const torch::Tensor& centres, double radius, int k) {
  const torch::Tensor points = CpuXyz(xyz), queries = CpuXyz(centres);
  const int64_t b = points.size(0), n = points.size(1), m = queries.size(1);
  torch::Tensor out32 = torch::empty({b, m, k}, torch::kInt32);
  const float* p = points.data_ptr<float>();
  const float* q = queries.data_ptr<float>();
  int32_t* result = out32.data_ptr<int32_t>();
  // BallQuery parallelises over the centres itself.
  for (int64_t i = 0; i < b; ++i) {
    BallQuery(p + i * n * 3, static_cast<int>(n), q + i * m * 3, static_cast<int>(m), static_cast<float>(radius), k,
              result + i * m * k);
  }
  return out32.to(torch::kInt64).to(xyz.device());
}

// Three nearest known points of each unknown point and their inverse-distance weights:
// indices [B, n, 3] int64 and weights [B, n, 3] float, on unknown's device.
std::pair<torch::Tensor, torch::Tensor> BatchThreeNearest(const torch::Tensor& unknown, const torch::Tensor& known) {
  const torch::Tensor u = CpuXyz(unknown), k = CpuXyz(known);
  const int64_t b = u.size(0), n = u.size(1), m = k.size(1);
  torch::Tensor idx32 = torch::empty({b, n, 3}, torch::kInt32);
  torch::Tensor weight = torch::empty({b, n, 3}, torch::kFloat);
  const float* up = u.data_ptr<float>();
  const float* kp = k.data_ptr<float>();
  int32_t* ip = idx32.data_ptr<int32_t>();
  float* wp = weight.data_ptr<float>();
  // ThreeNearest parallelises over the unknown points itself.
  std::vector<float> dist2(n * 3);
  for (int64_t i = 0; i < b; ++i) {
    ThreeNearest(up + i * n * 3, static_cast<int>(n), kp + i * m * 3, static_cast<int>(m), ip + i * n * 3,
                 dist2.data());
    ThreeInterpolationWeights(dist2.data(), static_cast<int>(n), wp + i * n * 3);
  }
  return {idx32.to(torch::kInt64).to(unknown.device()), weight.to(unknown.device())};
}

// Rows of points [B, N, C] at idx [B, M]: [B, M, C].
torch::Tensor GatherPoints(const torch::Tensor& points, const torch::Tensor& idx) {
  return points.gather(1, idx.unsqueeze(-1).expand({-1, -1, points.size(2)}));
}

// Columns of features [B, C, N] at idx [B, M, K]: [B, C, M, K].
torch::Tensor GroupFeatures(const torch::Tensor& features, const torch::Tensor& idx) {
  const int64_t b = features.size(0), c = features.size(1), m = idx.size(1), k = idx.size(2);
  const torch::Tensor flat = idx.reshape({b, 1, m * k}).expand({b, c, m * k});
  return features.gather(2, flat).view({b, c, m, k});
}

// True once for each distinct index of grouped [B, P, K]: ball query pads with the first index.
torch::Tensor SeedMask(const torch::Tensor& grouped) {
  torch::Tensor mask = grouped != grouped.slice(2, 0, 1);
  mask.select(2, 0).fill_(true);
  return mask;
}

}  // namespace

SharedMlp2dImpl::SharedMlp2dImpl(int in_channels, const std::vector<int>& widths) {
  int in = in_channels;
  for (int width : widths) {
    layers_->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, width, 1).bias(false)));
    layers_->push_back(torch::nn::BatchNorm2d(width));
    layers_->push_back(torch::nn::ReLU(torch::nn::ReLUOptions().inplace(true)));
    in = width;
  }
  register_module("layers", layers_);
}

torch::Tensor SharedMlp2dImpl::forward(const torch::Tensor& x) { return layers_->forward(x); }

SetAbstractionImpl::SetAbstractionImpl(const SetAbstractionOptions& options, int in_features)
    : options_(options), in_features_(in_features) {
  mlp_ = register_module("mlp", SharedMlp2d(3 + in_features, options.mlp));
}

SetAbstractionOutput SetAbstractionImpl::forward(const torch::Tensor& xyz, const torch::Tensor& features) {
  SetAbstractionOutput out;
  out.indices = BatchFurthestPointSample(xyz, options_.num_centroids);
  out.xyz = GatherPoints(xyz, out.indices);
  out.grouped = BatchBallQuery(xyz, out.xyz, options_.radius, options_.num_samples);
  // Batch norm in training needs the whole batch at once.
  if (is_training()) {
    out.features = GroupAndPool(xyz, features, out.xyz, out.grouped);
    return out;
  }
  // In eval mode the result is the same computed per crop and block of centroids, and each block's
  // temporaries stay small enough for the allocator to reuse instead of mapping fresh pages.
  const int64_t widest = std::max(3 + in_features_, *std::max_element(options_.mlp.begin(), options_.mlp.end()));
  const int64_t block = std::max<int64_t>(1, kEvalBlockFloats / (widest * options_.num_samples));
  std::vector<torch::Tensor> crops;
  for (int64_t b = 0; b < xyz.size(0); ++b) {
    const torch::Tensor crop_xyz = xyz.slice(0, b, b + 1);
    const torch::Tensor crop_features = features.defined() ? features.slice(0, b, b + 1) : features;
    std::vector<torch::Tensor> blocks;
    for (int64_t m = 0; m < options_.num_centroids; m += block) {
      const int64_t end = std::min<int64_t>(m + block, options_.num_centroids);
      blocks.push_back(GroupAndPool(crop_xyz, crop_features, out.xyz.slice(0, b, b + 1).slice(1, m, end),
                                    out.grouped.slice(0, b, b + 1).slice(1, m, end)));
    }
    crops.push_back(torch::cat(blocks, 2));
  }
  out.features = torch::cat(crops, 0);
  return out;
}

torch::Tensor SetAbstractionImpl::GroupAndPool(const torch::Tensor& xyz, const torch::Tensor& features,
                                               const torch::Tensor& centroids, const torch::Tensor& grouped) {
  torch::Tensor grouped_xyz = GroupFeatures(xyz.transpose(1, 2), grouped) - centroids.transpose(1, 2).unsqueeze(-1);
  if (options_.normalize_xyz) grouped_xyz = grouped_xyz / options_.radius;
  const torch::Tensor x =
      features.defined() ? torch::cat({grouped_xyz, GroupFeatures(features, grouped)}, 1) : grouped_xyz;
  return std::get<0>(mlp_(x).max(3));
}

FeaturePropagationImpl::FeaturePropagationImpl(int known_features, int skip_features, const std::vector<int>& widths) {
  mlp_ = register_module("mlp", SharedMlp2d(known_features + skip_features, widths));
}

torch::Tensor FeaturePropagationImpl::forward(const torch::Tensor& unknown_xyz, const torch::Tensor& known_xyz,
                                              const torch::Tensor& skip, const torch::Tensor& known_features) {
  const auto [idx, weight] = BatchThreeNearest(unknown_xyz, known_xyz);
  const torch::Tensor interpolated = (GroupFeatures(known_features, idx) * weight.unsqueeze(1)).sum(3);
  return mlp_(torch::cat({interpolated, skip}, 1).unsqueeze(-1)).squeeze(-1);
}

VotingModuleImpl::VotingModuleImpl(int feature_dim) : feature_dim_(feature_dim) {
  conv1_ = register_module("conv1", torch::nn::Conv1d(torch::nn::Conv1dOptions(feature_dim, feature_dim, 1)));
  conv2_ = register_module("conv2", torch::nn::Conv1d(torch::nn::Conv1dOptions(feature_dim, feature_dim, 1)));
  conv3_ = register_module("conv3", torch::nn::Conv1d(torch::nn::Conv1dOptions(feature_dim, 3 + feature_dim, 1)));
  bn1_ = register_module("bn1", torch::nn::BatchNorm1d(feature_dim));
  bn2_ = register_module("bn2", torch::nn::BatchNorm1d(feature_dim));
}

std::pair<torch::Tensor, torch::Tensor> VotingModuleImpl::forward(const torch::Tensor& seed_xyz,
                                                                  const torch::Tensor& seed_features) {
  torch::Tensor x = torch::relu(bn1_(conv1_(seed_features)));
  x = torch::relu(bn2_(conv2_(x)));
  x = conv3_(x);
  const torch::Tensor vote_xyz = seed_xyz + x.slice(1, 0, 3).transpose(1, 2);
  const torch::Tensor features = seed_features + x.slice(1, 3, 3 + feature_dim_);
  // The reference divides by the norm alone; the floor only keeps an all-zero vector finite.
  return {vote_xyz, features / features.norm(2, 1, true).clamp_min(1e-6)};
}

ProposalModuleImpl::ProposalModuleImpl(const VoteNetOptions& options)
    : num_heading_bins_(options.num_heading_bins), num_classes_(options.NumClasses()) {
  SetAbstractionOptions aggregation;
  aggregation.num_centroids = options.num_proposals;
  aggregation.radius = options.proposal_radius;
  aggregation.num_samples = options.proposal_num_samples;
  aggregation.mlp = options.proposal_mlp;
  aggregation.normalize_xyz = true;
  aggregation_ = register_module("aggregation", SetAbstraction(aggregation, options.SeedFeatureDim()));
  const int width = options.proposal_mlp.back();
  const int num_size_clusters = options.NumClasses();
  const int num_outputs = 2 + 3 + 2 * num_heading_bins_ + 4 * num_size_clusters + num_classes_;
  conv1_ = register_module("conv1", torch::nn::Conv1d(torch::nn::Conv1dOptions(width, width, 1)));
  conv2_ = register_module("conv2", torch::nn::Conv1d(torch::nn::Conv1dOptions(width, width, 1)));
  conv3_ = register_module("conv3", torch::nn::Conv1d(torch::nn::Conv1dOptions(width, num_outputs, 1)));
  bn1_ = register_module("bn1", torch::nn::BatchNorm1d(width));
  bn2_ = register_module("bn2", torch::nn::BatchNorm1d(width));
  std::vector<float> sizes;
  for (const auto& size : options.mean_sizes) sizes.insert(sizes.end(), size.begin(), size.end());
  mean_sizes_ = register_buffer("mean_sizes", torch::tensor(sizes).view({num_size_clusters, 3}));
}

void DecodeHeads(const torch::Tensor& net, const torch::Tensor& proposal_xyz, const torch::Tensor& mean_sizes,
                 int num_heading_bins, int num_classes, ProposalOutput* out) {
  const int64_t b = net.size(0), p = net.size(1), nh = num_heading_bins, ns = mean_sizes.size(0);
  int64_t at = 0;
  auto take = [&](int64_t width) {
    const torch::Tensor part = net.slice(2, at, at + width);
    at += width;
    return part;
  };
  out->objectness_logits = take(2);
  out->center = proposal_xyz + take(3);
  out->heading_scores = take(nh);
  out->heading_residuals_normalized = take(nh);
  out->heading_residuals = out->heading_residuals_normalized * (kPi / static_cast<double>(nh));
  out->size_scores = take(ns);
  out->size_residuals_normalized = take(3 * ns).reshape({b, p, ns, 3});
  out->size_residuals = out->size_residuals_normalized * mean_sizes.view({1, 1, ns, 3});
  out->semantic_scores = take(num_classes);
}

ProposalOutput ProposalModuleImpl::forward(const torch::Tensor& vote_xyz, const torch::Tensor& vote_features) {
  const SetAbstractionOutput clusters = aggregation_(vote_xyz, vote_features);
  ProposalOutput out;
  out.proposal_xyz = clusters.xyz;
  out.proposal_seed_indices = clusters.grouped;
  out.proposal_seed_mask = SeedMask(clusters.grouped);
  torch::Tensor x = torch::relu(bn1_(conv1_(clusters.features)));
  x = torch::relu(bn2_(conv2_(x)));
  out.proposal_features = x;
  DecodeHeads(conv3_(x).transpose(1, 2), clusters.xyz, mean_sizes_, num_heading_bins_, num_classes_, &out);
  return out;
}

void CheckVoteNetInput(const torch::Tensor& points, const VoteNetOptions& options) {
  if (!points.defined() || points.dim() != 3 || points.size(2) != kVoteNetInputColumns) {
    std::ostringstream message;
    message << "VoteNet input must be [batch, points, " << kVoteNetInputColumns << "] (x y z r g b h), got ";
    if (points.defined()) {
      message << points.sizes();
    } else {
      message << "an undefined tensor";
    }
    throw InputError(message.str());
  }
  if (points.scalar_type() != torch::kFloat) {
    throw InputError(std::string("VoteNet input must be float32, got ") + c10::toString(points.scalar_type()));
  }
  if (points.size(0) == 0 || points.size(1) == 0) throw InputError("VoteNet input is empty (no crops or no points)");
  if (points.size(1) < options.sa[0].num_centroids) {
    throw InputError("VoteNet input has " + std::to_string(points.size(1)) + " points per crop, fewer than the " +
                     std::to_string(options.sa[0].num_centroids) +
                     " centroids of the first layer: resample the crop with replacement");
  }
  if (!torch::isfinite(points).all().item<bool>()) throw InputError("VoteNet input has a NaN or infinite value");
}

VoteNetImpl::VoteNetImpl(const VoteNetOptions& options) : options_(options) {
  options_.Check();
  const int in_features = options_.use_color ? 4 : 1;
  sa1_ = register_module("sa1", SetAbstraction(options_.sa[0], in_features));
  sa2_ = register_module("sa2", SetAbstraction(options_.sa[1], sa1_->out_features()));
  sa3_ = register_module("sa3", SetAbstraction(options_.sa[2], sa2_->out_features()));
  sa4_ = register_module("sa4", SetAbstraction(options_.sa[3], sa3_->out_features()));
  fp1_ = register_module("fp1", FeaturePropagation(sa4_->out_features(), sa3_->out_features(), options_.fp1_mlp));
  fp2_ = register_module("fp2", FeaturePropagation(options_.fp1_mlp.back(), sa2_->out_features(), options_.fp2_mlp));
  voting_ = register_module("voting", VotingModule(options_.SeedFeatureDim()));
  proposal_ = register_module("proposal", ProposalModule(options_));
}

VoteNetOutput VoteNetImpl::forward(const torch::Tensor& points) {
  CheckVoteNetInput(points, options_);
  const torch::Tensor xyz = points.slice(2, 0, 3).contiguous();
  const torch::Tensor features =
      (options_.use_color ? points.slice(2, 3, 7) : points.slice(2, 6, 7)).transpose(1, 2).contiguous();
  VoteNetOutput out;
  {
    std::optional<torch::NoGradGuard> no_grad;
    if (backbone_frozen_) no_grad.emplace();
    const SetAbstractionOutput l1 = sa1_(xyz, features);
    const SetAbstractionOutput l2 = sa2_(l1.xyz, l1.features);
    const SetAbstractionOutput l3 = sa3_(l2.xyz, l2.features);
    const SetAbstractionOutput l4 = sa4_(l3.xyz, l3.features);
    const torch::Tensor f3 = fp1_(l3.xyz, l4.xyz, l3.features, l4.features);
    out.seed_xyz = l2.xyz;
    out.seed_features = fp2_(l2.xyz, l3.xyz, l2.features, f3);
    out.seed_indices = l1.indices.gather(1, l2.indices);
  }
  std::tie(out.vote_xyz, out.vote_features) = voting_(out.seed_xyz, out.seed_features);
  static_cast<ProposalOutput&>(out) = proposal_(out.vote_xyz, out.vote_features);
  return out;
}

void VoteNetImpl::FreezeBackbone() {
  backbone_frozen_ = true;
  for (torch::nn::Module* m : BackboneModules()) {
    for (torch::Tensor p : m->parameters()) p.set_requires_grad(false);
  }
  train(is_training());
}

std::vector<torch::Tensor> VoteNetImpl::TrainableParameters() const {
  if (!backbone_frozen_) return parameters();
  std::vector<torch::Tensor> trainable = voting_->parameters();
  for (const torch::Tensor& p : proposal_->parameters()) trainable.push_back(p);
  return trainable;
}

void VoteNetImpl::train(bool on) {
  torch::nn::Module::train(on);
  if (!backbone_frozen_) return;
  for (torch::nn::Module* m : BackboneModules()) m->eval();
}

std::vector<torch::nn::Module*> VoteNetImpl::BackboneModules() {
  return {sa1_.get(), sa2_.get(), sa3_.get(), sa4_.get(), fp1_.get(), fp2_.get()};
}

namespace {

// [B, dims...] of one float field of every crop; `transpose` swaps the two dims (point-major to [C, N]).
torch::Tensor StackFloats(std::vector<LeanVoteNetOutput>* crops, std::vector<float> LeanVoteNetOutput::*field,
                          const std::vector<int64_t>& dims, bool transpose) {
  std::vector<torch::Tensor> rows;
  for (LeanVoteNetOutput& crop : *crops) {
    const torch::Tensor t = torch::from_blob((crop.*field).data(), dims, torch::kFloat);
    rows.push_back(transpose ? t.t() : t);
  }
  return torch::stack(rows).contiguous();
}

// [B, dims...] int64 of one index field of every crop.
torch::Tensor StackIndices(std::vector<LeanVoteNetOutput>* crops, std::vector<int32_t> LeanVoteNetOutput::*field,
                           const std::vector<int64_t>& dims) {
  std::vector<torch::Tensor> rows;
  for (LeanVoteNetOutput& crop : *crops) rows.push_back(torch::from_blob((crop.*field).data(), dims, torch::kInt32));
  return torch::stack(rows).to(torch::kInt64);
}

}  // namespace

LeanVoteNet MakeLeanVoteNet(const VoteNet& net) { return LeanVoteNet(net->options(), torch_io::ModuleTensors(*net)); }

VoteNetOutput LeanForward(const LeanVoteNet& lean, const torch::Tensor& points, const torch::Tensor& mean_sizes) {
  const VoteNetOptions& options = lean.options();
  CheckVoteNetInput(points, options);
  const torch::Tensor input = points.to(torch::kCPU).contiguous();
  const int64_t b = input.size(0), n = input.size(1);
  const auto crop = [&](int64_t i) { return input.data_ptr<float>() + i * n * kVoteNetInputColumns; };
  // A crop that is a mirror image of the crop the previous one took its geometry from (a window's views, as
  // the detector batches them) takes it too.
  std::vector<size_t> source(static_cast<size_t>(b));
  for (size_t i = 0; i < source.size(); ++i) {
    const size_t previous = i == 0 ? 0 : source[i - 1];
    const bool mirrored = i > 0 && IsMirrorImage(crop(static_cast<int64_t>(previous)), crop(static_cast<int64_t>(i)),
                                                 static_cast<int>(n));
    source[i] = mirrored ? previous : i;
  }
  std::vector<LeanVoteNetGeometry> geometry(source.size());
  tbb::parallel_for(size_t{0}, source.size(), [&](size_t i) {
    if (source[i] == i) geometry[i] = lean.Geometry(crop(static_cast<int64_t>(i)), static_cast<int>(n));
  });
  std::vector<LeanVoteNetOutput> crops(source.size());
  tbb::parallel_for(size_t{0}, source.size(), [&](size_t i) {
    crops[i] = lean.Forward(crop(static_cast<int64_t>(i)), static_cast<int>(n), geometry[source[i]]);
  });
  const int64_t s = options.NumSeeds(), f = options.SeedFeatureDim(), p = options.num_proposals;
  const int64_t k = options.proposal_num_samples;
  VoteNetOutput out;
  out.seed_xyz = StackFloats(&crops, &LeanVoteNetOutput::seed_xyz, {s, 3}, false);
  out.seed_features = StackFloats(&crops, &LeanVoteNetOutput::seed_features, {s, f}, true);
  out.seed_indices = StackIndices(&crops, &LeanVoteNetOutput::seed_indices, {s});
  out.vote_xyz = StackFloats(&crops, &LeanVoteNetOutput::vote_xyz, {s, 3}, false);
  out.vote_features = StackFloats(&crops, &LeanVoteNetOutput::vote_features, {s, f}, true);
  out.proposal_xyz = StackFloats(&crops, &LeanVoteNetOutput::proposal_xyz, {p, 3}, false);
  out.proposal_seed_indices = StackIndices(&crops, &LeanVoteNetOutput::proposal_seed_indices, {p, k});
  out.proposal_seed_mask = SeedMask(out.proposal_seed_indices);
  out.proposal_features =
      StackFloats(&crops, &LeanVoteNetOutput::proposal_features, {p, options.proposal_mlp.back()}, true);
  const torch::Tensor heads = StackFloats(&crops, &LeanVoteNetOutput::heads, {p, lean.NumHeadOutputs()}, false);
  DecodeHeads(heads, out.proposal_xyz, mean_sizes.to(torch::kCPU), options.num_heading_bins, options.NumClasses(),
              &out);
  return out;
}

}  // namespace smnet::detect
