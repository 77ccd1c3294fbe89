// Sizes of the optimal-transport matcher networks (matcher_nets.h), torch-free.
#pragma once

#include <string>
#include <vector>

namespace smnet::match {

struct MatcherNetOptions {
  // "sinkhorn" (one learned dustbin score, SuperGlue) or "smnet" (3D-SMNet's attention dustbins).
  std::string kind = "smnet";
  // Length of the detector's descriptors and of the projected matching descriptors h.
  int descriptor_dim = 256;
  int projection_dim = 256;
  // Widths of the attention MLP over [h_i; h_j] and of the dustbin MLP over [h_i; a_i] (paper: 256, 64, 1;
  // ReLU between layers); each must end in 1.
  std::vector<int> attention_mlp = {256, 64, 1};
  std::vector<int> dustbin_mlp = {256, 64, 1};
  // Sinkhorn iterations (paper: 100) and the initial learned dustbin score(s).
  int sinkhorn_iterations = 100;
  double initial_dustbin = 1.0;

  void Check() const;
};

}  // namespace smnet::match
