#include "server/match/change_states.h"

#include <cmath>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"

namespace smnet::match {
namespace {

using ::testing::HasSubstr;

Box3 BoxAt(double x, double y, double z) {
  Box3 box;
  box.center = Eigen::Vector3d(x, y, z);
  return box;
}

TEST(ChangeStateTest, NamesRoundTripAndMatchTheGenerator) {
  // The generator's names (sim/layout.cc ObjectStateName), which this layer must read without linking sim.
  EXPECT_STREQ(ChangeStateName(ChangeState::kUnchanged), "unchanged");
  EXPECT_STREQ(ChangeStateName(ChangeState::kMoved), "moved");
  EXPECT_STREQ(ChangeStateName(ChangeState::kAdded), "added");
  EXPECT_STREQ(ChangeStateName(ChangeState::kRemoved), "removed");
  for (int s = 0; s < kNumChangeStates; ++s) {
    const ChangeState state = static_cast<ChangeState>(s);
    EXPECT_EQ(ChangeStateFromName(ChangeStateName(state)), state);
  }
  try {
    ChangeStateFromName("gone");
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'gone'"));
  }
}

TEST(ClassifyChangesTest, ClassifiesPairsAndUnmatchedObjectsAfterAlignment) {
  const Yaw3d b_from_a(0.7, Eigen::Vector3d(3.0, -2.0, 0.1));
  const std::vector<Box3> a = {BoxAt(0, 0, 0.5), BoxAt(2, 1, 0.5), BoxAt(-1, 3, 0.2), BoxAt(4, 4, 1.0)};
  // B: object 0 of A unchanged (B index 1), object 1 moved by (1.5, 0, 0) in B (B index 0), object 2 within
  // the threshold (0.4 m, B index 2), object 3 removed; B index 3 added.
  std::vector<Box3> b = {b_from_a.Apply(a[1]), b_from_a.Apply(a[0]), b_from_a.Apply(a[2]), BoxAt(9, 9, 0.5)};
  b[0].center += Eigen::Vector3d(1.5, 0.0, 0.0);
  b[2].center += Eigen::Vector3d(0.0, 0.4, 0.0);
  const MatchResult match = MakeMatchResult(Eigen::MatrixXd::Zero(4, 4), {{0, 1}, {1, 0}, {2, 2}});

  const std::vector<ObjectChange> changes = ClassifyChanges(a, b, match, b_from_a, ChangeOptions());
  ASSERT_EQ(changes.size(), 5u);
  EXPECT_EQ(changes[0].index_a, 0);
  EXPECT_EQ(changes[0].index_b, 1);
  EXPECT_EQ(changes[0].state, ChangeState::kUnchanged);
  EXPECT_LT(changes[0].displacement.norm(), 1e-12);
  EXPECT_EQ(changes[1].state, ChangeState::kMoved);
  EXPECT_LT((changes[1].displacement - Eigen::Vector3d(1.5, 0.0, 0.0)).norm(), 1e-12);
  EXPECT_EQ(changes[2].state, ChangeState::kUnchanged);
  EXPECT_NEAR(changes[2].displacement.norm(), 0.4, 1e-12);
  EXPECT_EQ(changes[3].index_a, 3);
  EXPECT_EQ(changes[3].index_b, -1);
  EXPECT_EQ(changes[3].state, ChangeState::kRemoved);
  EXPECT_EQ(changes[3].displacement, Eigen::Vector3d::Zero());
  EXPECT_EQ(changes[4].index_a, -1);
  EXPECT_EQ(changes[4].index_b, 3);
  EXPECT_EQ(changes[4].state, ChangeState::kAdded);

  // A tighter threshold turns the 0.4 m pair into a move.
  ChangeOptions tight;
  tight.moved_threshold_m = 0.3;
  EXPECT_EQ(ClassifyChanges(a, b, match, b_from_a, tight)[2].state, ChangeState::kMoved);
}

TEST(ClassifyChangesTest, RejectsAMatchOfOtherMapsAndBadOptions) {
  const std::vector<Box3> a = {BoxAt(0, 0, 0)}, b = {BoxAt(1, 0, 0), BoxAt(2, 0, 0)};
  const MatchResult wrong_shape = MakeMatchResult(Eigen::MatrixXd::Zero(1, 1), {{0, 0}});
  EXPECT_THROW(ClassifyChanges(a, b, wrong_shape, Yaw3d(), ChangeOptions()), InputError);
  ChangeOptions bad;
  bad.moved_threshold_m = -1.0;
  try {
    ClassifyChanges(a, b, MakeMatchResult(Eigen::MatrixXd::Zero(1, 2), {}), Yaw3d(), bad);
    ADD_FAILURE() << "expected an OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("ChangeOptions.moved_threshold_m"));
  }
}

}  // namespace
}  // namespace smnet::match
