#include "server/detect/votenet_decode.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace smnet::detect {

std::vector<Detection> DecodeProposals(const VoteNetOutput& output, const torch::Tensor& mean_sizes, int64_t b,
                                       DescriptorSource source) {
  torch::NoGradGuard no_grad;
  const int64_t batch = output.center.size(0);
  SMNET_CHECK(b >= 0 && b < batch);
  const int64_t num_proposals = output.center.size(1);
  const int64_t num_bins = output.heading_scores.size(2);
  const torch::Device cpu(torch::kCPU);

  const torch::Tensor center = output.center[b].to(cpu, torch::kDouble).contiguous();
  const torch::Tensor objectness = torch::softmax(output.objectness_logits[b], 1).select(1, 1).to(cpu, torch::kDouble).contiguous();
  const torch::Tensor heading_bin = output.heading_scores[b].argmax(1);
  const torch::Tensor heading_residual =
      output.heading_residuals[b].gather(1, heading_bin.unsqueeze(1)).squeeze(1).to(cpu, torch::kDouble).contiguous();
  const torch::Tensor size_cluster = output.size_scores[b].argmax(1);
  const torch::Tensor size = (output.size_residuals[b].gather(1, size_cluster.view({-1, 1, 1}).expand({-1, 1, 3})).squeeze(1) +
                              mean_sizes.index_select(0, size_cluster))
                                 .to(cpu, torch::kDouble)
                                 .contiguous();
  const torch::Tensor class_probabilities = torch::softmax(output.semantic_scores[b], 1).to(cpu, torch::kFloat).contiguous();
  const torch::Tensor heading_bin_cpu = heading_bin.to(cpu).contiguous();

  torch::Tensor descriptors;
  if (source == DescriptorSource::kSeeds) {
    // Gather each proposal's grouped seeds' features and average the distinct ones.
    const torch::Tensor features = output.seed_features[b];  // [F, S]
    const torch::Tensor indices = output.proposal_seed_indices[b];  // [P, K]
    const torch::Tensor mask = output.proposal_seed_mask[b].to(features.scalar_type());  // [P, K]
    const torch::Tensor grouped = features.index_select(1, indices.reshape({-1})).view({features.size(0), num_proposals, -1});
    descriptors = ((grouped * mask.unsqueeze(0)).sum(2) / mask.sum(1).clamp_min(1.0).unsqueeze(0)).t();
  } else if (source == DescriptorSource::kProposal) {
    descriptors = output.proposal_features[b].t();
  }
  if (descriptors.defined()) descriptors = descriptors.to(cpu, torch::kFloat).contiguous();

  const double* c = center.data_ptr<double>();
  const double* s = size.data_ptr<double>();
  const double* o = objectness.data_ptr<double>();
  const double* r = heading_residual.data_ptr<double>();
  const int64_t* bins = heading_bin_cpu.data_ptr<int64_t>();
  const float* probabilities = class_probabilities.data_ptr<float>();
  const int64_t num_classes = class_probabilities.size(1);
  std::vector<Detection> detections(static_cast<size_t>(num_proposals));
  for (int64_t p = 0; p < num_proposals; ++p) {
    Detection& d = detections[static_cast<size_t>(p)];
    d.box.center = Eigen::Vector3d(c[3 * p], c[3 * p + 1], c[3 * p + 2]);
    // A negative residual may undercut the cluster's mean size; keep boxes valid with a 1 cm floor.
    d.box.size = Eigen::Vector3d(std::max(s[3 * p], 0.01), std::max(s[3 * p + 1], 0.01), std::max(s[3 * p + 2], 0.01));
    d.box.yaw = HeadingBinToAngle(static_cast<int>(bins[p]), r[p], static_cast<int>(num_bins));
    d.score = o[p];
    d.class_probabilities.assign(probabilities + p * num_classes, probabilities + (p + 1) * num_classes);
    d.label = static_cast<int>(std::max_element(d.class_probabilities.begin(), d.class_probabilities.end()) -
                               d.class_probabilities.begin());
    if (descriptors.defined()) {
      const int64_t dim = descriptors.size(1);
      const float* row = descriptors.data_ptr<float>() + p * dim;
      d.descriptor.assign(row, row + dim);
    }
  }
  return detections;
}

}  // namespace smnet::detect
