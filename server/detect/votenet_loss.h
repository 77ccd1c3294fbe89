// VoteNet's training losses (the reference's loss_helper.py) for a batch of crops, in the crop frame of
// votenet_model.h (metres, z up).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "common/box3.h"
#include "server/detect/votenet_loss_options.h"
#include "server/detect/votenet_model.h"

namespace smnet::detect {

// Ground truth of a batch, boxes padded to the batch's largest count K (K >= 1), on the model's device.
struct VoteNetTargets {
  torch::Tensor box_center;  // [B, K, 3] float, metres
  torch::Tensor box_size;    // [B, K, 3] float, full extents along the box's axes, metres
  torch::Tensor box_yaw;     // [B, K] float, radians about +z
  torch::Tensor box_class;   // [B, K] int64 semantic class (= size cluster)
  torch::Tensor box_mask;    // [B, K] float, 1 for a box, 0 for padding
  // [B, N] int64: for each input point the index of the box it belongs to, or -1. A seed on box k
  // votes for box_center[k]: its vote target is the offset from the point to that centre.
  torch::Tensor point_instance;
};

// Labels of one crop, as a trainer builds them.
struct CropLabels {
  std::vector<Box3> boxes;        // crop frame
  std::vector<int> classes;       // one per box
  std::vector<int32_t> point_instance;  // one per input point: index into `boxes`, or -1
};

// Packs crops into padded tensors on `device`. Throws InputError when a crop's class and box counts
// differ, a point's instance is out of range, or the crops have different point counts.
VoteNetTargets MakeVoteNetTargets(const std::vector<CropLabels>& crops, const torch::Device& device);

// Each term is a scalar tensor; all but the statistics carry gradients.
struct VoteNetLosses {
  torch::Tensor vote;              // L1 between votes and their object's centre, seeds on objects only
  torch::Tensor objectness;        // weighted cross-entropy over supervised proposals
  torch::Tensor center;            // chamfer: positive proposals to boxes + boxes to proposals, squared metres
  torch::Tensor heading_class;     // cross-entropy, positive proposals
  torch::Tensor heading_residual;  // smooth L1 in units of pi / NH, positive proposals
  torch::Tensor size_class;        // cross-entropy, positive proposals
  torch::Tensor size_residual;     // smooth L1 normalised by the cluster's mean size, positive proposals
  torch::Tensor semantic;          // cross-entropy, positive proposals
  torch::Tensor box;               // weighted sum of the centre, heading and size terms
  torch::Tensor total;             // what the optimiser minimises
  // Statistics (no gradient): share of positive proposals and objectness accuracy over supervised ones.
  torch::Tensor positive_ratio;
  torch::Tensor objectness_accuracy;

  // The names of the fields above in order, and (name, value) of each, for a CSV row.
  static const std::vector<std::string>& Names();
  std::vector<std::pair<std::string, double>> Values() const;
};

// The losses of `output` (from VoteNet on the crops `targets` describe). `mean_sizes` [NS, 3] are the
// model's clusters (VoteNet::mean_sizes()). Throws InputError when the targets do not fit the output.
VoteNetLosses ComputeVoteNetLoss(const VoteNetOutput& output, const VoteNetTargets& targets,
                                 const torch::Tensor& mean_sizes, const VoteNetLossOptions& options = {});

}  // namespace smnet::detect
