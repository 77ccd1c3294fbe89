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

namespace smnet::match {
namespace {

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
    const std::vector<std::pair<int, int>> pairs = DecodeMutualBest(log_p, 0.2);
    const std::vector<int> hungarian = SolveAssignment(cost);
    ASSERT_EQ(pairs.size(), static_cast<size_t>(n));
    for (const auto& [i, j] : pairs) EXPECT_EQ(hungarian[static_cast<size_t>(i)], j);
  }
}

TEST(LogOptimalTransport, DustbinsTakeObjectsWithoutACounterpart) {
  // A has 3 objects, B 4; B's object 3 looks like nothing in A, A's object 2 like nothing in B.
  torch::Tensor scores = torch::full({3, 4}, -4.0, torch::kDouble);
  scores[0][1] = 6.0;
  scores[1][0] = 6.0;
  const torch::Tensor log_p =
      LogOptimalTransport(scores, torch::full({3}, 1.0, torch::kDouble), torch::full({4}, 1.0, torch::kDouble),
                          torch::tensor(1.0, torch::kDouble), 100);
  const std::vector<std::pair<int, int>> pairs = DecodeMutualBest(log_p, 0.2);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], std::make_pair(0, 1));
  EXPECT_EQ(pairs[1], std::make_pair(1, 0));
  const torch::Tensor p = log_p.exp();
  EXPECT_GT(p[2][4].item<double>(), 0.5);  // A's object 2 in B's dustbin column
  EXPECT_GT(p[3][3].item<double>(), 0.5);  // B's object 3 in A's dustbin row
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
  EXPECT_TRUE(DecodeMutualBest(out.log_p, 0.2).empty());
  EXPECT_THROW(net->forward(torch::zeros({2, 5}), torch::zeros({2, 8})), InputError);
  EXPECT_THROW(MatchingLoss(out.log_p, {}, {}, {}), InputError);
  options.attention_mlp = {16, 2};
  EXPECT_THROW(MatcherNet{options}, OptionsError);
}

}  // namespace
}  // namespace smnet::match
