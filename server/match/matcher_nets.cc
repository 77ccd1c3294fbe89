#include "server/match/matcher_nets.h"

#include <cmath>

#include "common/error.h"
#include "common/options.h"

namespace smnet::match {
namespace {

// Linear layers of `widths` from `in` channels, ReLU between them and none after the last.
torch::nn::Sequential Mlp(int in, const std::vector<int>& widths) {
  torch::nn::Sequential mlp;
  for (size_t i = 0; i < widths.size(); ++i) {
    mlp->push_back(torch::nn::Linear(i == 0 ? in : widths[i - 1], widths[i]));
    if (i + 1 < widths.size()) mlp->push_back(torch::nn::ReLU());
  }
  return mlp;
}

void CheckMlp(const char* field, const std::vector<int>& widths) {
  CheckOptionRange("MatcherNetOptions", (std::string(field) + ".size()").c_str(), widths.size(), size_t{1}, size_t{8});
  for (int w : widths) CheckOptionRange("MatcherNetOptions", field, w, 1, 8192);
  if (widths.back() != 1) throw OptionsError(std::string("MatcherNetOptions.") + field + " must end in 1 (one score)");
}

}  // namespace

void MatcherNetOptions::Check() const {
  if (kind != "sinkhorn" && kind != "smnet") {
    throw OptionsError("MatcherNetOptions.kind must be sinkhorn or smnet, got '" + kind + "'");
  }
  CheckOptionRange("MatcherNetOptions", "descriptor_dim", descriptor_dim, 1, 65536);
  CheckOptionRange("MatcherNetOptions", "projection_dim", projection_dim, 1, 65536);
  CheckMlp("attention_mlp", attention_mlp);
  CheckMlp("dustbin_mlp", dustbin_mlp);
  CheckOptionRange("MatcherNetOptions", "sinkhorn_iterations", sinkhorn_iterations, 1, 10000);
  CheckOptionRange("MatcherNetOptions", "initial_dustbin", initial_dustbin, -100.0, 100.0);
}

torch::Tensor LogOptimalTransport(const torch::Tensor& scores, const torch::Tensor& dustbin_a,
                                  const torch::Tensor& dustbin_b, const torch::Tensor& corner, int iterations) {
  const int64_t m = scores.size(0), n = scores.size(1);
  if (m + n == 0) return torch::zeros({1, 1}, scores.options());
  SMNET_CHECK(dustbin_a.dim() == 1 && dustbin_a.size(0) == m && dustbin_b.dim() == 1 && dustbin_b.size(0) == n);
  const torch::Tensor couplings = torch::cat(
      {torch::cat({scores, dustbin_a.unsqueeze(1)}, 1), torch::cat({dustbin_b, corner.reshape({1})}).unsqueeze(0)}, 0);
  // Marginals normalised to one unit of total mass: objects 1 each, each dustbin the other map's count.
  const auto options = scores.options();
  const double norm = -std::log(static_cast<double>(m + n));
  torch::Tensor log_mu = torch::full({m + 1}, norm, options);
  torch::Tensor log_nu = torch::full({n + 1}, norm, options);
  log_mu[m] = norm + (n > 0 ? std::log(static_cast<double>(n)) : -INFINITY);
  log_nu[n] = norm + (m > 0 ? std::log(static_cast<double>(m)) : -INFINITY);
  torch::Tensor u = torch::zeros_like(log_mu), v = torch::zeros_like(log_nu);
  for (int it = 0; it < iterations; ++it) {
    u = log_mu - torch::logsumexp(couplings + v.unsqueeze(0), 1);
    v = log_nu - torch::logsumexp(couplings + u.unsqueeze(1), 0);
  }
  return couplings + u.unsqueeze(1) + v.unsqueeze(0) - norm;
}

torch::Tensor MatchingLoss(const torch::Tensor& log_p, const std::vector<std::pair<int, int>>& pairs,
                           const std::vector<int>& unmatched_a, const std::vector<int>& unmatched_b) {
  const int64_t m = log_p.size(0) - 1, n = log_p.size(1) - 1;
  std::vector<int64_t> rows, cols;
  for (const auto& [i, j] : pairs) {
    rows.push_back(i);
    cols.push_back(j);
  }
  for (int i : unmatched_a) {
    rows.push_back(i);
    cols.push_back(n);
  }
  for (int j : unmatched_b) {
    rows.push_back(m);
    cols.push_back(j);
  }
  if (rows.empty()) throw InputError("matching loss: no pairs and no unmatched objects");
  for (size_t k = 0; k < rows.size(); ++k) {
    if (rows[k] < 0 || rows[k] > m || cols[k] < 0 || cols[k] > n) throw InputError("matching loss: index out of range");
  }
  const auto index = torch::TensorOptions().dtype(torch::kInt64).device(log_p.device());
  const torch::Tensor r = torch::tensor(rows, index), c = torch::tensor(cols, index);
  return -log_p.index({r, c}).mean();
}

std::vector<std::pair<int, int>> DecodeMutualBest(const torch::Tensor& log_p, double threshold) {
  const torch::Tensor p = log_p.detach().to(torch::kCPU, torch::kDouble).exp();
  const int64_t m = p.size(0) - 1, n = p.size(1) - 1;
  std::vector<std::pair<int, int>> pairs;
  if (m == 0 || n == 0) return pairs;
  const torch::Tensor inner = p.slice(0, 0, m).slice(1, 0, n);
  // Best column of each row and best row of each column, the dustbins included, so that an object whose
  // dustbin is more probable than any match is left unmatched.
  const torch::Tensor best_col = p.slice(0, 0, m).argmax(1).contiguous();
  const torch::Tensor best_row = p.slice(1, 0, n).argmax(0).contiguous();
  const int64_t* bc = best_col.data_ptr<int64_t>();
  const int64_t* br = best_row.data_ptr<int64_t>();
  for (int64_t i = 0; i < m; ++i) {
    const int64_t j = bc[i];
    if (j < n && br[j] == i && inner[i][j].item<double>() > threshold)
      pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
  }
  return pairs;
}

MatcherNetImpl::MatcherNetImpl(const MatcherNetOptions& options) : options_(options) {
  options_.Check();
  projection_ = register_module("projection", torch::nn::Linear(options_.descriptor_dim, options_.projection_dim));
  if (options_.kind == "smnet") {
    attention_ = register_module("attention", Mlp(2 * options_.projection_dim, options_.attention_mlp));
    dustbin_ = register_module("dustbin", Mlp(2 * options_.projection_dim, options_.dustbin_mlp));
  }
  dustbin_score_ = register_parameter("dustbin_score", torch::full({1}, options_.initial_dustbin));
}

torch::Tensor MatcherNetImpl::AttentionDustbins(const torch::Tensor& h_a, const torch::Tensor& h_b) {
  const int64_t m = h_a.size(0), n = h_b.size(0);
  if (n == 0) return dustbin_->forward(torch::cat({h_a, torch::zeros_like(h_a)}, 1)).squeeze(1);
  // W_ij = MLP([h_i; h_j]) over all pairs, softmax over j, a_i = sum_j W_ij h_j.
  const torch::Tensor pairs =
      torch::cat({h_a.unsqueeze(1).expand({m, n, h_a.size(1)}), h_b.unsqueeze(0).expand({m, n, h_b.size(1)})}, 2);
  const torch::Tensor weights = torch::softmax(attention_->forward(pairs).squeeze(2), 1);
  const torch::Tensor attended = weights.matmul(h_b);
  return dustbin_->forward(torch::cat({h_a, attended}, 1)).squeeze(1);
}

MatcherNetImpl::Output MatcherNetImpl::forward(const torch::Tensor& descriptors_a, const torch::Tensor& descriptors_b) {
  for (const torch::Tensor* d : {&descriptors_a, &descriptors_b}) {
    if (d->dim() != 2 || d->size(1) != options_.descriptor_dim) {
      throw InputError("matcher: descriptors must be [objects, " + std::to_string(options_.descriptor_dim) + "]");
    }
  }
  const torch::Tensor h_a = projection_->forward(descriptors_a), h_b = projection_->forward(descriptors_b);
  Output out;
  out.scores = h_a.matmul(h_b.t());
  const int64_t m = h_a.size(0), n = h_b.size(0);
  torch::Tensor z_a, z_b;
  if (options_.kind == "smnet") {
    z_a = m > 0 ? AttentionDustbins(h_a, h_b) : torch::zeros({0}, h_a.options());
    z_b = n > 0 ? AttentionDustbins(h_b, h_a) : torch::zeros({0}, h_b.options());
  } else {
    z_a = dustbin_score_.expand({m});
    z_b = dustbin_score_.expand({n});
  }
  out.log_p = LogOptimalTransport(out.scores, z_a, z_b, dustbin_score_.squeeze(0), options_.sinkhorn_iterations);
  return out;
}

}  // namespace smnet::match
