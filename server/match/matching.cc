#include "server/match/matching.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/error.h"

namespace smnet::match {
namespace {

[[noreturn]] void Fail(const std::string& what) { throw InputError("MatchResult: " + what); }

std::string PairText(size_t k, const std::pair<int, int>& pair) {
  return "pairs[" + std::to_string(k) + "] = (" + std::to_string(pair.first) + ", " + std::to_string(pair.second) + ")";
}

// Checks that `unmatched` lists exactly the indices in [0, n) that `used` does not mark, ascending.
void CheckUnmatched(const std::vector<int>& unmatched, const std::vector<char>& used, const char* name) {
  size_t k = 0;
  for (int index = 0; index < static_cast<int>(used.size()); ++index) {
    if (used[index]) continue;
    if (k >= unmatched.size() || unmatched[k] != index) {
      Fail(std::string(name) + ": expected the ascending indices in no pair, but index " + std::to_string(index) +
           " is not at position " + std::to_string(k));
    }
    ++k;
  }
  if (k != unmatched.size()) {
    Fail(std::string(name) + "[" + std::to_string(k) + "] = " + std::to_string(unmatched[k]) +
         ": out of range or in a pair");
  }
}

// Checks the pairs' indices against maps of num_a and num_b objects and marks the used ones.
void CheckPairs(const std::vector<std::pair<int, int>>& pairs, int num_a, int num_b, std::vector<char>* used_a,
                std::vector<char>* used_b) {
  used_a->assign(num_a, 0);
  used_b->assign(num_b, 0);
  for (size_t k = 0; k < pairs.size(); ++k) {
    const auto [i, j] = pairs[k];
    if (i < 0 || i >= num_a) Fail(PairText(k, pairs[k]) + ": A index outside [0, " + std::to_string(num_a) + ")");
    if (j < 0 || j >= num_b) Fail(PairText(k, pairs[k]) + ": B index outside [0, " + std::to_string(num_b) + ")");
    if ((*used_a)[i]) Fail(PairText(k, pairs[k]) + ": A index " + std::to_string(i) + " is in an earlier pair");
    if ((*used_b)[j]) Fail(PairText(k, pairs[k]) + ": B index " + std::to_string(j) + " is in an earlier pair");
    (*used_a)[i] = 1;
    (*used_b)[j] = 1;
  }
}

void CheckScores(const Eigen::MatrixXd& scores, int num_a, int num_b) {
  if (scores.rows() != num_a || scores.cols() != num_b) {
    Fail("scores are " + std::to_string(scores.rows()) + " x " + std::to_string(scores.cols()) + ", expected " +
         std::to_string(num_a) + " x " + std::to_string(num_b));
  }
  for (Eigen::Index i = 0; i < scores.rows(); ++i) {
    for (Eigen::Index j = 0; j < scores.cols(); ++j) {
      if (!std::isfinite(scores(i, j))) {
        Fail("scores(" + std::to_string(i) + ", " + std::to_string(j) + ") is not finite");
      }
    }
  }
}

}  // namespace

void MatchResult::Check(int num_a, int num_b) const {
  CheckScores(scores, num_a, num_b);
  std::vector<char> used_a, used_b;
  CheckPairs(pairs, num_a, num_b, &used_a, &used_b);
  for (size_t k = 1; k < pairs.size(); ++k) {
    if (pairs[k].first < pairs[k - 1].first) Fail(PairText(k, pairs[k]) + ": pairs must ascend by A index");
  }
  CheckUnmatched(unmatched_a, used_a, "unmatched_a");
  CheckUnmatched(unmatched_b, used_b, "unmatched_b");
}

MatchResult MakeMatchResult(Eigen::MatrixXd scores, std::vector<std::pair<int, int>> pairs) {
  const int num_a = static_cast<int>(scores.rows());
  const int num_b = static_cast<int>(scores.cols());
  CheckScores(scores, num_a, num_b);
  std::vector<char> used_a, used_b;
  CheckPairs(pairs, num_a, num_b, &used_a, &used_b);
  MatchResult result;
  result.scores = std::move(scores);
  result.pairs = std::move(pairs);
  std::sort(result.pairs.begin(), result.pairs.end());
  for (int i = 0; i < num_a; ++i) {
    if (!used_a[i]) result.unmatched_a.push_back(i);
  }
  for (int j = 0; j < num_b; ++j) {
    if (!used_b[j]) result.unmatched_b.push_back(j);
  }
  return result;
}

}  // namespace smnet::match
