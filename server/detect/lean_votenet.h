// VoteNet's forward pass for inference on the CPU without LibTorch: batch norm folded into each 1x1
// convolution, the shared MLPs and their max pools fused (dense_kernels.h), the project's own sampling and
// grouping (pointnet_ops.h). It computes what VoteNetImpl::forward computes in eval mode, for one crop.
//
// Frames and units: as votenet_model.h, points in metres in the crop frame, z up; one crop's input is
// points[n][7] (x y z r g b h). Every output array is row-major, point-major.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "server/detect/dense_kernels.h"
#include "server/detect/votenet_options.h"

namespace smnet::detect {

// One crop's outputs; S seeds of F channels, P proposals, K votes grouped per proposal.
struct LeanVoteNetOutput {
  std::vector<float> seed_xyz;                 // [S][3] metres
  std::vector<float> seed_features;            // [S][F]
  std::vector<int32_t> seed_indices;           // [S] into the input points
  std::vector<float> vote_xyz;                 // [S][3] metres
  std::vector<float> vote_features;            // [S][F], unit L2 norm
  std::vector<float> proposal_xyz;             // [P][3] vote cluster centres, metres
  std::vector<int32_t> proposal_seed_indices;  // [P][K] into the votes (and seeds)
  std::vector<float> proposal_features;        // [P][proposal_mlp.back()]
  std::vector<float> heads;                    // [P][NumHeadOutputs()] the last convolution's raw outputs
};

class LeanVoteNet {
 public:
  // Builds the layers from VoteNet's parameters and buffers by their module names ("sa1.mlp.layers.0.weight",
  // "voting.bn1.running_mean", ...), as VoteNetImpl::named_parameters() and named_buffers() name them.
  // Throws InputError naming a missing tensor or one whose shape does not fit `options`.
  LeanVoteNet(const VoteNetOptions& options, const NamedTensors& tensors);

  const VoteNetOptions& options() const { return options_; }
  // Outputs of the heads per proposal: objectness 2, centre 3, heading 2 NH, size 4 NS, classes NC.
  int NumHeadOutputs() const;

  // One crop: points[n][7] with n >= options.sa[0].num_centroids and every value finite (the caller checks).
  // Single-threaded except for the ball queries, which use TBB; crops may run in parallel.
  LeanVoteNetOutput Forward(const float* points, int n) const;

 private:
  struct SetAbstraction {
    SetAbstractionOptions options;
    std::vector<DenseLayer> mlp;
  };
  // Centroids (FPS), their grouped neighbours (ball query) and the pooled MLP of offsets and features.
  struct SetAbstractionResult {
    std::vector<int32_t> indices;  // [M] into the input points
    std::vector<float> xyz;        // [M][3]
    std::vector<int32_t> grouped;  // [M][K]
    std::vector<float> features;   // [M][mlp.back().out_width]
  };
  SetAbstractionResult RunSetAbstraction(const SetAbstraction& sa, const float* xyz, int n, const float* features,
                                         int feature_width) const;
  // Interpolates known features to the unknown points, appends the skip features, applies the MLP.
  std::vector<float> RunFeaturePropagation(const std::vector<DenseLayer>& mlp, const float* unknown_xyz, int n,
                                           const float* known_xyz, int m, const float* skip, int skip_width,
                                           const float* known, int known_width) const;

  VoteNetOptions options_;
  std::vector<SetAbstraction> sa_;
  std::vector<DenseLayer> fp1_, fp2_;
  std::vector<DenseLayer> voting_;
  SetAbstraction aggregation_;
  std::vector<DenseLayer> proposal_;
};

}  // namespace smnet::detect
