// Inference-time optimal transport for the learned matchers, torch-free and in double precision: SuperGlue's
// dustbin Sinkhorn (the same iterates as the LibTorch LogOptimalTransport that training differentiates) and
// its mutual-best decoding. The LibTorch version costs ~2 ms in op overhead for 100 iterations on 40 x 40;
// this one runs the iterations as scalings of one exponentiated matrix, a few microseconds each.
#pragma once

#include <utility>
#include <vector>

#include <Eigen/Core>

namespace smnet::match {

// Log-domain Sinkhorn over `scores` [m, n] bordered by the dustbin column `dustbin_a` [m] (each A object's
// score for having no match), the dustbin row `dustbin_b` [n] and the `corner` score, with SuperGlue's
// marginals: each object has mass 1, A's dustbin mass n and B's mass m. Returns log P [m + 1, n + 1]; an
// entry whose probability underflows double precision is -infinity. Throws InputError on shapes that
// disagree, scores that are not finite, or iterations < 1.
Eigen::MatrixXd SinkhornLogAssignment(const Eigen::MatrixXd& scores, const Eigen::VectorXd& dustbin_a,
                                      const Eigen::VectorXd& dustbin_b, double corner, int iterations);

// SuperGlue's decoding of log P [m + 1, n + 1]: i and j are paired when each is the other's most probable
// match, the dustbins included, and P_ij exceeds `threshold`. Returns the pairs ascending by i.
std::vector<std::pair<int, int>> DecodeMutualBest(const Eigen::MatrixXd& log_p, double threshold);

}  // namespace smnet::match
