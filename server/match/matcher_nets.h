// The learned matchers of paper section 4.2 in LibTorch: a linear projection of the detector's descriptors,
// inner-product scores, dustbin scores (one learned value for "Sinkhorn", per object from attention for
// 3D-SMNet), log-domain Sinkhorn with SuperGlue's dustbin marginals, the negative log-likelihood of
// equation 1; optimal_transport.h holds the inference Sinkhorn and the decoding. Torch-including: the trainer and the matcher adapter
// include it, nothing else.
//
// Shapes: one episode at a time; descriptors [m, D] of map A and [n, D] of map B (float32, any device).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <torch/torch.h>

#include "server/match/lean_matcher_net.h"
#include "server/match/matcher_net_options.h"

namespace smnet::match {

// Log-domain Sinkhorn over the score matrix `scores` [m, n] bordered by the dustbin column `dustbin_a` [m]
// (each A object's score for having no match), the dustbin row `dustbin_b` [n] and the corner scalar
// `corner`, with SuperGlue's marginals: each object has mass 1, the dustbin of A has mass n and that of B
// mass m. Returns log P [m + 1, n + 1], P's real rows and columns summing to 1 after enough iterations.
torch::Tensor LogOptimalTransport(const torch::Tensor& scores, const torch::Tensor& dustbin_a,
                                  const torch::Tensor& dustbin_b, const torch::Tensor& corner, int iterations);

// Equation 1, averaged over its terms: -mean of log P over the true pairs (i, j), the unmatched A objects
// (i, n) and the unmatched B objects (m, j). `log_p` [m + 1, n + 1]; at least one term.
torch::Tensor MatchingLoss(const torch::Tensor& log_p, const std::vector<std::pair<int, int>>& pairs,
                           const std::vector<int>& unmatched_a, const std::vector<int>& unmatched_b);

class MatcherNetImpl : public torch::nn::Module {
 public:
  explicit MatcherNetImpl(const MatcherNetOptions& options);

  // What the optimal transport runs on.
  struct Couplings {
    torch::Tensor scores;     // [m, n] inner products of the projected descriptors
    torch::Tensor dustbin_a;  // [m] each A object's score for having no match
    torch::Tensor dustbin_b;  // [n]
    torch::Tensor corner;     // scalar, the dustbin-to-dustbin score
  };
  // descriptors_a [m, D], descriptors_b [n, D]; m or n may be 0.
  Couplings Score(const torch::Tensor& descriptors_a, const torch::Tensor& descriptors_b);

  struct Output {
    torch::Tensor scores;  // [m, n] as Couplings::scores
    torch::Tensor log_p;   // [m + 1, n + 1] log assignment probabilities with the dustbins
  };
  // Score, then the differentiable LibTorch Sinkhorn.
  Output forward(const torch::Tensor& descriptors_a, const torch::Tensor& descriptors_b);
  const MatcherNetOptions& options() const { return options_; }

 private:
  // [z^A; z^B] [m + n] for the projected descriptors h = [h^A; h^B] [m + n, d] of A's m and B's n objects:
  // per object, the dustbin MLP over [h_i; a_i] with a_i the attention-weighted mean of the other map's h.
  torch::Tensor AttentionDustbins(const torch::Tensor& h, int64_t m);

  MatcherNetOptions options_;
  torch::nn::Linear projection_{nullptr};
  torch::nn::Sequential attention_{nullptr}, dustbin_{nullptr};
  torch::Tensor dustbin_score_;  // the single learned dustbin of "sinkhorn", and the corner of both
};
TORCH_MODULE(MatcherNet);

// Inference: `net`'s couplings for descriptors [m, D] and [n, D] (float32, CPU), then the double-precision
// SinkhornLogAssignment (optimal_transport.h). Returns log P [m + 1, n + 1], as forward's log_p to float
// precision. Call under torch::NoGradGuard.
Eigen::MatrixXd InferLogAssignment(MatcherNet& net, const torch::Tensor& descriptors_a,
                                   const torch::Tensor& descriptors_b);

// The lean couplings (lean_matcher_net.h) with `net`'s weights: what LearnedMatcher runs at inference.
LeanMatcherNet MakeLeanMatcherNet(const MatcherNet& net);
// InferLogAssignment on the lean couplings: descriptors [m][D] and [n][D] row-major, log P [m + 1, n + 1].
Eigen::MatrixXd InferLogAssignment(const LeanMatcherNet& net, const float* descriptors_a, int m,
                                   const float* descriptors_b, int n);

}  // namespace smnet::match
