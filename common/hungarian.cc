#include "common/hungarian.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "common/error.h"

namespace smnet {
namespace {

// Assigns each of the n rows of an n x m problem (n <= m) to a distinct column at minimum total cost,
// where column i of `row_costs` (m x n) holds the m costs of row i, contiguous for the scans below.
// Rows are inserted one at a time; each insertion runs Dijkstra over the reduced costs
// c(i, j) - u(i) - v(j) >= 0 from the new row to the nearest free column, updates the potentials so
// that the path's reduced costs become 0, and flips the path. Index 0 of the column arrays is a
// virtual column that holds the row being inserted; rows are 1-based there, 0 meaning free.
std::vector<int> AssignRowsToColumns(const Eigen::MatrixXd& row_costs) {
  const int m = static_cast<int>(row_costs.rows());
  const int n = static_cast<int>(row_costs.cols());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> row_potential(n + 1, 0.0), column_potential(m + 1, 0.0), min_slack(m + 1);
  std::vector<int> row_of_column(m + 1, 0), previous_column(m + 1, 0);
  std::vector<char> visited(m + 1);
  for (int row = 1; row <= n; ++row) {
    row_of_column[0] = row;
    int column = 0;
    std::fill(min_slack.begin(), min_slack.end(), inf);
    std::fill(visited.begin(), visited.end(), 0);
    do {
      visited[column] = 1;
      const int i = row_of_column[column];
      const double* costs = row_costs.col(i - 1).data();
      double delta = inf;
      int next = 0;
      for (int j = 1; j <= m; ++j) {
        if (visited[j]) continue;
        const double slack = costs[j - 1] - row_potential[i] - column_potential[j];
        if (slack < min_slack[j]) {
          min_slack[j] = slack;
          previous_column[j] = column;
        }
        if (min_slack[j] < delta) {
          delta = min_slack[j];
          next = j;
        }
      }
      // n <= m and every visited real column is assigned, so an unvisited column with finite slack exists.
      SMNET_CHECK(next != 0);
      for (int j = 0; j <= m; ++j) {
        if (visited[j]) {
          row_potential[row_of_column[j]] += delta;
          column_potential[j] -= delta;
        } else {
          min_slack[j] -= delta;
        }
      }
      column = next;
    } while (row_of_column[column] != 0);
    do {
      const int previous = previous_column[column];
      row_of_column[column] = row_of_column[previous];
      column = previous;
    } while (column != 0);
  }
  std::vector<int> column_of_row(n, -1);
  for (int j = 1; j <= m; ++j) {
    if (row_of_column[j] != 0) column_of_row[row_of_column[j] - 1] = j - 1;
  }
  return column_of_row;
}

}  // namespace

std::vector<int> SolveAssignment(const Eigen::MatrixXd& cost) {
  for (Eigen::Index j = 0; j < cost.cols(); ++j) {
    for (Eigen::Index i = 0; i < cost.rows(); ++i) {
      const double c = cost(i, j);
      if (!std::isfinite(c) || std::abs(c) > kMaxAssignmentCost) {
        std::ostringstream message;
        message << "SolveAssignment: cost(" << i << ", " << j << ") = " << c
                << ": must be finite with |cost| <= " << kMaxAssignmentCost;
        throw InputError(message.str());
      }
    }
  }
  const int rows = static_cast<int>(cost.rows());
  const int cols = static_cast<int>(cost.cols());
  if (rows == 0 || cols == 0) return std::vector<int>(rows, -1);
  // The solver wants the costs of each assigned item contiguous: the rows of `cost`, or, when there are
  // more rows than columns, the columns of `cost` assigned to rows.
  if (rows <= cols) return AssignRowsToColumns(cost.transpose());
  const std::vector<int> row_of_column = AssignRowsToColumns(cost);
  std::vector<int> column_of_row(rows, -1);
  for (int j = 0; j < cols; ++j) column_of_row[row_of_column[j]] = j;
  return column_of_row;
}

}  // namespace smnet
