// The learned matchers' optimal-transport layer: Sinkhorn marginals, agreement with the Hungarian method on
// well-separated scores, dustbins for objects without a counterpart, and a loss that training lowers.
#include <algorithm>
#include <numeric>
#include <random>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "common/error.h"
#include "common/hungarian.h"
#include "server/match/matcher_nets.h"
#include "server/match/optimal_transport.h"

namespace smnet::match {
namespace {

Eigen::MatrixXd ToEigen(const torch::Tensor& t) {
  const torch::Tensor d = t.detach().to(torch::kDouble).contiguous();
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(d.data_ptr<double>(),
                                                                                                d.size(0), d.size(1));
}

torch::Tensor ToTensor(const Eigen::VectorXd& v) {
  return torch::from_blob(const_cast<double*>(v.data()), {v.size()}, torch::kDouble).clone();
}

TEST(LogOptimalTransport, RowsAndColumnsMeetTheDustbinMarginals) {
  torch::manual_seed(1);
  const int64_t m = 5, n = 7;
  const torch::Tensor scores = torch::randn({m, n}, torch::kDouble) * 3.0;
  const torch::Tensor p =
      LogOptimalTransport(scores, torch::randn({m}, torch::kDouble), torch::randn({n}, torch::kDouble),
                          torch::tensor(0.5, torch::kDouble), 500)
          .exp();
  const torch::Tensor rows = p.sum(1), cols = p.sum(0);
  for (int64_t i = 0; i < m; ++i) EXPECT_NEAR(rows[i].item<double>(), 1.0, 1e-6);
  for (int64_t j = 0; j < n; ++j) EXPECT_NEAR(cols[j].item<double>(), 1.0, 1e-6);
  EXPECT_NEAR(rows[m].item<double>(), static_cast<double>(n), 1e-6);
  EXPECT_NEAR(cols[n].item<double>(), static_cast<double>(m), 1e-6);
}

TEST(LogOptimalTransport, AgreesWithHungarianOnWellSeparatedScores) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 6;
    std::vector<int> permutation(static_cast<size_t>(n));
    std::iota(permutation.begin(), permutation.end(), 0);
    std::shuffle(permutation.begin(), permutation.end(), rng);
    torch::Tensor scores = torch::rand({n, n}, torch::kDouble);
    Eigen::MatrixXd cost(n, n);
    for (int i = 0; i < n; ++i) scores[i][permutation[static_cast<size_t>(i)]] += 8.0;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) cost(i, j) = -scores[i][j].item<double>();
    }
    const torch::Tensor log_p =
        LogOptimalTransport(scores, torch::full({n}, -2.0, torch::kDouble), torch::full({n}, -2.0, torch::kDouble),
                            torch::tensor(-2.0, torch::kDouble), 100);
    const std::vector<std::pair<int, int>> pairs = DecodeMutualBest(ToEigen(log_p), 0.2);
    const std::vector<int> hungarian = SolveAssignment(cost);
    ASSERT_EQ(pairs.size(), static_cast<size_t>(n));
    for (const auto& [i, j] : pairs) EXPECT_EQ(hungarian[static_cast<size_t>(i)], j);
  }
}

// The double-precision inference Sinkhorn against the LibTorch one that training differentiates, on every
// size up to 6 x 6 (empty maps included) and on 40 x 40, with score spreads that force rescaling.
TEST(SinkhornLogAssignment, MatchesTheLibTorchSinkhorn) {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  auto check = [&](int m, int n, double spread) {
    Eigen::MatrixXd scores(m, n);
    Eigen::VectorXd dustbin_a(m), dustbin_b(n);
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < n; ++j) scores(i, j) = spread * normal(rng);
    }
    for (int i = 0; i < m; ++i) dustbin_a(i) = spread * normal(rng);
    for (int j = 0; j < n; ++j) dustbin_b(j) = spread * normal(rng);
    const double corner = normal(rng);
    const torch::Tensor scores_t = torch::from_blob(scores.data(), {n, m}, torch::kDouble).t().clone();
    const Eigen::MatrixXd reference = ToEigen(
        LogOptimalTransport(scores_t, ToTensor(dustbin_a), ToTensor(dustbin_b), torch::tensor(corner, torch::kDouble), 100));
    const Eigen::MatrixXd fast = SinkhornLogAssignment(scores, dustbin_a, dustbin_b, corner, 100);
    ASSERT_EQ(fast.rows(), reference.rows());
    ASSERT_EQ(fast.cols(), reference.cols());
    const double error = (fast.array().exp() - reference.array().exp()).abs().maxCoeff();
    EXPECT_LT(error, 1e-9) << m << " x " << n << ", spread " << spread;
  };
  for (int m = 0; m <= 6; ++m) {
    for (int n = 0; n <= 6; ++n) check(m, n, 3.0);
  }
  for (double spread : {1.0, 30.0, 300.0, 3000.0}) check(40, 40, spread);
}

// The split first layer of the attention MLP against the MLP run on every concatenated pair [h_i; h_j].
TEST(MatcherNet, AttentionDustbinsEqualTheMlpOverConcatenatedPairs) {
  MatcherNetOptions options;
  options.descriptor_dim = 12;
  options.projection_dim = 10;
  options.attention_mlp = {16, 8, 1};
  options.dustbin_mlp = {16, 8, 1};
  torch::manual_seed(5);
  MatcherNet net(options);
  torch::NoGradGuard no_grad;
  const torch::Tensor a = torch::randn({5, 12}, torch::kDouble), b = torch::randn({3, 12}, torch::kDouble);
  net->to(torch::kDouble);
  const auto modules = net->named_children();
  auto projection = modules["projection"]->as<torch::nn::LinearImpl>();
  auto attention = std::dynamic_pointer_cast<torch::nn::SequentialImpl>(modules["attention"]);
  auto dustbin = std::dynamic_pointer_cast<torch::nn::SequentialImpl>(modules["dustbin"]);
  ASSERT_TRUE(projection && attention && dustbin);
  auto reference = [&](const torch::Tensor& x, const torch::Tensor& y) {
    const torch::Tensor hx = projection->forward(x), hy = projection->forward(y);
    std::vector<torch::Tensor> dustbins;
    for (int64_t i = 0; i < hx.size(0); ++i) {
      std::vector<torch::Tensor> logits;
      for (int64_t j = 0; j < hy.size(0); ++j) logits.push_back(attention->forward(torch::cat({hx[i], hy[j]})));
      const torch::Tensor weights = torch::softmax(torch::cat(logits), 0);
      const torch::Tensor attended = weights.matmul(hy);
      dustbins.push_back(dustbin->forward(torch::cat({hx[i], attended})));
    }
    return torch::cat(dustbins);
  };
  const MatcherNetImpl::Couplings c = net->Score(a, b);
  EXPECT_LT((c.dustbin_a - reference(a, b)).abs().max().item<double>(), 1e-12);
  EXPECT_LT((c.dustbin_b - reference(b, a)).abs().max().item<double>(), 1e-12);
}

TEST(InferLogAssignment, AgreesWithTheNetworksForwardPass) {
  for (const char* kind : {"sinkhorn", "smnet"}) {
    MatcherNetOptions options;
    options.kind = kind;
    torch::manual_seed(9);
    MatcherNet net(options);
    net->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor a = torch::randn({40, options.descriptor_dim}), b = torch::randn({37, options.descriptor_dim});
    const Eigen::MatrixXd fast = InferLogAssignment(net, a, b);
    const Eigen::MatrixXd reference = ToEigen(net->forward(a, b).log_p);
    EXPECT_LT((fast.array().exp() - reference.array().exp()).abs().maxCoeff(), 1e-5) << kind;
    EXPECT_EQ(DecodeMutualBest(fast, 0.2), DecodeMutualBest(reference, 0.2)) << kind;
  }
}

TEST(LeanMatcherNet, GivesTheCouplingsAndAssignmentOfTheTorchNet) {
  // Odd widths need the kernels' padding; an empty map needs none of the attention.
  MatcherNetOptions odd;
  odd.descriptor_dim = 70;
  odd.projection_dim = 45;
  odd.attention_mlp = {37, 9, 1};
  odd.dustbin_mlp = {21, 1};
  for (const MatcherNetOptions& base : {MatcherNetOptions(), odd}) {
    for (const char* kind : {"sinkhorn", "smnet"}) {
      MatcherNetOptions options = base;
      options.kind = kind;
      torch::manual_seed(10);
      MatcherNet net(options);
      net->eval();
      const LeanMatcherNet lean = MakeLeanMatcherNet(net);
      torch::NoGradGuard no_grad;
      for (const auto& [m, n] : {std::pair<int, int>{40, 37}, {300, 5}, {0, 6}}) {
        const torch::Tensor a = torch::randn({m, options.descriptor_dim}).contiguous();
        const torch::Tensor b = torch::randn({n, options.descriptor_dim}).contiguous();
        const MatcherNetImpl::Couplings want = net->Score(a, b);
        const LeanMatcherNet::Couplings got = lean.Score(a.data_ptr<float>(), m, b.data_ptr<float>(), n);
        const std::string what = std::string(kind) + " " + std::to_string(m) + " x " + std::to_string(n) +
                                 " projection " + std::to_string(options.projection_dim);
        ASSERT_EQ(got.scores.rows(), m);
        ASSERT_EQ(got.scores.cols(), n);
        if (m > 0 && n > 0) {
          const double scale = std::max(1.0, want.scores.abs().max().item<double>());
          EXPECT_LT((got.scores - ToEigen(want.scores)).cwiseAbs().maxCoeff() / scale, 1e-5) << what;
        }
        for (int i = 0; i < m; ++i) EXPECT_NEAR(got.dustbin_a(i), want.dustbin_a[i].item<double>(), 1e-4) << what;
        for (int j = 0; j < n; ++j) EXPECT_NEAR(got.dustbin_b(j), want.dustbin_b[j].item<double>(), 1e-4) << what;
        EXPECT_NEAR(got.corner, want.corner.item<double>(), 1e-7) << what;
        const Eigen::MatrixXd fast = InferLogAssignment(lean, a.data_ptr<float>(), m, b.data_ptr<float>(), n);
        const Eigen::MatrixXd reference = InferLogAssignment(net, a, b);
        EXPECT_LT((fast.array().exp() - reference.array().exp()).abs().maxCoeff(), 1e-5) << what;
        EXPECT_EQ(DecodeMutualBest(fast, 0.2), DecodeMutualBest(reference, 0.2)) << what;
      }
    }
  }
}

// Toy episodes: B holds noisy copies of some of A's descriptors, shuffled, plus new objects.
struct ToyEpisode {
  torch::Tensor a, b;
  std::vector<std::pair<int, int>> pairs;
  std::vector<int> unmatched_a, unmatched_b;
};

ToyEpisode MakeToyEpisode(int seed, int dim) {
  torch::manual_seed(seed);
  ToyEpisode e;
  const int m = 6, kept = 4, added = 2;
  e.a = torch::randn({m, dim});
  std::vector<torch::Tensor> rows;
  for (int i = 0; i < kept; ++i) {
    rows.push_back(e.a[i] + 0.1 * torch::randn({dim}));
    e.pairs.emplace_back(i, i);
  }
  for (int i = 0; i < added; ++i) {
    rows.push_back(torch::randn({dim}));
    e.unmatched_b.push_back(kept + i);
  }
  for (int i = kept; i < m; ++i) e.unmatched_a.push_back(i);
  e.b = torch::stack(rows);
  return e;
}

TEST(MatcherNet, TrainingLowersTheLossForBothKinds) {
  for (const char* kind : {"sinkhorn", "smnet"}) {
    MatcherNetOptions options;
    options.kind = kind;
    options.descriptor_dim = 16;
    options.projection_dim = 16;
    options.attention_mlp = {16, 8, 1};
    options.dustbin_mlp = {16, 8, 1};
    options.sinkhorn_iterations = 20;
    torch::manual_seed(7);
    MatcherNet net(options);
    torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(5e-3));
    std::vector<ToyEpisode> episodes;
    for (int s = 0; s < 8; ++s) episodes.push_back(MakeToyEpisode(100 + s, 16));
    auto total_loss = [&] {
      torch::Tensor loss = torch::zeros({});
      for (const ToyEpisode& e : episodes) {
        loss = loss + MatchingLoss(net->forward(e.a, e.b).log_p, e.pairs, e.unmatched_a, e.unmatched_b);
      }
      return loss / static_cast<double>(episodes.size());
    };
    const double before = total_loss().item<double>();
    for (int step = 0; step < 60; ++step) {
      adam.zero_grad();
      total_loss().backward();
      adam.step();
    }
    const double after = total_loss().item<double>();
    EXPECT_LT(after, 0.5 * before) << kind;
  }
}

TEST(MatcherNet, EmptyMapsAndBadShapes) {
  MatcherNetOptions options;
  options.descriptor_dim = 8;
  options.projection_dim = 8;
  MatcherNet net(options);
  const auto out = net->forward(torch::zeros({0, 8}), torch::randn({3, 8}));
  EXPECT_EQ(out.log_p.size(0), 1);
  EXPECT_EQ(out.log_p.size(1), 4);
  EXPECT_TRUE(torch::isfinite(MatchingLoss(out.log_p, {}, {}, {0, 1, 2})).item<bool>());
  EXPECT_TRUE(DecodeMutualBest(ToEigen(out.log_p), 0.2).empty());
  EXPECT_THROW(net->forward(torch::zeros({2, 5}), torch::zeros({2, 8})), InputError);
  EXPECT_THROW(MatchingLoss(out.log_p, {}, {}, {}), InputError);
  options.attention_mlp = {16, 2};
  EXPECT_THROW(MatcherNet{options}, OptionsError);
}

}  // namespace
}  // namespace smnet::match
