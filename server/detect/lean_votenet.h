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

// What a crop's four set abstractions and two feature propagations take from its point positions alone:
// the sampled centroids, their grouped neighbours and the interpolation's three nearest known points with
// their weights. Every distance of a crop mirrored in x or y is its original's to the last bit, so a
// mirrored view reuses its original's geometry (IsMirrorImage) and only the MLPs run again.
struct LeanVoteNetGeometry {
  std::vector<std::vector<int32_t>> centroids;    // per set abstraction: [M] into its input points
  std::vector<std::vector<int32_t>> grouped;      // per set abstraction: [M][K] into its input points
  std::vector<int32_t> fp1_nearest, fp2_nearest;  // [sa3 centroids][3] into sa4's, [seeds][3] into sa3's
  std::vector<float> fp1_weights, fp2_weights;    // the same shapes, each row summing to 1
};

// Whether crop `b` is crop `a` (both points[n][7]) with its x column, its y column or both negated, each
// for every row alike, and every other column equal: then their geometries are equal.
bool IsMirrorImage(const float* a, const float* b, int n);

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
  LeanVoteNetOutput Forward(const float* points, int n) const { return Forward(points, n, Geometry(points, n)); }
  // The same from the crop's geometry, computed by Geometry on it or on a crop it is a mirror image of.
  LeanVoteNetOutput Forward(const float* points, int n, const LeanVoteNetGeometry& geometry) const;
  // The sampling, grouping and interpolation of one crop (points as Forward's): on the CPU preset about a
  // third of Forward's time (detector_bench BM_MirroredViews).
  LeanVoteNetGeometry Geometry(const float* points, int n) const;

 private:
  struct SetAbstraction {
    SetAbstractionOptions options;
    std::vector<DenseLayer> mlp;
  };
  // A set abstraction's centroids (`indices` into its input points) and their grouped neighbours.
  struct Grouping {
    const std::vector<int32_t>& indices;  // [M]
    const std::vector<int32_t>& grouped;  // [M][K]
  };
  // The centroids' positions and the pooled MLP of the neighbours' offsets and features.
  struct SetAbstractionResult {
    std::vector<float> xyz;       // [M][3]
    std::vector<float> features;  // [M][mlp.back().out_width]
  };
  SetAbstractionResult RunSetAbstraction(const SetAbstraction& sa, const Grouping& grouping, const float* xyz,
                                         const float* features, int feature_width) const;
  // Interpolates known features to the n unknown points with the given three nearest and weights, appends
  // the skip features, applies the MLP.
  std::vector<float> RunFeaturePropagation(const std::vector<DenseLayer>& mlp, int n, const int32_t* nearest,
                                           const float* weights, const float* skip, int skip_width, const float* known,
                                           int known_width) const;

  VoteNetOptions options_;
  std::vector<SetAbstraction> sa_;
  std::vector<DenseLayer> fp1_, fp2_;
  std::vector<DenseLayer> voting_;
  SetAbstraction aggregation_;
  std::vector<DenseLayer> proposal_;
};

}  // namespace smnet::detect
