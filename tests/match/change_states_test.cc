#include "server/match/change_states.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "server/match/hungarian_matchers.h"
#include "tests/testing/synthetic.h"

namespace smnet::match {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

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

TEST(ChangeBasisTest, NamesAndConfidenceOptions) {
  EXPECT_STREQ(ChangeBasisName(ChangeBasis::kStillThere), "still there");
  ChangeConfidence confidence;
  LoadOptions(OptionsNode::Parse("in_place: [0.97]\nnot_seen: [0.8]\n", "test"), &confidence);
  EXPECT_DOUBLE_EQ(confidence.Of(ChangeBasis::kInPlace, 0.3), 0.97);
  EXPECT_DOUBLE_EQ(confidence.Of(ChangeBasis::kNotSeen, 0.99), 0.8);
  EXPECT_DOUBLE_EQ(confidence.Of(ChangeBasis::kGone, 0.99), 0.5);
  // Two score bands: below 0.98 and from 0.98 on; a basis the file leaves out keeps one value for both.
  ChangeConfidence banded;
  LoadOptions(OptionsNode::Parse("score_edges: [0.98]\nin_place: [0.6, 0.8]\n", "test"), &banded);
  EXPECT_EQ(banded.Band(0.5), 0);
  EXPECT_EQ(banded.Band(0.98), 1);
  EXPECT_DOUBLE_EQ(banded.Of(ChangeBasis::kInPlace, 0.979), 0.6);
  EXPECT_DOUBLE_EQ(banded.Of(ChangeBasis::kInPlace, 0.98), 0.8);
  EXPECT_DOUBLE_EQ(banded.Of(ChangeBasis::kGone, 0.99), 0.5);
  auto rejects = [](const std::string& text, const std::string& field) {
    ChangeConfidence c;
    try {
      LoadOptions(OptionsNode::Parse(text, "test"), &c);
      ADD_FAILURE() << "expected an OptionsError for " << text;
    } catch (const OptionsError& e) {
      EXPECT_THAT(e.what(), HasSubstr(field)) << text;
    }
  };
  rejects("gone: [1.5]\n", "ChangeConfidence.gone");
  rejects("score_edges: [0.98]\ngone: [0.5]\n", "ChangeConfidence.gone: 1 values for 2 score bands");
  rejects("score_edges: [0.98, 0.9]\n", "ChangeConfidence.score_edges[1]");
  rejects("score_edges: [1.0]\n", "ChangeConfidence.score_edges[0]");
}

Detection Object(const Box3& box, int label, int id) {
  Detection d;
  d.box = box;
  d.label = label;
  d.score = 0.9;
  d.descriptor.assign(8, 0.0f);
  d.descriptor[static_cast<size_t>(id)] = 1.0f;
  return d;
}

Box3 Cube(double x, double y) {
  Box3 box;
  box.center = Eigen::Vector3d(x, y, 0.3);
  box.size = Eigen::Vector3d(0.6, 0.6, 0.6);
  return box;
}

// Two tours of the synthetic L-shaped flat, B's frame turned by 0.6 rad and shifted. In A's frame:
// object 0 stays and both detect it; 1 stays but B's detector misses it; 2 moves 2.5 m; 3 is removed (B sees
// the floor there); 4 stands in the wing, which B never enters; 5 is added in B.
struct Revisit {
  Yaw3d b_from_a{0.6, Eigen::Vector3d(2.0, -1.0, 0.0)};
  std::vector<Detection> a, b;
  PointCloud cloud_a, cloud_b;
};

Revisit MakeRevisit() {
  Revisit r;
  const std::vector<Box3> places = {Cube(1.5, 1.0), Cube(5.0, 1.0), Cube(6.5, 3.0), Cube(2.0, 3.0), Cube(1.5, 6.0)};
  const Box3 moved_to = Cube(4.5, 1.5), added = Cube(7.0, 1.2);
  r.cloud_a = testing::MakeFlatCloud(true);
  PointCloud b = testing::MakeFlatCloud(false);
  for (int k = 0; k < 5; ++k) {
    testing::AddBoxSurface(places[static_cast<size_t>(k)], 0.03, Rgb(40 * k, 200, 100), &r.cloud_a);
    r.a.push_back(Object(places[static_cast<size_t>(k)], k % 2, k));
  }
  for (const int k : {0, 1}) testing::AddBoxSurface(places[static_cast<size_t>(k)], 0.03, Rgb(40 * k, 200, 100), &b);
  testing::AddBoxSurface(moved_to, 0.03, Rgb(80, 200, 100), &b);
  testing::AddBoxSurface(added, 0.03, Rgb(250, 20, 20), &b);
  r.cloud_b = r.b_from_a.Apply(b);
  r.b.push_back(Object(r.b_from_a.Apply(places[0]), 0, 0));
  r.b.push_back(Object(r.b_from_a.Apply(moved_to), 0, 2));
  r.b.push_back(Object(r.b_from_a.Apply(added), 2, 5));  // a label no object of A has
  return r;
}

Reidentifier L2() {
  return [](const std::vector<Detection>& a, const std::vector<Detection>& b) { return HungarianL2Matcher().Match(a, b); };
}

TEST(DetectChangesTest, AlignsLooksThenReidentifiesWhatIsLeft) {
  const Revisit r = MakeRevisit();
  ChangeStepOptions options;
  options.change.drop_single_static = false;  // object 1, which only A detected, is reported (see below)
  const TourGeometry geometry_a(r.cloud_a, options.geometry), geometry_b(r.cloud_b, options.geometry);
  std::vector<std::pair<size_t, size_t>> asked;
  const Reidentifier counting = [&](const std::vector<Detection>& a, const std::vector<Detection>& b) {
    asked.emplace_back(a.size(), b.size());
    return L2()(a, b);
  };
  const TourChanges changes = DetectChanges(r.a, r.b, counting, &geometry_a, &geometry_b, options);
  ASSERT_TRUE(changes.aligned) << changes.registration.BriefReport();
  EXPECT_LT(CompareTransforms(changes.b_from_a, r.b_from_a).yaw_rad, 0.01);
  EXPECT_LT(CompareTransforms(changes.b_from_a, r.b_from_a).translation_m, 0.05);
  // The matcher saw every object once (the objects' proposal), then only what left (2 and 3) against what
  // appeared (the moved and the added object), then the object in the wing, which B never saw, against
  // the added object (another label: no pair).
  ASSERT_EQ(asked.size(), 3u);
  EXPECT_EQ(asked[0], std::make_pair(size_t{5}, size_t{3}));
  EXPECT_EQ(asked[1], std::make_pair(size_t{2}, size_t{2}));
  EXPECT_EQ(asked[2], std::make_pair(size_t{1}, size_t{1}));

  std::map<int, ObjectChange> of_a, of_b;
  for (const ObjectChange& c : changes.changes) {
    if (c.index_a >= 0) of_a[c.index_a] = c;
    if (c.index_b >= 0) of_b[c.index_b] = c;
  }
  ASSERT_EQ(of_a.size(), 5u);
  ASSERT_EQ(of_b.size(), 3u);
  EXPECT_EQ(changes.changes.size(), 6u);  // five objects of A, one added in B
  EXPECT_EQ(of_a[0].state, ObjectState::kUnchanged);
  EXPECT_EQ(of_a[0].basis, ChangeBasis::kInPlace);
  EXPECT_EQ(of_a[0].index_b, 0);
  EXPECT_EQ(of_a[1].state, ObjectState::kUnchanged);
  EXPECT_EQ(of_a[1].basis, ChangeBasis::kStillThere);
  EXPECT_EQ(of_a[1].index_b, -1);
  EXPECT_EQ(of_a[2].state, ObjectState::kMoved);
  EXPECT_EQ(of_a[2].basis, ChangeBasis::kReidentified);
  EXPECT_EQ(of_a[2].index_b, 1);
  EXPECT_NEAR(of_a[2].displacement.norm(), std::hypot(2.0, 1.5), 0.1);
  EXPECT_EQ(of_a[3].state, ObjectState::kRemoved);
  EXPECT_EQ(of_a[3].basis, ChangeBasis::kGone);
  EXPECT_EQ(of_a[4].state, ObjectState::kUnobserved);
  EXPECT_EQ(of_a[4].basis, ChangeBasis::kNotSeen);
  EXPECT_EQ(of_b[2].state, ObjectState::kAdded);
  EXPECT_EQ(of_b[2].basis, ChangeBasis::kAppeared);
  EXPECT_EQ(changes.evidence_a[1].verdict, PlaceVerdict::kStillThere);
  EXPECT_EQ(changes.evidence_a[3].verdict, PlaceVerdict::kSeenEmpty);
  EXPECT_EQ(changes.evidence_a[4].verdict, PlaceVerdict::kNotSeen);
  EXPECT_DOUBLE_EQ(of_a[1].score, 0.9);
  EXPECT_DOUBLE_EQ(of_a[1].confidence, options.change.confidence.Of(ChangeBasis::kStillThere, 0.9));

  // By default a detection only one tour has, on a surface both hold, is dropped as a false detection.
  const TourChanges dropping = DetectChanges(r.a, r.b, L2(), &geometry_a, &geometry_b, ChangeStepOptions());
  EXPECT_EQ(dropping.dropped_a, std::vector<int>{1});
  EXPECT_TRUE(dropping.dropped_b.empty());
  EXPECT_EQ(dropping.changes.size(), 5u);
  for (const ObjectChange& c : dropping.changes) EXPECT_NE(c.index_a, 1);
}

// Tour B's detector sees the moved object only weakly: as a candidate it completes the move, and names it
// past B's detections. A candidate never stands alone, and pairs only where the other tour saw its place
// empty.
TEST(DetectChangesTest, ACandidateCompletesAMoveOnlyFromAPlaceTheOtherTourSawEmpty) {
  const Revisit r = MakeRevisit();
  ChangeStepOptions options;
  options.change.candidate_min_match_score = -1e6;  // H-L2's scores are minus the descriptor distance
  const TourGeometry geometry_a(r.cloud_a, options.geometry), geometry_b(r.cloud_b, options.geometry);
  const std::vector<Detection> b = {r.b[0], r.b[2]}, weak = {r.b[1]};
  auto state_of_a = [&](int index, const TourChanges& changes) {
    for (const ObjectChange& c : changes.changes) {
      if (c.index_a == index) return std::make_pair(c.state, c.index_b);
    }
    return std::make_pair(ObjectState::kUnobserved, -2);
  };
  const TourChanges with = DetectChanges(r.a, b, L2(), &geometry_a, &geometry_b, options, {}, weak);
  EXPECT_EQ(state_of_a(2, with), std::make_pair(ObjectState::kMoved, 2));
  EXPECT_EQ(with.changes.size(), 5u);  // four objects of A (one dropped), the added one of B
  const TourChanges without = DetectChanges(r.a, b, L2(), &geometry_a, &geometry_b, options);
  EXPECT_EQ(state_of_a(2, without), std::make_pair(ObjectState::kRemoved, -1));
  options.change.pair_candidates = false;
  EXPECT_EQ(state_of_a(2, DetectChanges(r.a, b, L2(), &geometry_a, &geometry_b, options, {}, weak)),
            std::make_pair(ObjectState::kRemoved, -1));
  options.change.pair_candidates = true;
  options.change.candidate_min_match_score = 0.01;  // above every H-L2 score (at most 0)
  EXPECT_EQ(state_of_a(2, DetectChanges(r.a, b, L2(), &geometry_a, &geometry_b, options, {}, weak)),
            std::make_pair(ObjectState::kRemoved, -1));

  // A's candidates of B's added object's label, without the size and colour tests: one at removed object
  // 3's place, which B saw empty, pairs with it; one at object 1's place, whose surface B holds, never.
  options.change.candidate_min_match_score = -1e6;
  options.change.reid_max_size_ratio = 100.0;
  options.change.reid_max_chroma_distance = 2.0;
  options.change.reid_max_brightness_ratio = 100.0;
  auto added_pair = [&](const Box3& place) {
    Detection candidate = Object(place, 2, 5);
    candidate.score = 0.6;
    const TourChanges changes = DetectChanges(r.a, r.b, L2(), &geometry_a, &geometry_b, options, {candidate}, {});
    for (const ObjectChange& c : changes.changes) {
      if (c.index_b == 2) return std::make_pair(c.state, c.index_a);
    }
    return std::make_pair(ObjectState::kUnobserved, -2);
  };
  const auto moved = added_pair(r.a[3].box);
  EXPECT_EQ(moved, std::make_pair(ObjectState::kMoved, 5));  // A's candidate 0, past A's five detections
  EXPECT_EQ(added_pair(r.a[1].box), std::make_pair(ObjectState::kAdded, -1));
}

// Two objects of one label leave their places and two of that label appear elsewhere, and the matcher tells
// none of them apart (equal scores, no pairs of its own): the sizes and colours of their points pair each
// with itself, the second although tour B saw it 0.3 stops darker (an RGB distance of 42). A third that
// leaves is replaced by one of its size in another colour: removed and added.
TEST(DetectChangesTest, PairsWhatLeftWithWhatAppearedByLabelSizeAndColour) {
  const Yaw3d b_from_a(0.6, Eigen::Vector3d(2.0, -1.0, 0.0));
  auto box = [](double x, double y, double edge) {
    Box3 b;
    b.center = Eigen::Vector3d(x, y, 0.5 * edge);
    b.size = Eigen::Vector3d(edge, edge, edge);
    return b;
  };
  struct Move {
    Box3 from, to;
    Rgb color_from, color_to;
  };
  const std::vector<Move> moves = {{box(2.0, 3.0, 0.4), box(7.0, 1.2, 0.4), Rgb(220, 30, 30), Rgb(220, 30, 30)},
                                   {box(6.5, 3.0, 0.8), box(4.5, 1.5, 0.8), Rgb(30, 200, 60), Rgb(24, 160, 48)},
                                   {box(1.0, 1.5, 0.5), box(6.0, 1.0, 0.5), Rgb(200, 200, 200), Rgb(20, 20, 200)}};
  PointCloud cloud_a = testing::MakeFlatCloud(true), b = testing::MakeFlatCloud(false);
  std::vector<Detection> a_objects, b_objects;
  for (size_t k = 0; k < moves.size(); ++k) {
    testing::AddBoxSurface(moves[k].from, 0.03, moves[k].color_from, &cloud_a);
    testing::AddBoxSurface(moves[k].to, 0.03, moves[k].color_to, &b);
    a_objects.push_back(Object(moves[k].from, 0, 0));
    b_objects.push_back(Object(b_from_a.Apply(moves[k].to), 0, 0));
  }
  // B lists its objects in another order than A.
  std::swap(b_objects[0], b_objects[1]);
  const PointCloud cloud_b = b_from_a.Apply(b);
  const Reidentifier blind = [](const std::vector<Detection>& x, const std::vector<Detection>& y) {
    return MakeMatchResult(Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(x.size()), static_cast<Eigen::Index>(y.size()), 0.5), {});
  };
  ChangeStepOptions options;
  const TourGeometry geometry_a(cloud_a, options.geometry), geometry_b(cloud_b, options.geometry);
  const TourChanges changes = DetectChanges(a_objects, b_objects, blind, &geometry_a, &geometry_b, options);
  ASSERT_TRUE(changes.aligned) << changes.registration.BriefReport();
  std::map<int, ObjectChange> of_a, of_b;
  for (const ObjectChange& c : changes.changes) {
    if (c.index_a >= 0) of_a[c.index_a] = c;
    if (c.index_b >= 0) of_b[c.index_b] = c;
  }
  EXPECT_EQ(of_a[0].state, ObjectState::kMoved);
  EXPECT_EQ(of_a[0].index_b, 1);
  EXPECT_EQ(of_a[1].state, ObjectState::kMoved);
  EXPECT_EQ(of_a[1].index_b, 0);
  EXPECT_EQ(of_a[2].state, ObjectState::kRemoved);
  EXPECT_EQ(of_b[2].state, ObjectState::kAdded);
  // Without the gates the blind matcher's equal scores pair all three, the repainted one too.
  options.change.reid_max_size_ratio = 100.0;
  options.change.reid_max_chroma_distance = 2.0;
  options.change.reid_max_brightness_ratio = 100.0;
  int moved = 0;
  for (const ObjectChange& c : DetectChanges(a_objects, b_objects, blind, &geometry_a, &geometry_b, options).changes) {
    moved += c.state == ObjectState::kMoved;
  }
  EXPECT_EQ(moved, 3);
  // A matcher sure of the repainted pair, in its match of all objects and of those that left: the gates
  // still hold it apart.
  const Reidentifier sure = [](const std::vector<Detection>& x, const std::vector<Detection>& y) {
    Eigen::MatrixXd scores =
        Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(x.size()), static_cast<Eigen::Index>(y.size()), 0.1);
    std::vector<std::pair<int, int>> pairs;
    for (size_t i = 0; i < x.size(); ++i) {
      for (size_t j = 0; j < y.size(); ++j) {
        if (x[i].box.size.x() == 0.5 && y[j].box.size.x() == 0.5) {
          scores(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = 1.0;
          pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
        }
      }
    }
    return MakeMatchResult(scores, pairs);
  };
  options.change = ChangeOptions();
  for (const ObjectChange& c : DetectChanges(a_objects, b_objects, sure, &geometry_a, &geometry_b, options).changes) {
    if (c.index_a == 2) {
      EXPECT_EQ(c.state, ObjectState::kRemoved);
    }
  }
  options.change.reid_max_size_ratio = 0.5;
  EXPECT_THROW(options.Check(), OptionsError);
  options.change.reid_max_size_ratio = 1.3;
  options.change.reid_max_brightness_ratio = 0.9;
  EXPECT_THROW(options.Check(), OptionsError);
}

// One object moves, and its box in tour B is 1.5 times as tall and its points' chromaticity 0.09 off (what
// it stands on taken in): beyond the tests, within them widened. A matcher sure of the pair (score at least
// reid_sure_score) makes it moved; a blind one, or no widening, leaves it removed and added.
TEST(DetectChangesTest, WidensTheSizeAndColourTestsForAPairTheMatcherIsSureOf) {
  const Yaw3d b_from_a(-0.3, Eigen::Vector3d(1.0, 2.0, 0.0));
  Box3 from, to;
  from.center = Eigen::Vector3d(2.0, 3.0, 0.2);
  from.size = Eigen::Vector3d(0.4, 0.4, 0.4);
  to.center = Eigen::Vector3d(6.5, 1.5, 0.3);
  to.size = Eigen::Vector3d(0.4, 0.4, 0.6);
  PointCloud cloud_a = testing::MakeFlatCloud(true), b = testing::MakeFlatCloud(false);
  testing::AddBoxSurface(from, 0.03, Rgb(220, 30, 30), &cloud_a);
  testing::AddBoxSurface(to, 0.03, Rgb(200, 45, 35), &b);
  const PointCloud cloud_b = b_from_a.Apply(b);
  const std::vector<Detection> a_objects = {Object(from, 0, 0)}, b_objects = {Object(b_from_a.Apply(to), 0, 0)};
  auto scoring = [](double score) -> Reidentifier {
    return [score](const std::vector<Detection>& x, const std::vector<Detection>& y) {
      return MakeMatchResult(
          Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(x.size()), static_cast<Eigen::Index>(y.size()), score),
          {});
    };
  };
  ChangeStepOptions options;
  const TourGeometry geometry_a(cloud_a, options.geometry), geometry_b(cloud_b, options.geometry);
  auto states = [&](double score) {
    const TourChanges changes = DetectChanges(a_objects, b_objects, scoring(score), &geometry_a, &geometry_b, options);
    EXPECT_TRUE(changes.aligned) << changes.registration.BriefReport();
    std::vector<ObjectState> out;
    for (const ObjectChange& c : changes.changes) out.push_back(c.state);
    std::sort(out.begin(), out.end());
    return out;
  };
  std::vector<ObjectState> split = {ObjectState::kAdded, ObjectState::kRemoved};
  std::sort(split.begin(), split.end());
  EXPECT_EQ(states(0.95), std::vector<ObjectState>{ObjectState::kMoved});
  EXPECT_EQ(states(0.5), split);
  options.change.reid_sure_widening = 1.0;
  EXPECT_EQ(states(0.95), split);
  options.change.reid_sure_widening = 2.0;
  options.change.reid_sure_score = 0.99;
  EXPECT_EQ(states(0.95), split);
  options.change.reid_sure_widening = 0.5;
  EXPECT_THAT([&] { options.Check(); },
              ThrowsMessage<OptionsError>(HasSubstr("ChangeOptions.reid_sure_widening")));
}

// One object moves, and the detector calls it label 0 in tour A and label 1 in tour B. It is moved when one
// of the detections gives the other's label reid_other_label_probability or more, else removed and added.
TEST(DetectChangesTest, PairsObjectsOfTwoLabelsOnlyWhereTheDetectorGivesBoth) {
  const Yaw3d b_from_a(0.6, Eigen::Vector3d(2.0, -1.0, 0.0));
  const testing::MovedCubeFlat flat = testing::MakeMovedCubeFlat(false);
  const PointCloud& cloud_a = flat.cloud_a;
  const PointCloud cloud_b = b_from_a.Apply(flat.cloud_b);
  std::vector<Detection> a_objects = {Object(flat.from, 0, 0)}, b_objects = {Object(b_from_a.Apply(flat.to), 1, 0)};
  const Reidentifier blind = [](const std::vector<Detection>& x, const std::vector<Detection>& y) {
    return MakeMatchResult(Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(x.size()), static_cast<Eigen::Index>(y.size()), 0.5), {});
  };
  ChangeStepOptions options;
  const TourGeometry geometry_a(cloud_a, options.geometry), geometry_b(cloud_b, options.geometry);
  auto states = [&]() {
    std::vector<ObjectState> out;
    const TourChanges changes = DetectChanges(a_objects, b_objects, blind, &geometry_a, &geometry_b, options);
    EXPECT_TRUE(changes.aligned) << changes.registration.BriefReport();
    for (const ObjectChange& c : changes.changes) out.push_back(c.state);
    std::sort(out.begin(), out.end());
    return out;
  };
  std::vector<ObjectState> split = {ObjectState::kAdded, ObjectState::kRemoved};
  std::sort(split.begin(), split.end());
  EXPECT_EQ(states(), split);  // no class probabilities: the labels alone, which differ
  a_objects[0].class_probabilities = {0.7f, 0.3f, 0.0f};
  EXPECT_EQ(states(), std::vector<ObjectState>{ObjectState::kMoved});
  a_objects[0].class_probabilities = {0.95f, 0.05f, 0.0f};
  EXPECT_EQ(states(), split);
  b_objects[0].class_probabilities = {0.2f, 0.8f, 0.0f};  // B's detection gives A's label 0.2
  EXPECT_EQ(states(), std::vector<ObjectState>{ObjectState::kMoved});
  options.change.reid_other_label_probability = 0.0;
  EXPECT_EQ(states(), split);
  options.change.reid_same_label = false;
  EXPECT_EQ(states(), std::vector<ObjectState>{ObjectState::kMoved});
  options.change.reid_other_label_probability = 1.5;
  try {
    options.Check();
    ADD_FAILURE() << "expected an OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("ChangeOptions.reid_other_label_probability"));
  }
}

// The first tour never enters the wing; between the tours one object moves from the hall into the wing,
// where the second tour detects it. Its old place is seen empty and its new place was never seen by the
// first tour: it is moved, and without reid_not_seen it was removed and, in the wing, unobserved.
TEST(DetectChangesTest, PairsWhatLeftWithWhatTheOtherTourNeverSaw) {
  const Yaw3d b_from_a(-0.4, Eigen::Vector3d(-1.0, 3.0, 0.0));
  const Box3 from = Cube(6.5, 3.0), to = Cube(1.5, 6.0), stays = Cube(1.5, 1.0);
  PointCloud cloud_a = testing::MakeFlatCloud(false), b = testing::MakeFlatCloud(true);
  testing::AddBoxSurface(from, 0.03, Rgb(30, 200, 60), &cloud_a);
  testing::AddBoxSurface(stays, 0.03, Rgb(200, 40, 40), &cloud_a);
  testing::AddBoxSurface(to, 0.03, Rgb(30, 200, 60), &b);
  testing::AddBoxSurface(stays, 0.03, Rgb(200, 40, 40), &b);
  const PointCloud cloud_b = b_from_a.Apply(b);
  const std::vector<Detection> a_objects = {Object(from, 0, 0), Object(stays, 1, 1)};
  const std::vector<Detection> b_objects = {Object(b_from_a.Apply(stays), 1, 1), Object(b_from_a.Apply(to), 0, 0)};
  ChangeStepOptions options;
  const TourGeometry geometry_a(cloud_a, options.geometry), geometry_b(cloud_b, options.geometry);
  auto states = [&](const ChangeStepOptions& o) {
    const TourChanges changes = DetectChanges(a_objects, b_objects, L2(), &geometry_a, &geometry_b, o);
    EXPECT_TRUE(changes.aligned) << changes.registration.BriefReport();
    std::vector<std::tuple<int, int, ObjectState>> out;
    for (const ObjectChange& c : changes.changes) out.emplace_back(c.index_a, c.index_b, c.state);
    std::sort(out.begin(), out.end());
    return out;
  };
  using Row = std::tuple<int, int, ObjectState>;
  EXPECT_EQ(states(options), (std::vector<Row>{{0, 1, ObjectState::kMoved}, {1, 0, ObjectState::kUnchanged}}));
  options.change.reid_not_seen = false;
  EXPECT_EQ(states(options), (std::vector<Row>{{-1, 1, ObjectState::kUnobserved},
                                               {0, -1, ObjectState::kRemoved},
                                               {1, 0, ObjectState::kUnchanged}}));
}

TEST(DetectChangesTest, WithoutAVerifiedAlignmentEveryObjectIsUnobserved) {
  const Revisit r = MakeRevisit();
  const ChangeStepOptions options;
  // No clouds: nothing can be verified, whatever the objects propose.
  const TourChanges blind = DetectChanges(r.a, r.b, L2(), nullptr, nullptr, options);
  EXPECT_FALSE(blind.aligned);
  EXPECT_EQ(blind.b_from_a.translation, Eigen::Vector3d::Zero());
  int a_seen = 0, b_seen = 0;
  for (const ObjectChange& c : blind.changes) {
    EXPECT_EQ(c.state, ObjectState::kUnobserved);
    EXPECT_EQ(c.basis, ChangeBasis::kUnaligned);
    a_seen += c.index_a >= 0;
    b_seen += c.index_b >= 0;
  }
  EXPECT_EQ(a_seen, 5);
  EXPECT_EQ(b_seen, 3);
  // A tour of another place: the structure supports no transform.
  PointCloud elsewhere;
  for (int k = 0; k < 20000; ++k) elsewhere.Add(Eigen::Vector3f(0.01f * (k % 100), 0.01f * (k / 100), 0.0f), Rgb(1, 2, 3));
  const TourGeometry geometry_a(r.cloud_a, options.geometry), geometry_b(elsewhere, options.geometry);
  EXPECT_FALSE(DetectChanges(r.a, r.b, L2(), &geometry_a, &geometry_b, options).aligned);
}

TEST(PairInPlaceTest, PairsByOverlapThenByDistanceWithinALabel) {
  const Yaw3d b_from_a(0.3, Eigen::Vector3d(1, 2, 0));
  Box3 second = Cube(3, 0), shifted = Cube(3.2, 0.0);  // 0.3 m boxes 0.2 m apart: IoU 0.2, close, same label
  second.size = shifted.size = Eigen::Vector3d::Constant(0.3);
  const std::vector<Detection> a = {Object(Cube(0, 0), 0, 0), Object(second, 1, 1), Object(Cube(6, 0), 1, 2)};
  Box3 small = Cube(6, 0.2);
  small.size = Eigen::Vector3d(0.1, 0.1, 0.1);  // inside A's third box, another label, far from its centre
  const std::vector<Detection> b = {Object(b_from_a.Apply(shifted), 1, 3), Object(b_from_a.Apply(Cube(0, 0)), 0, 4),
                                    Object(b_from_a.Apply(small), 0, 5)};
  const ChangeOptions options;
  EXPECT_EQ(PairInPlace(a, b, b_from_a, options), (std::vector<std::pair<int, int>>{{0, 1}, {1, 0}}));
  ChangeOptions strict;
  strict.in_place_distance_m = 0.0;
  EXPECT_EQ(PairInPlace(a, b, b_from_a, strict), (std::vector<std::pair<int, int>>{{0, 1}}));
}

}  // namespace
}  // namespace smnet::match
