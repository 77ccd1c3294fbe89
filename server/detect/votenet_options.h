// Sizes of VoteNet (votenet_model.h) and its heading-bin encoding, torch-free so that configuration
// code and the trainer's interface read them without LibTorch.
#pragma once

#include <array>
#include <vector>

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

}  // namespace smnet::detect
