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
    episode.objects.push_back(truth);
  };
  add(1, ObjectState::kUnchanged, true, true, BoxAt(0, 0), episode.b_from_a.Apply(BoxAt(0, 0)));
  add(2, ObjectState::kMoved, true, true, BoxAt(3, 0), BoxAt(5, 5));
  add(3, ObjectState::kRemoved, true, false, BoxAt(0, 4), Box3());
  add(4, ObjectState::kAdded, false, true, Box3(), BoxAt(-5, -5));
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

TEST(ReportTruthTest, PairsObjectsByPlaceAndCountsAgreement) {
  const sim::Episode episode = SmallEpisode();
  const Box3 unchanged = episode.b_from_a.Apply(BoxAt(0, 0)), moved = BoxAt(5, 5);
  const Box3 removed = episode.b_from_a.Apply(BoxAt(0, 4)), spurious = BoxAt(20, 20);
  proto::ChangeReport report;
  report.objects = {Change(10, ObjectState::kUnchanged, &unchanged, &unchanged),
                    Change(11, ObjectState::kAdded, nullptr, &moved),  // a moved object reported as added
                    Change(12, ObjectState::kRemoved, &removed, nullptr),
                    Change(13, ObjectState::kAdded, nullptr, &spurious)};
  const ReportAgreement agreement = CompareReportWithTruth(report, episode);
  ASSERT_EQ(agreement.rows.size(), 4u);  // the unseen object is left out
  EXPECT_EQ(agreement.rows[0].uid, 10u);
  EXPECT_TRUE(agreement.rows[0].agrees);
  EXPECT_TRUE(agreement.rows[1].found);
  EXPECT_FALSE(agreement.rows[1].agrees);
  EXPECT_TRUE(agreement.rows[2].agrees);
  EXPECT_FALSE(agreement.rows[3].found);
  EXPECT_EQ(agreement.unpaired_report_objects, 1);
  EXPECT_EQ(agreement.num_agree(), 2);
  EXPECT_DOUBLE_EQ(agreement.Fraction(), 0.5);
  EXPECT_DOUBLE_EQ(agreement.FractionByState()[static_cast<size_t>(ObjectState::kMoved)], 0.0);
  EXPECT_THAT(agreement.Table(), ::testing::HasSubstr("agreement: 2 of 4 observed objects"));
  // Per true state in the order of ObjectState; unobserved, which no truth has, is NaN and not printed.
  EXPECT_TRUE(std::isnan(agreement.FractionByState()[static_cast<size_t>(ObjectState::kUnobserved)]));
  EXPECT_THAT(agreement.Table(),
              ::testing::HasSubstr("; unchanged 100%; moved 0%; added 0%; removed 100%; 1 reported objects"));
}

TEST(ReportTruthTest, AnUnobservedReportDisagreesWithEveryTruth) {
  const sim::Episode episode = SmallEpisode();
  const Box3 moved = BoxAt(5, 5);
  proto::ChangeReport report;
  report.objects = {Change(11, ObjectState::kUnobserved, nullptr, &moved)};
  const ReportAgreement agreement = CompareReportWithTruth(report, episode);
  ASSERT_EQ(agreement.rows.size(), 4u);
  EXPECT_TRUE(agreement.rows[1].found);
  EXPECT_EQ(agreement.rows[1].reported, ObjectState::kUnobserved);
  EXPECT_FALSE(agreement.rows[1].agrees);
  EXPECT_THAT(agreement.Table(), ::testing::ContainsRegex("moved +\\| 11 +unobserved"));
}

}  // namespace
}  // namespace smnet::match
