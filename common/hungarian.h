// Exact minimum-cost assignment of rows to columns (the Hungarian method) for rectangular cost matrices.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace smnet {

// The largest |cost| SolveAssignment accepts: far beyond any real cost, small enough that the
// row and column potentials it accumulates never overflow a double.
constexpr double kMaxAssignmentCost = 1e100;

// Minimum-cost assignment of the rows x cols matrix `cost` (any units; entries may be negative):
// assigns exactly min(rows, cols) rows to distinct columns so that the sum of their costs is
// minimal, and returns for each row its column, or -1 when the row is unassigned (only when
// rows > cols). Shortest augmenting paths over reduced costs with row and column potentials
// (Jonker-Volgenant style), O(min(rows, cols)^2 max(rows, cols)) time. The result is deterministic;
// among equal-cost optima it is the one this method reaches. An empty matrix gives all -1.
// Throws InputError naming the entry when a cost is not finite or |cost| > kMaxAssignmentCost.
std::vector<int> SolveAssignment(const Eigen::MatrixXd& cost);

}  // namespace smnet
