// The couplings of the optimal-transport matchers (matcher_nets.h) for inference without LibTorch: the
// projection, the inner-product scores and 3D-SMNet's attention dustbins on the fused dense kernels of
// server/detect/dense_kernels.h, the pairs' attention MLP run block by block so that its activations stay
// in cache. What MatcherNetImpl::Score computes, to float rounding; the Sinkhorn that follows is
// optimal_transport.h's.
//
// Shapes: descriptors of map A [m][D] and of map B [n][D], row-major float.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "server/detect/dense_kernels.h"
#include "server/match/matcher_net_options.h"

namespace smnet::match {

class LeanMatcherNet {
 public:
  // What the optimal transport runs on (MatcherNetImpl::Couplings), in double for the Sinkhorn.
  struct Couplings {
    Eigen::MatrixXd scores;     // [m, n]
    Eigen::VectorXd dustbin_a;  // [m]
    Eigen::VectorXd dustbin_b;  // [n]
    double corner = 0.0;
  };

  // Builds the layers from MatcherNetImpl's parameters by name ("projection.weight", "attention.0.weight",
  // "dustbin.4.bias", "dustbin_score"). Throws InputError naming a missing tensor or one of the wrong size.
  LeanMatcherNet(const MatcherNetOptions& options, const detect::NamedTensors& tensors);

  const MatcherNetOptions& options() const { return options_; }

  // descriptors_a [m][D], descriptors_b [n][D]; m or n may be 0.
  Couplings Score(const float* descriptors_a, int m, const float* descriptors_b, int n) const;

 private:
  // [z^A; z^B]: per object, the dustbin MLP over [h_i; a_i], a_i the attention-weighted mean of the other
  // map's h; h [m + n][projection_.out_width].
  Eigen::VectorXd AttentionDustbins(const std::vector<float>& h, int m, int n) const;

  MatcherNetOptions options_;
  detect::DenseLayer projection_;
  // The attention MLP's first layer split into its h_i and h_j halves (bias on the first), then the rest.
  detect::DenseLayer attention_own_, attention_other_;
  std::vector<detect::DenseLayer> attention_rest_;
  std::vector<detect::DenseLayer> dustbin_;
  double dustbin_score_ = 0.0;
};

}  // namespace smnet::match
