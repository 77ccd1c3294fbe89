#include "server/match/matcher_nets.h"

#include <cmath>

#include "common/error.h"
#include "common/options.h"
#include "server/match/optimal_transport.h"
#include "server/torch_io/model_archive.h"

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

Eigen::VectorXd ToVector(const torch::Tensor& t) {
  const torch::Tensor d = t.detach().to(torch::kCPU, torch::kDouble).contiguous();
  return Eigen::Map<const Eigen::VectorXd>(d.data_ptr<double>(), d.numel());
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

MatcherNetImpl::MatcherNetImpl(const MatcherNetOptions& options) : options_(options) {
  options_.Check();
  projection_ = register_module("projection", torch::nn::Linear(options_.descriptor_dim, options_.projection_dim));
  if (options_.kind == "smnet") {
    attention_ = register_module("attention", Mlp(2 * options_.projection_dim, options_.attention_mlp));
    dustbin_ = register_module("dustbin", Mlp(2 * options_.projection_dim, options_.dustbin_mlp));
  }
  dustbin_score_ = register_parameter("dustbin_score", torch::full({1}, options_.initial_dustbin));
}

torch::Tensor MatcherNetImpl::AttentionDustbins(const torch::Tensor& h, int64_t m) {
  const int64_t d = h.size(1), n = h.size(0) - m;
  // W_ij = MLP([h_i; h_j]) over all pairs of the two maps, softmax over j, a_i = sum_j W_ij h_j. The first
  // layer splits into an h_i and an h_j term, so it runs on the m + n objects rather than on the pairs.
  const torch::nn::LinearImpl& first = attention_->at<torch::nn::LinearImpl>(0);
  const torch::Tensor own = torch::addmm(first.bias, h, first.weight.slice(1, 0, d).t());  // [m + n, width]
  const torch::Tensor other = h.matmul(first.weight.slice(1, d, 2 * d).t());
  auto attend = [&](int64_t from, int64_t rows, int64_t to, int64_t cols) {
    if (cols == 0) return torch::zeros({rows, d}, h.options());  // nothing to attend to
    // [rows * cols, width]: the pairs as one matrix, so that each layer is one matrix product.
    torch::Tensor x = (own.slice(0, from, from + rows).unsqueeze(1) + other.slice(0, to, to + cols).unsqueeze(0))
                          .view({rows * cols, own.size(1)});
    for (size_t k = 1; k < attention_->size(); ++k) {
      auto* linear = attention_->ptr(k)->as<torch::nn::LinearImpl>();
      x = linear ? linear->forward(x) : x.relu_();  // in place: x is a fresh tensor each time
    }
    return torch::softmax(x.view({rows, cols}), 1).matmul(h.slice(0, to, to + cols));
  };
  const torch::Tensor attended = torch::cat({attend(0, m, m, n), attend(m, n, 0, m)});
  return dustbin_->forward(torch::cat({h, attended}, 1)).squeeze(1);
}

MatcherNetImpl::Couplings MatcherNetImpl::Score(const torch::Tensor& descriptors_a,
                                                 const torch::Tensor& descriptors_b) {
  for (const torch::Tensor* d : {&descriptors_a, &descriptors_b}) {
    if (d->dim() != 2 || d->size(1) != options_.descriptor_dim) {
      throw InputError("matcher: descriptors must be [objects, " + std::to_string(options_.descriptor_dim) + "]");
    }
  }
  // Both maps go through each layer together: one matrix product per layer instead of two.
  const int64_t m = descriptors_a.size(0), n = descriptors_b.size(0);
  const torch::Tensor h = projection_->forward(torch::cat({descriptors_a, descriptors_b}));
  const torch::Tensor h_a = h.slice(0, 0, m), h_b = h.slice(0, m, m + n);
  Couplings out;
  out.scores = h_a.matmul(h_b.t());
  if (options_.kind == "smnet") {
    const torch::Tensor z = AttentionDustbins(h, m);
    out.dustbin_a = z.slice(0, 0, m);
    out.dustbin_b = z.slice(0, m, m + n);
  } else {
    out.dustbin_a = dustbin_score_.expand({m});
    out.dustbin_b = dustbin_score_.expand({n});
  }
  out.corner = dustbin_score_.squeeze(0);
  return out;
}

MatcherNetImpl::Output MatcherNetImpl::forward(const torch::Tensor& descriptors_a, const torch::Tensor& descriptors_b) {
  const Couplings c = Score(descriptors_a, descriptors_b);
  return {c.scores, LogOptimalTransport(c.scores, c.dustbin_a, c.dustbin_b, c.corner, options_.sinkhorn_iterations)};
}

Eigen::MatrixXd InferLogAssignment(MatcherNet& net, const torch::Tensor& descriptors_a,
                                   const torch::Tensor& descriptors_b) {
  const c10::InferenceMode inference;  // no autograd bookkeeping on any op
  const MatcherNetImpl::Couplings c = net->Score(descriptors_a, descriptors_b);
  const torch::Tensor s = c.scores.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const Eigen::MatrixXd scores =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(s.data_ptr<double>(),
                                                                                            s.size(0), s.size(1));
  return SinkhornLogAssignment(scores, ToVector(c.dustbin_a), ToVector(c.dustbin_b), c.corner.item<double>(),
                               net->options().sinkhorn_iterations);
}

LeanMatcherNet MakeLeanMatcherNet(const MatcherNet& net) {
  return LeanMatcherNet(net->options(), torch_io::ModuleTensors(*net));
}

Eigen::MatrixXd InferLogAssignment(const LeanMatcherNet& net, const float* descriptors_a, int m,
                                   const float* descriptors_b, int n) {
  const LeanMatcherNet::Couplings c = net.Score(descriptors_a, m, descriptors_b, n);
  return SinkhornLogAssignment(c.scores, c.dustbin_a, c.dustbin_b, c.corner, net.options().sinkhorn_iterations);
}

}  // namespace smnet::match
