#include "common/hungarian.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"

namespace smnet {
namespace {

using ::testing::HasSubstr;

// Checks that `assignment` gives each row a distinct column or -1, with exactly min(rows, cols)
// rows assigned, and returns its total cost.
double AssignmentCost(const Eigen::MatrixXd& cost, const std::vector<int>& assignment) {
  EXPECT_EQ(assignment.size(), static_cast<size_t>(cost.rows()));
  std::vector<bool> column_used(cost.cols(), false);
  Eigen::Index assigned = 0;
  double total = 0.0;
  for (size_t row = 0; row < assignment.size(); ++row) {
    const int column = assignment[row];
    if (column == -1) continue;
    EXPECT_GE(column, 0);
    EXPECT_LT(column, cost.cols());
    if (column < 0 || column >= cost.cols()) continue;
    EXPECT_FALSE(column_used[column]) << "column " << column << " assigned twice";
    column_used[column] = true;
    ++assigned;
    total += cost(static_cast<Eigen::Index>(row), column);
  }
  EXPECT_EQ(assigned, std::min(cost.rows(), cost.cols()));
  return total;
}

// The minimum total cost over every assignment of min(rows, cols) rows to distinct columns, by
// enumerating them all: each row in turn takes a free column or, while enough rows remain for the
// columns, stays unassigned.
void BruteForce(const Eigen::MatrixXd& cost, int row, int rows_left_out, double partial, std::vector<bool>* used,
                double* best) {
  if (row == cost.rows()) {
    *best = std::min(*best, partial);
    return;
  }
  for (int column = 0; column < cost.cols(); ++column) {
    if ((*used)[column]) continue;
    (*used)[column] = true;
    BruteForce(cost, row + 1, rows_left_out, partial + cost(row, column), used, best);
    (*used)[column] = false;
  }
  if (rows_left_out > 0) BruteForce(cost, row + 1, rows_left_out - 1, partial, used, best);
}

double BruteForceMinimum(const Eigen::MatrixXd& cost) {
  std::vector<bool> used(cost.cols(), false);
  double best = std::numeric_limits<double>::infinity();
  const int rows_left_out = static_cast<int>(std::max<Eigen::Index>(0, cost.rows() - cost.cols()));
  BruteForce(cost, 0, rows_left_out, 0.0, &used, &best);
  return best;
}

// Random costs of one of three kinds: small integers (many ties), uniform reals, or signed values
// spread over fifteen orders of magnitude.
Eigen::MatrixXd RandomCost(int rows, int cols, int kind, std::mt19937* rng) {
  Eigen::MatrixXd cost(rows, cols);
  std::uniform_int_distribution<int> small(0, 3);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::uniform_real_distribution<double> exponent(-6.0, 9.0);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      if (kind == 0) {
        cost(i, j) = small(*rng);
      } else if (kind == 1) {
        cost(i, j) = uniform(*rng);
      } else {
        cost(i, j) = std::copysign(std::pow(10.0, exponent(*rng)), uniform(*rng));
      }
    }
  }
  return cost;
}

TEST(Hungarian, MatchesBruteForceForEverySizeUpToSeven) {
  std::mt19937 rng(20240611);
  for (int rows = 1; rows <= 7; ++rows) {
    for (int cols = 1; cols <= 7; ++cols) {
      for (int trial = 0; trial < 6; ++trial) {
        const int kind = trial % 3;
        const Eigen::MatrixXd cost = RandomCost(rows, cols, kind, &rng);
        const double expected = BruteForceMinimum(cost);
        const double got = AssignmentCost(cost, SolveAssignment(cost));
        const double tolerance = 1e-12 * (1.0 + cost.cwiseAbs().maxCoeff()) * std::max(rows, cols);
        EXPECT_NEAR(got, expected, tolerance) << rows << " x " << cols << " kind " << kind << "\n" << cost;
      }
    }
  }
}

TEST(Hungarian, HandCases) {
  Eigen::MatrixXd square(3, 3);
  square << 4, 1, 3,
            2, 0, 5,
            3, 2, 2;
  EXPECT_EQ(SolveAssignment(square), (std::vector<int>{1, 0, 2}));

  // Greedy would take the 0 and then pay 100; the optimum pays 1 + 1.
  Eigen::MatrixXd greedy_trap(2, 2);
  greedy_trap << 0, 1,
                 1, 100;
  EXPECT_EQ(SolveAssignment(greedy_trap), (std::vector<int>{1, 0}));

  Eigen::MatrixXd wide(2, 4);
  wide << 9, 9, 1, 9,
          9, 9, 2, 3;
  EXPECT_EQ(SolveAssignment(wide), (std::vector<int>{2, 3}));

  Eigen::MatrixXd tall = wide.transpose();
  EXPECT_EQ(SolveAssignment(tall), (std::vector<int>{-1, -1, 0, 1}));

  Eigen::MatrixXd negative(2, 2);
  negative << -5, -1,
              -1, -5;
  EXPECT_EQ(SolveAssignment(negative), (std::vector<int>{0, 1}));

  Eigen::MatrixXd single(1, 1);
  single << 7;
  EXPECT_EQ(SolveAssignment(single), (std::vector<int>{0}));
}

TEST(Hungarian, EmptyMatrices) {
  EXPECT_TRUE(SolveAssignment(Eigen::MatrixXd(0, 0)).empty());
  EXPECT_TRUE(SolveAssignment(Eigen::MatrixXd(0, 3)).empty());
  EXPECT_EQ(SolveAssignment(Eigen::MatrixXd(3, 0)), (std::vector<int>{-1, -1, -1}));
}

TEST(Hungarian, RejectsNonFiniteAndHugeCosts) {
  Eigen::MatrixXd cost = Eigen::MatrixXd::Zero(2, 3);
  cost(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT([&] { SolveAssignment(cost); }, ::testing::ThrowsMessage<InputError>(HasSubstr("cost(1, 2) = nan")));
  cost(1, 2) = -std::numeric_limits<double>::infinity();
  EXPECT_THROW(SolveAssignment(cost), InputError);
  cost(1, 2) = 2 * kMaxAssignmentCost;
  EXPECT_THROW(SolveAssignment(cost), InputError);
  cost(1, 2) = -kMaxAssignmentCost;
  EXPECT_EQ(SolveAssignment(cost)[1], 2);
}

TEST(Hungarian, Solves300By300) {
  std::mt19937 rng(7);
  const Eigen::MatrixXd cost = RandomCost(300, 300, 1, &rng);
  const std::vector<int> assignment = SolveAssignment(cost);
  const double total = AssignmentCost(cost, assignment);
  // The optimum is no worse than the identity assignment, and for uniform costs in [-1, 1] far below it.
  EXPECT_LT(total, cost.trace());
  EXPECT_LT(total, -250.0);
  const Eigen::MatrixXd tall = RandomCost(300, 120, 2, &rng);
  AssignmentCost(tall, SolveAssignment(tall));
}

}  // namespace
}  // namespace smnet
