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
  EXPECT_EQ(changes[0].state, ObjectState::kUnchanged);
  EXPECT_LT(changes[0].displacement.norm(), 1e-12);
  EXPECT_EQ(changes[1].state, ObjectState::kMoved);
  EXPECT_LT((changes[1].displacement - Eigen::Vector3d(1.5, 0.0, 0.0)).norm(), 1e-12);
  EXPECT_EQ(changes[2].state, ObjectState::kUnchanged);
  EXPECT_NEAR(changes[2].displacement.norm(), 0.4, 1e-12);
  EXPECT_EQ(changes[3].index_a, 3);
  EXPECT_EQ(changes[3].index_b, -1);
  EXPECT_EQ(changes[3].state, ObjectState::kRemoved);
  EXPECT_EQ(changes[3].displacement, Eigen::Vector3d::Zero());
  EXPECT_EQ(changes[4].index_a, -1);
  EXPECT_EQ(changes[4].index_b, 3);
  EXPECT_EQ(changes[4].state, ObjectState::kAdded);

  // A tighter threshold turns the 0.4 m pair into a move.
  ChangeOptions tight;
  tight.moved_threshold_m = 0.3;
  EXPECT_EQ(ClassifyChanges(a, b, match, b_from_a, tight)[2].state, ObjectState::kMoved);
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

// A scene of six objects on a 3 x 2 grid 3 m apart, seen again from a frame turned 90 degrees and shifted:
// objects 0-3 stayed, 4 moved 2 m, 5 was removed and a new one was added. The matcher found only the
// moved object and one static one; the rest of its scores still rank each A object's true B object first.
struct Revisit {
  std::vector<Box3> a, b;
  std::vector<Detection> objects_a, objects_b;  // the same boxes as detections
  Yaw3d b_from_a{M_PI / 2, Eigen::Vector3d(5, -1, 0)};
  MatchResult match;
};

Revisit MakeRevisit() {
  Revisit r;
  for (int k = 0; k < 6; ++k) r.a.push_back(BoxAt(3.0 * (k % 3), 3.0 * (k / 3), 0.5));
  for (int k = 0; k < 4; ++k) r.b.push_back(r.b_from_a.Apply(r.a[static_cast<size_t>(k)]));
  r.b.push_back(r.b_from_a.Apply(BoxAt(3.0 + 2.0, 3.0, 0.5)));  // object 4, moved 2 m in x
  r.b.push_back(r.b_from_a.Apply(BoxAt(-4.0, -4.0, 0.5)));      // added
  for (size_t k = 0; k < 6; ++k) {
    r.objects_a.push_back({});
    r.objects_a.back().box = r.a[k];
    r.objects_b.push_back({});
    r.objects_b.back().box = r.b[k];
  }
  Eigen::MatrixXd scores = Eigen::MatrixXd::Constant(6, 6, 0.01);
  for (int k = 0; k < 5; ++k) scores(k, k) = 0.3;
  r.match = MakeMatchResult(scores, {{1, 1}, {4, 4}});
  return r;
}

TEST(DetectChangesTest, AlignsOnCandidatesAndPairsTheObjectsThatStayed) {
  const Revisit r = MakeRevisit();
  AlignmentOptions alignment;
  alignment.candidates_per_object = 0;  // two matched pairs only: too few to align
  EXPECT_FALSE(DetectChanges(r.objects_a, r.objects_b, r.match, alignment, ChangeOptions()).alignment.ok);

  // Each A object's best-scored B object as a candidate finds the objects that stayed.
  alignment.candidates_per_object = 1;
  const TourChanges detected = DetectChanges(r.objects_a, r.objects_b, r.match, alignment, ChangeOptions());
  ASSERT_TRUE(detected.alignment.ok);
  EXPECT_LT(CompareTransforms(detected.alignment.b_from_a, r.b_from_a).yaw_rad, 1e-9);
  EXPECT_LT(CompareTransforms(detected.alignment.b_from_a, r.b_from_a).translation_m, 1e-9);
  const std::vector<std::pair<int, int>> pairs = {{0, 0}, {1, 1}, {2, 2}, {3, 3}, {4, 4}};
  EXPECT_EQ(detected.match.pairs, pairs);
  EXPECT_EQ(detected.match.unmatched_a, std::vector<int>{5});
  EXPECT_EQ(detected.match.unmatched_b, std::vector<int>{5});
  std::vector<ObjectState> states(6);
  for (const ObjectChange& c : detected.changes) {
    if (c.index_b >= 0) states[static_cast<size_t>(c.index_b)] = c.state;
  }
  EXPECT_EQ(states, (std::vector<ObjectState>{ObjectState::kUnchanged, ObjectState::kUnchanged,
                                              ObjectState::kUnchanged, ObjectState::kUnchanged,
                                              ObjectState::kMoved, ObjectState::kAdded}));
}

TEST(DetectChangesTest, TheStructureAlignsOrRefinesAndGetsTheObjectsEstimate) {
  const Revisit r = MakeRevisit();
  AlignmentOptions alignment;
  std::vector<std::optional<Yaw3d>> asked;
  const Yaw3d refined(r.b_from_a.yaw + 0.01, r.b_from_a.translation);
  const StructureAligner structure = [&](const std::optional<Yaw3d>& objects) -> std::optional<Yaw3d> {
    asked.push_back(objects);
    return objects ? refined : r.b_from_a;
  };
  alignment.candidates_per_object = 0;  // the two matched pairs do not align: the structure does
  const TourChanges fallback = DetectChanges(r.objects_a, r.objects_b, r.match, alignment, ChangeOptions(), structure);
  ASSERT_EQ(asked.size(), 1u);
  EXPECT_FALSE(asked[0].has_value());
  ASSERT_TRUE(fallback.alignment.ok);
  EXPECT_TRUE(fallback.aligned_by_structure);
  EXPECT_EQ(fallback.match.pairs.size(), 5u);  // the static objects paired after the structure's alignment

  alignment.candidates_per_object = 1;  // the objects align: the structure gets their transform to refine
  const TourChanges both = DetectChanges(r.objects_a, r.objects_b, r.match, alignment, ChangeOptions(), structure);
  ASSERT_EQ(asked.size(), 2u);
  ASSERT_TRUE(asked[1].has_value());
  EXPECT_LT(CompareTransforms(*asked[1], r.b_from_a).yaw_rad, 1e-9);
  EXPECT_TRUE(both.aligned_by_structure);
  EXPECT_DOUBLE_EQ(both.alignment.b_from_a.yaw, refined.yaw);

  const StructureAligner declining = [](const std::optional<Yaw3d>&) { return std::optional<Yaw3d>(); };
  const TourChanges kept = DetectChanges(r.objects_a, r.objects_b, r.match, alignment, ChangeOptions(), declining);
  EXPECT_TRUE(kept.alignment.ok);  // the objects' own alignment stays
  EXPECT_FALSE(kept.aligned_by_structure);
  alignment.candidates_per_object = 0;
  EXPECT_FALSE(DetectChanges(r.objects_a, r.objects_b, r.match, alignment, ChangeOptions(), declining).alignment.ok);
}

TEST(AddStaticPairsTest, PairsOnlyUnmatchedObjectsThatOverlapEnough) {
  const Revisit r = MakeRevisit();
  ChangeOptions options;
  const MatchResult completed = AddStaticPairs(r.a, r.b, r.match, r.b_from_a, options);
  EXPECT_EQ(completed.pairs.size(), 5u);  // 0, 2 and 3 join 1 and 4; removed 5 and the added object stay apart
  EXPECT_EQ(completed.scores, r.match.scores);
  options.static_pair_iou = 0.0;
  EXPECT_EQ(AddStaticPairs(r.a, r.b, r.match, r.b_from_a, options).pairs, r.match.pairs);
  // Shifted by 0.5 m, a unit box overlaps its old place by IoU 1/3: paired at 0.25, not at 0.5.
  options.static_pair_iou = 0.25;
  const Yaw3d off(r.b_from_a.yaw, r.b_from_a.translation + Eigen::Vector3d(0.5, 0, 0));
  EXPECT_EQ(AddStaticPairs(r.a, r.b, r.match, off, options).pairs.size(), 5u);
  options.static_pair_iou = 0.5;
  EXPECT_EQ(AddStaticPairs(r.a, r.b, r.match, off, options).pairs.size(), 2u);
  options.static_pair_iou = 1.5;
  EXPECT_THROW(AddStaticPairs(r.a, r.b, r.match, r.b_from_a, options), OptionsError);
}

}  // namespace
}  // namespace smnet::match
