#include "server/match/matching.h"

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"

namespace smnet::match {
namespace {

using ::testing::HasSubstr;

MatchResult ValidResult() {
  MatchResult result;
  result.scores = Eigen::MatrixXd::Zero(3, 4);
  result.pairs = {{0, 2}, {2, 0}};
  result.unmatched_a = {1};
  result.unmatched_b = {1, 3};
  return result;
}

void ExpectCheckFails(const MatchResult& result, const std::string& message) {
  try {
    result.Check(3, 4);
    ADD_FAILURE() << "expected an InputError with '" << message << "'";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(message));
  }
}

TEST(MatchResultTest, AcceptsAValidResult) { EXPECT_NO_THROW(ValidResult().Check(3, 4)); }

TEST(MatchResultTest, NamesEachViolation) {
  MatchResult result = ValidResult();
  result.scores = Eigen::MatrixXd::Zero(4, 3);
  ExpectCheckFails(result, "scores are 4 x 3, expected 3 x 4");

  result = ValidResult();
  result.scores(1, 2) = std::numeric_limits<double>::quiet_NaN();
  ExpectCheckFails(result, "scores(1, 2) is not finite");

  result = ValidResult();
  result.pairs[1] = {2, 4};
  ExpectCheckFails(result, "pairs[1] = (2, 4): B index outside [0, 4)");

  result = ValidResult();
  result.pairs[1] = {2, 2};
  ExpectCheckFails(result, "pairs[1] = (2, 2): B index 2 is in an earlier pair");

  result = ValidResult();
  result.pairs = {{2, 0}, {0, 2}};
  ExpectCheckFails(result, "pairs[1] = (0, 2): pairs must ascend by A index");

  result = ValidResult();
  result.unmatched_b = {3, 1};
  ExpectCheckFails(result, "unmatched_b");

  result = ValidResult();
  result.unmatched_a = {1, 2};
  ExpectCheckFails(result, "unmatched_a[1] = 2: out of range or in a pair");
}

TEST(MakeMatchResultTest, SortsPairsAndFillsTheUnmatched) {
  const MatchResult result = MakeMatchResult(Eigen::MatrixXd::Ones(3, 2), {{2, 0}, {0, 1}});
  EXPECT_NO_THROW(result.Check(3, 2));
  EXPECT_EQ(result.pairs, (std::vector<std::pair<int, int>>{{0, 1}, {2, 0}}));
  EXPECT_EQ(result.unmatched_a, std::vector<int>{1});
  EXPECT_TRUE(result.unmatched_b.empty());

  const MatchResult empty = MakeMatchResult(Eigen::MatrixXd(0, 2), {});
  EXPECT_TRUE(empty.unmatched_a.empty());
  EXPECT_EQ(empty.unmatched_b, (std::vector<int>{0, 1}));
  EXPECT_THROW(MakeMatchResult(Eigen::MatrixXd::Ones(2, 2), {{0, 0}, {1, 0}}), InputError);
}

}  // namespace
}  // namespace smnet::match
