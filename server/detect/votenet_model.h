// VoteNet (Qi et al., ICCV 2019) on a PointNet++ backbone, in LibTorch, for any device LibTorch has.
//
// Frames and units: points are in metres in a crop frame with z up (the crop's own origin); the input of
// every point is x y z r g b h, with rgb in [0, 1] and h its height above the floor in metres. Features
// are laid out [batch, channels, points] as in the reference code, positions [batch, points, 3].
// Sampling and grouping indices come from server/detect/pointnet_ops.h on the CPU (no gradient flows
// through an index); every gather and interpolation is a torch op, so autograd covers the whole network.
#pragma once

#include <array>
#include <vector>

#include <torch/torch.h>

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::detect {

// Columns of one input point: x y z (metres), r g b (0..1), height above the floor (metres).
constexpr int kVoteNetInputColumns = 7;

// One PointNet++ set-abstraction layer.
struct SetAbstractionOptions {
  // Centroids picked by furthest point sampling.
  int num_centroids = 1024;
  // Ball-query radius around each centroid, metres.
  double radius = 0.2;
  // Neighbours grouped per centroid.
  int num_samples = 32;
  // Output channels of each 1x1 convolution of the shared MLP.
  std::vector<int> mlp = {32, 32, 64};
  // Divide the neighbours' offsets to their centroid by the radius (the reference does).
  bool normalize_xyz = true;

  void Check() const;
};

// Sizes of the network. The in-class defaults are the CPU preset (see Cpu()); Reference() is VoteNet's.
struct VoteNetOptions {
  // Feed rgb to the backbone; without it only the height above the floor is a point feature.
  bool use_color = true;
  // The four set-abstraction layers; the seeds are the centroids of the second.
  std::array<SetAbstractionOptions, 4> sa = {{
      {1024, 0.2, 64, {32, 32, 64}, true},
      {512, 0.4, 32, {64, 64, 128}, true},
      {256, 0.8, 16, {64, 64, 128}, true},
      {128, 1.2, 16, {64, 64, 128}, true},
  }};
  // Output channels of the feature-propagation MLPs (sa4 -> sa3, then sa3 -> sa2); the last width of
  // fp2_mlp is the seed feature (descriptor) dimension, 256 as in the paper.
  std::vector<int> fp1_mlp = {256, 256};
  std::vector<int> fp2_mlp = {256, 256};
  // Vote clustering: proposals picked by furthest point sampling over the votes, and their grouping.
  int num_proposals = 128;
  double proposal_radius = 0.3;  // metres
  int proposal_num_samples = 16;
  std::vector<int> proposal_mlp = {128, 128, 128};
  // Heading bins over [0, 2 pi).
  int num_heading_bins = 12;
  // Mean full size (x, y, z, metres) of each semantic class; one size cluster per class, so its length
  // is the number of classes. The default, a 1 m cube for each of the 15 classes of
  // configs/categories.yaml, is what a trainer replaces with the train split's means.
  std::vector<std::array<double, 3>> mean_sizes = std::vector<std::array<double, 3>>(15, {1.0, 1.0, 1.0});

  int NumClasses() const { return static_cast<int>(mean_sizes.size()); }
  // Channels of the seed features and of the descriptors built from them.
  int SeedFeatureDim() const { return fp2_mlp.back(); }
  int NumSeeds() const { return sa[1].num_centroids; }

  // The CPU preset (the in-class defaults): VoteNet's radii, sample counts and 256-d seed features (the
  // paper's descriptor) with half its centroids (1024/512/256/128, 128 proposals) and half its SA widths,
  // which cuts eval and training time about fourfold on 2 cores.
  static VoteNetOptions Cpu();
  // VoteNet's sizes: SA 2048/1024/512/256 centroids, radii 0.2/0.4/0.8/1.2 m, 64/32/16/16 samples,
  // 1024 seeds of 256 channels, 256 proposals.
  static VoteNetOptions Reference();

  void Check() const;
};

// Reads a detector model section. A `preset` key (cpu or reference) first resets every field to that
// preset; then `use_color`, `sa1`..`sa4` (mappings of num_centroids, radius, num_samples, mlp,
// normalize_xyz), `fp1_mlp`, `fp2_mlp`, `num_proposals`, `proposal_radius`, `proposal_num_samples`,
// `proposal_mlp`, `num_heading_bins` and `mean_sizes` (a flat list x y z x y z ..., metres) override it.
void ReadOptions(const OptionsNode& node, VoteNetOptions* options);

// Heading bin of `angle` (radians, any value) and the residual from the bin's centre, as VoteNet's
// angle2class: bin b covers [b - 1/2, b + 1/2) * 2 pi / num_bins.
void AngleToHeadingBin(double angle, int num_bins, int* bin, double* residual);
// The angle of bin `bin` plus `residual` radians, wrapped to [-pi, pi).
double HeadingBinToAngle(int bin, double residual, int num_bins);

// Shared MLP of 1x1 convolutions (no bias), batch norm and ReLU over [B, C, M, K].
class SharedMlp2dImpl : public torch::nn::Module {
 public:
  SharedMlp2dImpl(int in_channels, const std::vector<int>& widths);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Sequential layers_;
};
TORCH_MODULE(SharedMlp2d);

// Result of a set-abstraction layer.
struct SetAbstractionOutput {
  torch::Tensor xyz;       // [B, M, 3] centroids, metres
  torch::Tensor features;  // [B, C', M]
  torch::Tensor indices;   // [B, M] int64 indices of the centroids into the layer's input points
  torch::Tensor grouped;   // [B, M, K] int64 indices of each centroid's neighbours into the input points
};

// Furthest point sampling, ball query, grouping of neighbours' offsets (and features), shared MLP, max pool.
class SetAbstractionImpl : public torch::nn::Module {
 public:
  SetAbstractionImpl(const SetAbstractionOptions& options, int in_features);
  // xyz [B, N, 3]; features [B, C, N] with C = in_features (undefined when in_features is 0).
  SetAbstractionOutput forward(const torch::Tensor& xyz, const torch::Tensor& features);
  int out_features() const { return options_.mlp.back(); }

 private:
  // Grouped offsets and features of `grouped` [B, M, K] around `centroids` [B, M, 3], MLP, max pool.
  torch::Tensor GroupAndPool(const torch::Tensor& xyz, const torch::Tensor& features, const torch::Tensor& centroids,
                             const torch::Tensor& grouped);

  SetAbstractionOptions options_;
  int in_features_;
  SharedMlp2d mlp_{nullptr};
};
TORCH_MODULE(SetAbstraction);

// Interpolates the features of `known` points to `unknown` ones by inverse distance over their three
// nearest, concatenates the unknown points' own (skip) features and applies a shared MLP.
class FeaturePropagationImpl : public torch::nn::Module {
 public:
  FeaturePropagationImpl(int known_features, int skip_features, const std::vector<int>& widths);
  // unknown_xyz [B, n, 3], known_xyz [B, m, 3] (m >= 3), skip [B, C1, n], known_features [B, C2, m];
  // returns [B, widths.back(), n].
  torch::Tensor forward(const torch::Tensor& unknown_xyz, const torch::Tensor& known_xyz,
                        const torch::Tensor& skip, const torch::Tensor& known_features);

 private:
  SharedMlp2d mlp_{nullptr};
};
TORCH_MODULE(FeaturePropagation);

// Each seed votes for its object's centre: an xyz offset and a feature residual (vote factor 1); vote
// features are L2-normalised over channels as in the reference.
class VotingModuleImpl : public torch::nn::Module {
 public:
  explicit VotingModuleImpl(int feature_dim);
  // seed_xyz [B, S, 3], seed_features [B, F, S] -> vote xyz [B, S, 3] and vote features [B, F, S].
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& seed_xyz, const torch::Tensor& seed_features);

 private:
  int feature_dim_;
  torch::nn::Conv1d conv1_{nullptr}, conv2_{nullptr}, conv3_{nullptr};
  torch::nn::BatchNorm1d bn1_{nullptr}, bn2_{nullptr};
};
TORCH_MODULE(VotingModule);

// What ProposalModule computes: vote clusters and the heads' outputs (decoded as the reference does).
struct ProposalOutput {
  torch::Tensor proposal_xyz;  // [B, P, 3] vote cluster centres (FPS over the votes), metres
  // [B, P, K] int64 indices of the votes grouped into each proposal; with vote factor 1 they index the
  // seeds too. Ball query pads a cluster of fewer than K votes with its first one, so an index may
  // repeat; proposal_seed_mask [B, P, K] is true exactly once for each distinct index.
  torch::Tensor proposal_seed_indices;
  torch::Tensor proposal_seed_mask;
  torch::Tensor proposal_features;  // [B, proposal_mlp.back(), P] (the appendix's other descriptor)
  torch::Tensor center;             // [B, P, 3] predicted box centres, metres
  torch::Tensor objectness_logits;  // [B, P, 2] (not object, object)
  torch::Tensor heading_scores;     // [B, P, NH]
  torch::Tensor heading_residuals_normalized;  // [B, P, NH] in units of pi / NH
  torch::Tensor heading_residuals;             // [B, P, NH] radians
  torch::Tensor size_scores;                   // [B, P, NS]
  torch::Tensor size_residuals_normalized;     // [B, P, NS, 3] in units of the cluster's mean size
  torch::Tensor size_residuals;                // [B, P, NS, 3] metres
  torch::Tensor semantic_scores;               // [B, P, NC]
};

// Vote clustering (FPS over votes, ball query over votes), a PointNet over each cluster and the heads.
class ProposalModuleImpl : public torch::nn::Module {
 public:
  explicit ProposalModuleImpl(const VoteNetOptions& options);
  // vote_xyz [B, S, 3], vote_features [B, F, S].
  ProposalOutput forward(const torch::Tensor& vote_xyz, const torch::Tensor& vote_features);
  // [NS, 3] mean size of each size cluster, metres (a buffer, saved with the parameters).
  const torch::Tensor& mean_sizes() const { return mean_sizes_; }

 private:
  int num_heading_bins_;
  int num_classes_;
  SetAbstraction aggregation_{nullptr};
  torch::nn::Conv1d conv1_{nullptr}, conv2_{nullptr}, conv3_{nullptr};
  torch::nn::BatchNorm1d bn1_{nullptr}, bn2_{nullptr};
  torch::Tensor mean_sizes_;
};
TORCH_MODULE(ProposalModule);

// Everything VoteNet computes for a batch of crops: the backbone's seeds and votes, then the proposals.
struct VoteNetOutput : ProposalOutput {
  torch::Tensor seed_xyz;       // [B, S, 3] metres
  torch::Tensor seed_features;  // [B, F, S] the PointNet++ features that descriptors average
  torch::Tensor seed_indices;   // [B, S] int64 indices of the seeds into the input points
  torch::Tensor vote_xyz;       // [B, S, 3] metres
  torch::Tensor vote_features;  // [B, F, S] unit L2 norm over channels
};

// The whole detector. Parameters and the mean-size buffer live on one device (module->to(device));
// forward runs on the input's device, computing sampling and grouping indices on the CPU.
class VoteNetImpl : public torch::nn::Module {
 public:
  explicit VoteNetImpl(const VoteNetOptions& options);
  // points [B, N, 7] float32 (x y z r g b h, see kVoteNetInputColumns) with N >= sa[0].num_centroids
  // (resample smaller crops with replacement). Throws InputError for a wrong shape or dtype, too few
  // points, or a non-finite value.
  VoteNetOutput forward(const torch::Tensor& points);

  const VoteNetOptions& options() const { return options_; }
  // [NS, 3] mean size of each size cluster, metres.
  const torch::Tensor& mean_sizes() const { return proposal_->mean_sizes(); }

 private:
  VoteNetOptions options_;
  SetAbstraction sa1_{nullptr}, sa2_{nullptr}, sa3_{nullptr}, sa4_{nullptr};
  FeaturePropagation fp1_{nullptr}, fp2_{nullptr};
  VotingModule voting_{nullptr};
  ProposalModule proposal_{nullptr};
};
TORCH_MODULE(VoteNet);

}  // namespace smnet::detect
