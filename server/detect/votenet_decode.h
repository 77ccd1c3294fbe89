// Turns VoteNet's raw outputs into oriented boxes with scores, class probabilities and descriptors, as
// the reference's parse_predictions does before its threshold and NMS (applied by the caller).
#pragma once

#include <vector>

#include <torch/torch.h>

#include "server/detect/detection.h"
#include "server/detect/votenet_model.h"

namespace smnet::detect {

// Which feature becomes a detection's descriptor (paper 4.1 uses the seeds; its appendix compares both).
enum class DescriptorSource {
  kSeeds,     // mean seed_features [F] over the distinct seeds whose votes formed the proposal
  kProposal,  // the proposal-layer feature [proposal_mlp.back()]
  kNone,      // no descriptor
};

// Every proposal of crop `b` of `output`, in the crop frame (metres, z up): box from the argmax heading
// bin and size cluster plus their residuals, score = objectness probability, label = argmax class.
// `mean_sizes` [NS, 3] as VoteNet::mean_sizes(). Runs on the output's device; returns CPU values.
std::vector<Detection> DecodeProposals(const VoteNetOutput& output, const torch::Tensor& mean_sizes, int64_t b,
                                       DescriptorSource source);

}  // namespace smnet::detect
