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

#include "server/detect/lean_votenet.h"
#include "server/detect/votenet_options.h"

namespace smnet::detect {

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

// Splits the heads' raw outputs net [B, P, outputs] of proposals at proposal_xyz [B, P, 3] into
// `out`'s centre, objectness, heading, size and semantic fields, as the reference decodes them.
void DecodeHeads(const torch::Tensor& net, const torch::Tensor& proposal_xyz, const torch::Tensor& mean_sizes,
                 int num_heading_bins, int num_classes, ProposalOutput* out);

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

  // Fixes the backbone (sa1-sa4, fp1, fp2: what computes the seed features, which are the matchers'
  // descriptors) for fine-tuning the voting and proposal modules: its parameters take no gradient, its
  // batch norms stay in eval mode and forward runs it without autograd. Not saved with the model.
  void FreezeBackbone();
  // The parameters an optimiser should update: all of them, or those of voting and proposal when frozen.
  std::vector<torch::Tensor> TrainableParameters() const;
  void train(bool on = true) override;

 private:
  std::vector<torch::nn::Module*> BackboneModules();

  VoteNetOptions options_;
  bool backbone_frozen_ = false;
  SetAbstraction sa1_{nullptr}, sa2_{nullptr}, sa3_{nullptr}, sa4_{nullptr};
  FeaturePropagation fp1_{nullptr}, fp2_{nullptr};
  VotingModule voting_{nullptr};
  ProposalModule proposal_{nullptr};
};
TORCH_MODULE(VoteNet);

// Throws InputError unless points is a float32 [B, N, 7] tensor with B, N > 0, N >= the first layer's
// centroids and every value finite.
void CheckVoteNetInput(const torch::Tensor& points, const VoteNetOptions& options);

// The lean CPU engine (lean_votenet.h) with `net`'s weights, batch norm folded in.
LeanVoteNet MakeLeanVoteNet(const VoteNet& net);
// What net->forward(points) computes in eval mode, from the lean engine: crops in parallel on TBB's
// threads, results on the CPU, a crop that mirrors the one before it (IsMirrorImage) reusing its sampling
// and grouping. mean_sizes [NS, 3] as VoteNet::mean_sizes(). Throws as CheckVoteNetInput.
VoteNetOutput LeanForward(const LeanVoteNet& lean, const torch::Tensor& points, const torch::Tensor& mean_sizes);

}  // namespace smnet::detect
