// The inference Sinkhorn without LibTorch: marginals, scores far beyond exp's range, empty maps, bad input,
// and the mutual-best decoding with dustbins.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "common/error.h"
#include "server/match/optimal_transport.h"

namespace smnet::match {
namespace {

Eigen::MatrixXd RandomScores(int m, int n, double spread, std::mt19937* rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd s(m, n);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) s(i, j) = spread * normal(*rng);
  }
  return s;
}

TEST(SinkhornLogAssignment, MeetsTheDustbinMarginals) {
  std::mt19937 rng(2);
  const int m = 9, n = 6;
  const Eigen::MatrixXd p = SinkhornLogAssignment(RandomScores(m, n, 2.0, &rng), RandomScores(m, 1, 2.0, &rng).col(0),
                                                  RandomScores(n, 1, 2.0, &rng).col(0), 0.5, 500)
                                .array()
                                .exp();
  for (int i = 0; i < m; ++i) EXPECT_NEAR(p.row(i).sum(), 1.0, 1e-9);
  for (int j = 0; j < n; ++j) EXPECT_NEAR(p.col(j).sum(), 1.0, 1e-9);
  EXPECT_NEAR(p.row(m).sum(), n, 1e-9);
  EXPECT_NEAR(p.col(n).sum(), m, 1e-9);
}

// Scores whose exponentials overflow double precision: the plan stays finite and, since every iteration
// ends on the column scaling, the columns meet their marginals exactly.
TEST(SinkhornLogAssignment, StaysFiniteForScoresBeyondExpsRange) {
  std::mt19937 rng(3);
  for (double spread : {50.0, 5000.0}) {
    const int m = 9, n = 6;
    const Eigen::MatrixXd log_p = SinkhornLogAssignment(RandomScores(m, n, spread, &rng), RandomScores(m, 1, spread, &rng).col(0),
                                                        RandomScores(n, 1, spread, &rng).col(0), 0.5, 100);
    const Eigen::MatrixXd p = log_p.array().exp();
    ASSERT_FALSE(log_p.array().isNaN().any()) << spread;
    ASSERT_TRUE(p.allFinite()) << spread;
    for (int j = 0; j < n; ++j) EXPECT_NEAR(p.col(j).sum(), 1.0, 1e-9) << spread;
    EXPECT_NEAR(p.col(n).sum(), m, 1e-9) << spread;
  }
}

TEST(SinkhornLogAssignment, EmptyMapsGoToTheDustbins) {
  EXPECT_EQ(SinkhornLogAssignment(Eigen::MatrixXd(0, 0), Eigen::VectorXd(0), Eigen::VectorXd(0), 1.0, 10),
            Eigen::MatrixXd::Zero(1, 1));
  const Eigen::MatrixXd p =
      SinkhornLogAssignment(Eigen::MatrixXd(3, 0), Eigen::VectorXd::Zero(3), Eigen::VectorXd(0), 1.0, 10).array().exp();
  ASSERT_EQ(p.rows(), 4);
  ASSERT_EQ(p.cols(), 1);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p(i, 0), 1.0, 1e-12);
  EXPECT_NEAR(p(3, 0), 0.0, 1e-300);  // B's dustbin has no mass when B is empty
  EXPECT_TRUE(DecodeMutualBest(p.array().log().matrix(), 0.2).empty());
}

TEST(SinkhornLogAssignment, RejectsBadInput) {
  Eigen::MatrixXd scores = Eigen::MatrixXd::Zero(2, 3);
  EXPECT_THROW(SinkhornLogAssignment(scores, Eigen::VectorXd::Zero(3), Eigen::VectorXd::Zero(3), 0.0, 10), InputError);
  EXPECT_THROW(SinkhornLogAssignment(scores, Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(3), 0.0, 0), InputError);
  scores(1, 2) = std::nan("");
  EXPECT_THROW(SinkhornLogAssignment(scores, Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(3), 0.0, 10), InputError);
}

TEST(DecodeMutualBest, LeavesObjectsWhoseDustbinWinsUnmatched) {
  // A has 3 objects, B 4; B's object 3 looks like nothing in A, A's object 2 like nothing in B.
  Eigen::MatrixXd scores = Eigen::MatrixXd::Constant(3, 4, -4.0);
  scores(0, 1) = 6.0;
  scores(1, 0) = 6.0;
  const Eigen::MatrixXd log_p =
      SinkhornLogAssignment(scores, Eigen::VectorXd::Constant(3, 1.0), Eigen::VectorXd::Constant(4, 1.0), 1.0, 100);
  const std::vector<std::pair<int, int>> pairs = DecodeMutualBest(log_p, 0.2);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], std::make_pair(0, 1));
  EXPECT_EQ(pairs[1], std::make_pair(1, 0));
  EXPECT_GT(std::exp(log_p(2, 4)), 0.5);
  EXPECT_GT(std::exp(log_p(3, 3)), 0.5);
  EXPECT_TRUE(DecodeMutualBest(log_p, 0.999).empty());
}

}  // namespace
}  // namespace smnet::match
