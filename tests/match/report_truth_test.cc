#include "server/match/tools/report_truth.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace smnet::match {
namespace {

Box3 BoxAt(double x, double y) {
  Box3 box;
  box.center = {x, y, 0.5};
  return box;
}

// Tour B is tour A turned 90 degrees: the true places of removed objects are carried by b_from_a.
sim::Episode SmallEpisode() {
  sim::Episode episode;
  episode.b_from_a = Yaw3d(M_PI / 2, Eigen::Vector3d(1, 0, 0));
  const auto add = [&](int64_t uid, ObjectState state, bool in_a, bool in_b, const Box3& a, const Box3& b) {
    sim::ObjectTruth truth;
    truth.uid = uid;
    truth.label = "chair";
    truth.state = state;
    truth.in_a = in_a;
    truth.in_b = in_b;
    truth.box_a = a;
    truth.box_b = b;
    truth.observed_a = in_a;
    truth.observed_b = in_b;
    truth.has_place_seen = true;
    truth.place_seen_in_b = in_a;
    truth.place_seen_in_a = in_b;
    episode.objects.push_back(truth);
  };
  add(1, ObjectState::kUnchanged, true, true, BoxAt(0, 0), episode.b_from_a.Apply(BoxAt(0, 0)));
  add(2, ObjectState::kMoved, true, true, BoxAt(3, 0), BoxAt(5, 5));
  add(3, ObjectState::kRemoved, true, false, BoxAt(0, 4), Box3());
  add(4, ObjectState::kAdded, false, true, Box3(), BoxAt(-5, -5));
  // Object 6 stayed where tour B never looked, so B did not observe it either.
  add(6, ObjectState::kUnchanged, true, true, BoxAt(-4, 2), episode.b_from_a.Apply(BoxAt(-4, 2)));
  episode.objects.back().observed_b = false;
  episode.objects.back().place_seen_in_b = false;
  sim::ObjectTruth unseen;
  unseen.uid = 5;
  unseen.box_a = BoxAt(9, 9);
  episode.objects.push_back(unseen);
  return episode;
}

proto::ObjectChange Change(uint64_t uid, ObjectState state, const Box3* before, const Box3* after) {
  proto::ObjectChange change;
  change.uid = uid;
  change.state = state;
  change.has_before = before != nullptr;
  if (before) change.before = *before;
  change.has_after = after != nullptr;
  if (after) change.after = *after;
  return change;
}

TEST(ReportTruthTest, PairsObjectsByPlaceAndScoresStateAndIdentity) {
  const sim::Episode episode = SmallEpisode();
  const Box3 unchanged = episode.b_from_a.Apply(BoxAt(0, 0)), moved_from = episode.b_from_a.Apply(BoxAt(3, 0));
  const Box3 moved_to = BoxAt(5, 5), removed = episode.b_from_a.Apply(BoxAt(0, 4)), spurious = BoxAt(20, 20);
  const Box3 unseen = episode.b_from_a.Apply(BoxAt(-4, 2));
  proto::ChangeReport report;
  report.objects = {Change(10, ObjectState::kUnchanged, &unchanged, &unchanged),
                    Change(11, ObjectState::kMoved, &moved_from, &moved_to),
                    Change(12, ObjectState::kRemoved, &removed, nullptr),
                    Change(13, ObjectState::kAdded, nullptr, &spurious),
                    Change(14, ObjectState::kUnobserved, &unseen, nullptr)};
  const ReportAgreement agreement = CompareReportWithTruth(report, episode);
  ASSERT_EQ(agreement.rows.size(), 5u);  // the object neither tour observed is left out
  EXPECT_EQ(agreement.rows[0].uid, 10u);
  EXPECT_TRUE(agreement.rows[0].agrees);
  EXPECT_TRUE(agreement.rows[1].agrees);  // moved, from its place in A to its place in B
  EXPECT_TRUE(agreement.rows[2].agrees);
  EXPECT_FALSE(agreement.rows[3].found);  // the added object was not reported
  EXPECT_TRUE(agreement.rows[4].unobserved_right);
  EXPECT_TRUE(agreement.rows[4].agrees);
  EXPECT_EQ(agreement.num_phantoms(), 1);
  EXPECT_EQ(agreement.reported[3].cause, PhantomCause::kOnNothing);
  EXPECT_EQ(agreement.num_agree(), 4);
  EXPECT_DOUBLE_EQ(agreement.Fraction(), 0.8);
  EXPECT_DOUBLE_EQ(agreement.FractionByState()[static_cast<size_t>(ObjectState::kAdded)], 0.0);
  EXPECT_DOUBLE_EQ(agreement.FractionByState()[static_cast<size_t>(ObjectState::kUnobserved)], 1.0);
  EXPECT_THAT(agreement.Table(), ::testing::HasSubstr("agreement: 4 of 5 observed objects"));
  EXPECT_THAT(agreement.Table(), ::testing::HasSubstr("1 of 5 reported objects match no true object"));
}

TEST(ReportTruthTest, AMoveNeedsBothPlacesAndUnobservedIsRightOnlyWhereThePlaceWasNotSeen) {
  const sim::Episode episode = SmallEpisode();
  const Box3 moved_to = BoxAt(5, 5), wrong_from = BoxAt(-20, 3), unchanged = episode.b_from_a.Apply(BoxAt(0, 0));
  proto::ChangeReport report;
  report.objects = {Change(11, ObjectState::kAdded, nullptr, &moved_to),  // a moved object reported as added
                    Change(10, ObjectState::kUnobserved, nullptr, &unchanged)};
  ReportAgreement agreement = CompareReportWithTruth(report, episode);
  EXPECT_TRUE(agreement.rows[1].found);
  EXPECT_FALSE(agreement.rows[1].agrees);
  EXPECT_FALSE(agreement.rows[0].agrees);  // B saw object 1's place: unobserved is wrong there
  report.objects = {Change(11, ObjectState::kMoved, &wrong_from, &moved_to)};  // paired with another object of A
  agreement = CompareReportWithTruth(report, episode);
  EXPECT_TRUE(agreement.rows[1].found);
  EXPECT_FALSE(agreement.rows[1].agrees);
}

TEST(ReportTruthTest, NamesWhyEachPhantomMatchesNoObservedObject) {
  sim::Episode episode = SmallEpisode();
  episode.objects.back().in_a = true;  // object 5, which neither tour observed, stood at (9, 9) in A
  const Box3 moved_from = episode.b_from_a.Apply(BoxAt(3, 0)), moved_to = BoxAt(5, 5);
  const Box3 off_added = BoxAt(-5.8, -5), unobserved = episode.b_from_a.Apply(BoxAt(9, 9)), nothing = BoxAt(20, 20);
  proto::ChangeReport report;
  report.objects = {Change(11, ObjectState::kRemoved, &moved_from, nullptr),  // a move reported twice
                    Change(12, ObjectState::kAdded, nullptr, &moved_to),
                    Change(13, ObjectState::kAdded, nullptr, &off_added),  // IoU 0.11 with object 4
                    Change(14, ObjectState::kRemoved, &unobserved, nullptr),
                    Change(15, ObjectState::kAdded, nullptr, &nothing)};
  const ReportAgreement agreement = CompareReportWithTruth(report, episode);
  ASSERT_EQ(agreement.reported.size(), 5u);
  const bool first_paired = !agreement.reported[0].phantom();
  EXPECT_NE(first_paired, !agreement.reported[1].phantom());  // the moved object takes one of its two reports
  EXPECT_EQ(agreement.reported[first_paired ? 1 : 0].cause, PhantomCause::kSecondReport);
  EXPECT_EQ(agreement.reported[2].cause, PhantomCause::kMisplaced);
  EXPECT_EQ(agreement.reported[3].cause, PhantomCause::kUnobservedObject);
  EXPECT_EQ(agreement.reported[4].cause, PhantomCause::kOnNothing);
  EXPECT_EQ(agreement.num_phantoms(), 4);
  ChangeScore score;
  score.Add(agreement);
  EXPECT_EQ(score.Phantoms(PhantomCause::kMisplaced, ObjectState::kAdded), 1);
  EXPECT_EQ(score.Phantoms(PhantomCause::kUnobservedObject, ObjectState::kRemoved), 1);
  EXPECT_EQ(score.Phantoms(PhantomCause::kOnNothing, ObjectState::kAdded), 1);
  EXPECT_EQ(score.Phantoms(PhantomCause::kNotPhantom, ObjectState::kRemoved) +
                score.Phantoms(PhantomCause::kNotPhantom, ObjectState::kAdded),
            1);
  EXPECT_THAT(score.Markdown("test"), ::testing::HasSubstr("| on nothing | 0 | 0 | 1 | 0 | 0 | 1 |"));
  EXPECT_THAT(score.Json(), ::testing::HasSubstr("\"second_report\""));
}

TEST(ChangeScoreTest, AccuracyPrecisionRecallPhantomsAndReliability) {
  const sim::Episode episode = SmallEpisode();
  const Box3 unchanged = episode.b_from_a.Apply(BoxAt(0, 0)), removed = episode.b_from_a.Apply(BoxAt(0, 4));
  const Box3 spurious = BoxAt(20, 20);
  proto::ChangeReport report;
  report.objects = {Change(10, ObjectState::kUnchanged, &unchanged, &unchanged),
                    Change(12, ObjectState::kUnchanged, &removed, &removed),  // wrong: it was removed
                    Change(13, ObjectState::kAdded, nullptr, &spurious)};
  report.objects[0].confidence = 0.95;
  report.objects[1].confidence = 0.95;
  report.objects[2].confidence = 0.35;
  ChangeScore score;
  score.Add(CompareReportWithTruth(report, episode));
  EXPECT_EQ(score.episodes(), 1);
  EXPECT_EQ(score.objects(), 5);
  EXPECT_DOUBLE_EQ(score.Accuracy(), 0.2);
  EXPECT_DOUBLE_EQ(score.Precision(ObjectState::kUnchanged), 0.5);
  EXPECT_DOUBLE_EQ(score.Precision(ObjectState::kAdded), 0.0);
  EXPECT_TRUE(std::isnan(score.Precision(ObjectState::kMoved)));
  EXPECT_DOUBLE_EQ(score.Recall(ObjectState::kUnchanged), 0.5);  // objects 1 and 6
  EXPECT_DOUBLE_EQ(score.Recall(ObjectState::kRemoved), 0.0);
  EXPECT_DOUBLE_EQ(score.PhantomFraction(), 1.0 / 3.0);
  EXPECT_EQ(score.confidence_counts()[9], 2);
  EXPECT_EQ(score.confidence_right()[9], 1);
  // |0.95 - 0.5| for two objects, |0.35 - 0| for one.
  EXPECT_NEAR(score.CalibrationError(), (2 * 0.45 + 0.35) / 3.0, 1e-12);
  EXPECT_NEAR(score.BrierScore(), (0.05 * 0.05 + 0.95 * 0.95 + 0.35 * 0.35) / 3.0, 1e-12);
  // The confusion table: one unchanged object reported unchanged, the removed one reported unchanged, and
  // every observed object in exactly one cell.
  EXPECT_EQ(score.Confusion(ObjectState::kUnchanged, static_cast<int>(ObjectState::kUnchanged)), 1);
  EXPECT_EQ(score.Confusion(ObjectState::kRemoved, static_cast<int>(ObjectState::kUnchanged)), 1);
  int64_t cells = 0;
  for (int t = 0; t < kNumObjectStates; ++t) {
    for (int c = 0; c <= ChangeScore::kNotReportedColumn; ++c) cells += score.Confusion(static_cast<ObjectState>(t), c);
  }
  EXPECT_EQ(cells, score.objects());
  EXPECT_THAT(score.Markdown("test"), ::testing::HasSubstr("| true state \\ reported |"));
  EXPECT_THAT(score.Markdown("test"), ::testing::HasSubstr("Object-level change accuracy **0.200**"));
  EXPECT_THAT(score.Json(), ::testing::HasSubstr("\"format\": \"smnet.change_score\""));
}

}  // namespace
}  // namespace smnet::match
