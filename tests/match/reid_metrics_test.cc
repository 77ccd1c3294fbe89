#include "server/match/reid_metrics.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/box_iou.h"
#include "common/error.h"

namespace smnet::match {
namespace {

using ::testing::HasSubstr;

constexpr double kDegrees = M_PI / 180.0;

TruthObject Truth(int64_t uid, ObjectState state, bool observed_a, bool observed_b) {
  TruthObject object;
  object.uid = uid;
  object.state = state;
  object.observed_a = observed_a;
  object.observed_b = observed_b;
  return object;
}

// The hand-computed episode of the tests below.
//   truth: 1 unchanged, 2 moved, 3 removed, 4 added, 5 unchanged seen by tour A only, 6 moved but missed by
//          A's detector.
//   A detections: uids 1, 2, 3, false positive, 5.   B detections: uids 2, 1, 4, 6, false positive.
//   pairs (A, B): (0, 1) right, (1, 3) wrong, (3, 0) false positive with uid 2; unmatched A 2, 4; B 2, 4.
ReidEpisode HandEpisode() {
  ReidEpisode episode;
  episode.truth = {Truth(1, ObjectState::kUnchanged, true, true),  Truth(2, ObjectState::kMoved, true, true),
                   Truth(3, ObjectState::kRemoved, true, false),   Truth(4, ObjectState::kAdded, false, true),
                   Truth(5, ObjectState::kUnchanged, true, false), Truth(6, ObjectState::kMoved, true, true)};
  episode.identity_a = {1, 2, 3, -1, 5};
  episode.identity_b = {2, 1, 4, 6, -1};
  Eigen::MatrixXd scores = Eigen::MatrixXd::Zero(5, 5);
  // Query B0 (uid 2, counterpart A1): A0 ties A1 and comes first by index, A3 is higher: rank 3.
  scores.col(0) << 0.8, 0.8, 0.1, 0.85, 0.0;
  // Query B1 (uid 1, counterpart A0): A2 ties A0 but comes after it: rank 1.
  scores.col(1) << 0.5, 0.2, 0.5, 0.1, 0.3;
  episode.match = MakeMatchResult(scores, {{0, 1}, {1, 3}, {3, 0}});
  const auto change = [](int a, int b, ObjectState state) {
    ObjectChange c;
    c.index_a = a;
    c.index_b = b;
    c.state = state;
    return c;
  };
  episode.changes = {change(0, 1, ObjectState::kUnchanged), change(1, 3, ObjectState::kMoved),
                     change(3, 0, ObjectState::kUnchanged), change(2, -1, ObjectState::kRemoved),
                     change(4, -1, ObjectState::kRemoved),  change(-1, 2, ObjectState::kAdded),
                     change(-1, 4, ObjectState::kAdded)};
  AlignmentResult alignment;
  alignment.ok = true;
  alignment.b_from_a = Yaw3d(0.1, Eigen::Vector3d(1.0, 2.0, 0.0));
  episode.alignment = alignment;
  episode.true_b_from_a = Yaw3d(0.1 + 1.0 * kDegrees, Eigen::Vector3d(1.0, 2.3, 0.0));
  return episode;
}

void ExpectValues(const EpisodeMetrics& m, ReidMetric metric, const std::vector<double>& by_group) {
  ASSERT_EQ(by_group.size(), static_cast<size_t>(kNumReidGroups));
  for (int g = 0; g < kNumReidGroups; ++g) {
    const double value = m.at(metric, static_cast<ReidGroup>(g));
    const std::string where = std::string(ReidMetricName(metric)) + " " + ReidGroupName(static_cast<ReidGroup>(g));
    if (std::isnan(by_group[g])) {
      EXPECT_TRUE(std::isnan(value)) << where << " = " << value;
    } else {
      EXPECT_NEAR(value, by_group[g], 1e-12) << where;
    }
  }
}

const double kNaN = std::nan("");

TEST(EvaluateEpisodeTest, RankAndAveragePrecisionOfTheQueries) {
  const EpisodeMetrics m = EvaluateEpisode(HandEpisode());
  // Groups: all, unchanged, moved, added, removed, unobserved (no truth has it: always NaN). Queries: B1
  // (unchanged, rank 1) and B0 (moved, rank 3).
  ExpectValues(m, ReidMetric::kRank1, {0.5, 1.0, 0.0, kNaN, kNaN, kNaN});
  ExpectValues(m, ReidMetric::kRank5, {1.0, 1.0, 1.0, kNaN, kNaN, kNaN});
  ExpectValues(m, ReidMetric::kMeanAveragePrecision, {(1.0 + 1.0 / 3.0) / 2.0, 1.0, 1.0 / 3.0, kNaN, kNaN, kNaN});
}

TEST(EvaluateEpisodeTest, MatchingAccuracyOverTheObjectsOfB) {
  // B0 (moved) paired with a false positive: wrong; B1 (unchanged) with its counterpart: right; B2 (added)
  // unmatched: right; B3 (moved, no A detection) paired: wrong; B4 is a false positive and not counted.
  ExpectValues(EvaluateEpisode(HandEpisode()), ReidMetric::kMatchingAccuracy, {0.5, 1.0, 0.0, 1.0, kNaN, kNaN});
}

TEST(EvaluateEpisodeTest, JointMetricsOverTuples) {
  // Ground truth: (1,1) (2,2) (6,6) (3,-) (5,-) (-,4). Predicted: (1,1) TP, (2,6) FP, (fp,2) FP, (3,-) TP,
  // (5,-) TP, (-,4) TP, (-,fp) FP. TP 4, FP 3, FN 2.
  const EpisodeMetrics m = EvaluateEpisode(HandEpisode());
  ExpectValues(m, ReidMetric::kJointAccuracy, {4.0 / 9.0, 1.0, 0.0, 1.0, 1.0, kNaN});
  ExpectValues(m, ReidMetric::kJointPrecision, {4.0 / 7.0, 1.0, 0.0, 1.0, 1.0, kNaN});
  ExpectValues(m, ReidMetric::kJointRecall, {4.0 / 6.0, 1.0, 0.0, 1.0, 1.0, kNaN});
}

TEST(EvaluateEpisodeTest, AnObjectDetectedButNotFlaggedObservedStillCounts) {
  ReidEpisode episode = HandEpisode();
  episode.truth[4].observed_a = false;  // uid 5: detected in A all the same, so (5, -) stays a truth tuple
  episode.truth[5].observed_a = false;  // uid 6: neither observed nor detected in A: its tuple is (-, 6)
  // Predicted (2, 6) is still wrong; the truth tuples are (1,1) (2,2) (3,-) (5,-) (-,4) (-,6): TP 4, FP 3,
  // FN 2 as before, and B3 (uid 6) has no counterpart either way.
  const EpisodeMetrics m = EvaluateEpisode(episode);
  ExpectValues(m, ReidMetric::kJointAccuracy, {4.0 / 9.0, 1.0, 0.0, 1.0, 1.0, kNaN});
  // Unobserved everywhere, uid 5 undetected: no truth tuple at all.
  episode.truth[4].observed_a = false;
  episode.identity_a[4] = -1;
  const EpisodeMetrics fewer = EvaluateEpisode(episode);
  // Now (fp, -) replaces (5, -): TP 3, FP 4, FN 2 (truth 5 tuples); unchanged: TP 1 of truth 1, FP 0.
  ExpectValues(fewer, ReidMetric::kJointAccuracy, {3.0 / 9.0, 1.0, 0.0, 1.0, 1.0, kNaN});
  ExpectValues(fewer, ReidMetric::kJointRecall, {3.0 / 5.0, 1.0, 0.0, 1.0, 1.0, kNaN});
}

TEST(EvaluateEpisodeTest, ChangeStateAccuracyAndAlignment) {
  // B0 (moved) said unchanged: wrong; B1 unchanged, B2 added, B3 moved: right; A2 (removed) said removed.
  const EpisodeMetrics m = EvaluateEpisode(HandEpisode());
  ExpectValues(m, ReidMetric::kStateAccuracy, {0.8, 1.0, 0.5, 1.0, 1.0, kNaN});
  ExpectValues(m, ReidMetric::kAlignmentSuccess, {1.0, kNaN, kNaN, kNaN, kNaN, kNaN});
  ExpectValues(m, ReidMetric::kYawErrorDeg, {1.0, kNaN, kNaN, kNaN, kNaN, kNaN});
  ExpectValues(m, ReidMetric::kTranslationErrorM, {0.3, kNaN, kNaN, kNaN, kNaN, kNaN});

  ReidEpisode failed = HandEpisode();
  failed.alignment->ok = false;
  failed.changes.clear();
  const EpisodeMetrics f = EvaluateEpisode(failed);
  ExpectValues(f, ReidMetric::kAlignmentSuccess, {0.0, kNaN, kNaN, kNaN, kNaN, kNaN});
  ExpectValues(f, ReidMetric::kYawErrorDeg, {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN});
  ExpectValues(f, ReidMetric::kStateAccuracy, {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN});
  failed.alignment.reset();
  ExpectValues(EvaluateEpisode(failed), ReidMetric::kAlignmentSuccess, {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN});
}

TEST(EvaluateEpisodeTest, PerfectDetectionAndMatchingScoresOne) {
  ReidEpisode episode;
  episode.truth = {Truth(7, ObjectState::kUnchanged, true, true), Truth(8, ObjectState::kMoved, true, true),
                   Truth(9, ObjectState::kRemoved, true, false), Truth(10, ObjectState::kAdded, false, true)};
  episode.identity_a = {9, 8, 7};
  episode.identity_b = {7, 10, 8};
  Eigen::MatrixXd scores(3, 3);
  scores << 0.0, 0.0, 0.1, 0.1, 0.0, 0.9, 0.9, 0.2, 0.0;
  episode.match = MakeMatchResult(scores, {{1, 2}, {2, 0}});
  const EpisodeMetrics m = EvaluateEpisode(episode);
  for (const ReidMetric metric : {ReidMetric::kRank1, ReidMetric::kMeanAveragePrecision, ReidMetric::kMatchingAccuracy,
                                  ReidMetric::kJointAccuracy, ReidMetric::kJointPrecision, ReidMetric::kJointRecall}) {
    EXPECT_EQ(m.at(metric, ReidGroup::kAll), 1.0) << ReidMetricName(metric);
  }
}

void ExpectEvaluateFails(const ReidEpisode& episode, const std::string& message) {
  try {
    EvaluateEpisode(episode);
    ADD_FAILURE() << "expected an InputError with '" << message << "'";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(message));
  }
}

TEST(EvaluateEpisodeTest, RejectsInconsistentInputs) {
  ReidEpisode episode = HandEpisode();
  episode.truth[1].uid = 1;
  ExpectEvaluateFails(episode, "truth[1] (uid 1): uid repeats");
  episode = HandEpisode();
  episode.truth[2].observed_b = true;
  ExpectEvaluateFails(episode, "truth[2] (uid 3): removed but observed by the other tour");
  episode = HandEpisode();
  episode.identity_a[3] = 4;
  ExpectEvaluateFails(episode, "identity_a[3] = 4: the object is added, not in layout A");
  episode = HandEpisode();
  episode.identity_b[4] = 77;
  ExpectEvaluateFails(episode, "identity_b[4] = 77: not -1 and not the uid of a ground-truth object");
  episode = HandEpisode();
  episode.identity_b[4] = 2;
  ExpectEvaluateFails(episode, "identity_b[4] = 2: also identity_b[0]");
  episode = HandEpisode();
  episode.identity_b.pop_back();
  ExpectEvaluateFails(episode, "EvaluateEpisode: MatchResult: scores are 5 x 5, expected 5 x 4");
  episode = HandEpisode();
  episode.changes.pop_back();
  ExpectEvaluateFails(episode, "changes: no state for B detection 4");
  episode = HandEpisode();
  episode.changes[0].state = ObjectState::kAdded;
  ExpectEvaluateFails(episode, "changes[0]: state added does not fit its indices");
  episode = HandEpisode();
  episode.changes[0].state = ObjectState::kUnobserved;  // a pair: both tours saw it
  ExpectEvaluateFails(episode, "changes[0]: state unobserved does not fit its indices");
  episode = HandEpisode();
  episode.truth[0].state = ObjectState::kUnobserved;
  ExpectEvaluateFails(episode, "truth[0] (uid 1): unobserved is not a ground-truth state");
}

TEST(EvaluateEpisodeTest, AnUnobservedPredictionOfOneSideIsAWrongState) {
  // A2 (removed) said unobserved, B2 (added) too: of the five counted detections B1 and B3 stay right.
  ReidEpisode episode = HandEpisode();
  episode.changes[3].state = ObjectState::kUnobserved;
  episode.changes[5].state = ObjectState::kUnobserved;
  const EpisodeMetrics m = EvaluateEpisode(episode);
  ExpectValues(m, ReidMetric::kStateAccuracy, {0.4, 1.0, 0.5, 0.0, 0.0, kNaN});
  // The other metrics do not look at the states.
  ExpectValues(m, ReidMetric::kMatchingAccuracy, {0.5, 1.0, 0.0, 1.0, kNaN, kNaN});
}

TEST(ReidAccumulatorTest, MeanAndStandardErrorOverEpisodesWithAValue) {
  ReidAccumulator accumulator;
  for (const double value : {0.5, 1.0, kNaN, 0.0}) {
    EpisodeMetrics m;
    m.at(ReidMetric::kRank1, ReidGroup::kAll) = value;
    m.at(ReidMetric::kRank1, ReidGroup::kMoved) = std::isnan(value) ? 0.25 : kNaN;
    accumulator.Add(m);
  }
  EXPECT_EQ(accumulator.num_episodes(), 4);
  const MeanStderr all = accumulator.Get(ReidMetric::kRank1, ReidGroup::kAll);
  EXPECT_EQ(all.count, 3);
  EXPECT_NEAR(all.mean, 0.5, 1e-12);
  // Sample standard deviation sqrt((0 + 0.25 + 0.25) / 2) = 0.5, over sqrt(3).
  EXPECT_NEAR(all.standard_error, 0.5 / std::sqrt(3.0), 1e-12);
  const MeanStderr single = accumulator.Get(ReidMetric::kRank1, ReidGroup::kMoved);
  EXPECT_EQ(single.count, 1);
  EXPECT_EQ(single.mean, 0.25);
  EXPECT_TRUE(std::isnan(single.standard_error));
  const MeanStderr none = accumulator.Get(ReidMetric::kMeanAveragePrecision, ReidGroup::kAll);
  EXPECT_EQ(none.count, 0);
  EXPECT_TRUE(std::isnan(none.mean));

  const std::vector<ReidColumn> columns = {{ReidMetric::kRank1, ReidGroup::kAll},
                                           {ReidMetric::kRank1, ReidGroup::kMoved},
                                           {ReidMetric::kMeanAveragePrecision, ReidGroup::kAll}};
  EXPECT_EQ(ReidAccumulator::MarkdownHeader(columns),
            "| matcher | rank@1 all | rank@1 moved | mAP all |\n|---|---:|---:|---:|\n");
  EXPECT_EQ(accumulator.MarkdownRow("H-L2", columns), "| H-L2 | 50.00 ± 28.87 | 25.00 | - |\n");
  EXPECT_EQ(ReidAccumulator::CsvHeader(), "label,metric,group,mean,standard_error,episodes\n");
  EXPECT_EQ(accumulator.CsvRows("H-L2"), "H-L2,rank@1,all,0.5,0.288675135,3\nH-L2,rank@1,moved,0.25,,1\n");
  EXPECT_THROW(accumulator.CsvRows("a,b"), InputError);
  EXPECT_THROW(accumulator.MarkdownRow("a|b", columns), InputError);
}

TEST(ReidAccumulatorTest, BriefReportListsEveryMetricAndGroup) {
  ReidAccumulator accumulator;
  accumulator.Add(EvaluateEpisode(HandEpisode()));
  accumulator.Add(EvaluateEpisode(HandEpisode()));
  const std::string report = accumulator.BriefReport("H-L2 on test");
  EXPECT_THAT(report, HasSubstr("H-L2 on test: 2 episodes"));
  for (int m = 0; m < kNumReidMetrics; ++m) EXPECT_THAT(report, HasSubstr(ReidMetricName(static_cast<ReidMetric>(m))));
  for (int g = 0; g < kNumReidGroups; ++g) EXPECT_THAT(report, HasSubstr(ReidGroupName(static_cast<ReidGroup>(g))));
  // Two equal episodes: rank@1 over all is 50.00 with a standard error of 0.
  EXPECT_THAT(report, HasSubstr("50.00 ± 0.00"));
  EXPECT_THAT(report, HasSubstr("1.000 ± 0.000"));  // the yaw error, in degrees
  // The unobserved column closes the table, empty ("-") since no ground-truth object is unobserved; the
  // removed column before it keeps its figures.
  std::istringstream lines(report);
  std::string line, header, state_row;
  while (std::getline(lines, line)) {
    if (line.rfind("metric ", 0) == 0) header = line;
    if (line.rfind("state_acc ", 0) == 0) state_row = line;
  }
  EXPECT_THAT(header, ::testing::EndsWith("removed           unobserved"));
  EXPECT_THAT(state_row, ::testing::EndsWith("100.00 ± 0.00     -"));

  const std::vector<ReidColumn> matching = MatchingTableColumns(), joint = JointTableColumns();
  EXPECT_EQ(matching.size(), 13u);
  EXPECT_EQ(joint.size(), 12u);
  EXPECT_THAT(ReidAccumulator::MarkdownHeader(matching), HasSubstr("| acc added |"));
}

Box3 Cube(double x, double size = 1.0) {
  Box3 box;
  box.center = Eigen::Vector3d(x, 0.0, 0.5);
  box.size = Eigen::Vector3d::Constant(size);
  return box;
}

Detection DetectionAt(const Box3& box, int label = 0) {
  Detection d;
  d.box = box;
  d.label = label;
  d.score = 0.99;
  return d;
}

// The largest summed IoU of any one-to-one set of eligible (detection, truth) pairs, by trying them all.
double BestTotalIoU(const Eigen::MatrixXd& eligible_iou, int detection, std::vector<char>* used) {
  if (detection == eligible_iou.rows()) return 0.0;
  double best = BestTotalIoU(eligible_iou, detection + 1, used);
  for (Eigen::Index g = 0; g < eligible_iou.cols(); ++g) {
    if ((*used)[g] || eligible_iou(detection, g) <= 0.0) continue;
    (*used)[g] = 1;
    best = std::max(best, eligible_iou(detection, g) + BestTotalIoU(eligible_iou, detection + 1, used));
    (*used)[g] = 0;
  }
  return best;
}

TEST(AssignIdentitiesTest, TakesTheLargestTotalOverlapAgainstBruteForce) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> position(0.0, 3.0), size(0.6, 1.4);
  std::uniform_int_distribution<int> label(0, 1);
  for (int trial = 0; trial < 60; ++trial) {
    const int num_truth = 1 + trial % 4, num_detections = 1 + (trial / 4) % 5;
    std::vector<IdentityTruth> truth;
    for (int g = 0; g < num_truth; ++g) truth.push_back({Cube(position(rng), size(rng)), label(rng), 100 + g});
    std::vector<Detection> detections;
    for (int d = 0; d < num_detections; ++d)
      detections.push_back(DetectionAt(Cube(position(rng), size(rng)), label(rng)));
    IdentityOptions options;
    options.require_same_label = trial % 2 == 1;
    const std::vector<int64_t> identities = AssignIdentities(detections, truth, options);
    ASSERT_EQ(identities.size(), detections.size());
    Eigen::MatrixXd eligible(num_detections, num_truth);
    for (int d = 0; d < num_detections; ++d) {
      for (int g = 0; g < num_truth; ++g) {
        const double iou = BoxIoU3D(detections[d].box, truth[g].box);
        const bool ok =
            iou >= options.iou_threshold && (!options.require_same_label || detections[d].label == truth[g].label);
        eligible(d, g) = ok ? iou : 0.0;
      }
    }
    double total = 0.0;
    std::vector<char> taken(num_truth, 0);
    for (int d = 0; d < num_detections; ++d) {
      if (identities[d] == -1) continue;
      const int g = static_cast<int>(identities[d] - 100);
      ASSERT_GE(g, 0);
      ASSERT_LT(g, num_truth);
      EXPECT_FALSE(taken[g]) << "uid " << identities[d] << " given twice";
      taken[g] = 1;
      EXPECT_GT(eligible(d, g), 0.0) << "trial " << trial << ": an ineligible pair";
      total += eligible(d, g);
    }
    std::vector<char> used(num_truth, 0);
    EXPECT_NEAR(total, BestTotalIoU(eligible, 0, &used), 1e-12) << "trial " << trial;
  }
}

TEST(AssignIdentitiesTest, HandCases) {
  // Detection 0 overlaps truth 0 most (IoU 0.6) but also truth 1 (0.29); detection 1 only truth 0 (0.54). The
  // greedy choice would leave detection 1 out; the best total gives each one an object.
  const std::vector<IdentityTruth> truth = {{Cube(0.0), 0, 10}, {Cube(0.8), 0, 11}};
  const std::vector<Detection> detections = {DetectionAt(Cube(0.25)), DetectionAt(Cube(-0.3)), DetectionAt(Cube(9.0))};
  ASSERT_GT(BoxIoU3D(detections[0].box, truth[0].box), BoxIoU3D(detections[1].box, truth[0].box));
  ASSERT_GE(BoxIoU3D(detections[0].box, truth[1].box), 0.25);
  EXPECT_EQ(AssignIdentities(detections, truth, IdentityOptions()), (std::vector<int64_t>{11, 10, -1}));

  IdentityOptions labelled;
  labelled.require_same_label = true;
  const std::vector<IdentityTruth> chair = {{Cube(0.0), 3, 5}};
  EXPECT_EQ(AssignIdentities({DetectionAt(Cube(0.1), 2)}, chair, labelled), std::vector<int64_t>{-1});
  EXPECT_EQ(AssignIdentities({DetectionAt(Cube(0.1), 2)}, chair, IdentityOptions()), std::vector<int64_t>{5});

  EXPECT_THROW(AssignIdentities({}, {{Cube(0.0), 0, 1}, {Cube(3.0), 0, 1}}, IdentityOptions()), InputError);
  EXPECT_THROW(AssignIdentities({}, {{Cube(0.0), 0, -4}}, IdentityOptions()), InputError);
  IdentityOptions bad;
  bad.iou_threshold = 0.0;
  EXPECT_THROW(AssignIdentities({}, {}, bad), OptionsError);
}

}  // namespace
}  // namespace smnet::match
