// Identities across tours and the answers to "where is X": unobserved objects stay present at their last
// box and keep their uid until a tour sees them again.
#include "server/service/object_history.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace smnet::service {
namespace {

Box3 BoxAt(double x, double y) {
  Box3 box;
  box.center = Eigen::Vector3d(x, y, 0.5);
  return box;
}

proto::ObjectChange Change(uint64_t uid, ObjectState state, const Box3* before, const Box3* after) {
  proto::ObjectChange change;
  change.uid = uid;
  change.label = "lamp";
  change.state = state;
  change.has_before = before != nullptr;
  if (before) change.before = *before;
  change.has_after = after != nullptr;
  if (after) change.after = *after;
  return change;
}

proto::ChangeReport Report(const std::string& tour_a, const std::string& tour_b,
                           std::vector<proto::ObjectChange> objects) {
  proto::ChangeReport report;
  report.environment = "flat";
  report.tour_a = tour_a;
  report.tour_b = tour_b;
  report.objects = std::move(objects);
  return report;
}

std::vector<uint64_t> Uids(const std::vector<proto::ObjectLocation>& locations) {
  std::vector<uint64_t> uids;
  for (const proto::ObjectLocation& location : locations) uids.push_back(location.uid);
  return uids;
}

// Tours share one frame (identity transforms), so boxes compare directly.
TEST(ObjectHistoryTest, AnUnobservedObjectStaysPresentAtItsLastBox) {
  ObjectHistory history;
  const Box3 seen = BoxAt(2, 3);
  history.Apply(Report("", "a", {Change(1, ObjectState::kAdded, nullptr, &seen)}), Yaw3d());
  // Tour b never saw the lamp's place: the report has its box in a only.
  history.Apply(Report("a", "b", {Change(1, ObjectState::kUnobserved, &seen, nullptr)}), Yaw3d());
  const proto::ObjectLocation where = history.Locate(1, Yaw3d());
  EXPECT_EQ(where.state, ObjectState::kUnobserved);
  EXPECT_TRUE(where.present);
  EXPECT_EQ(where.now.center, seen.center);
  EXPECT_EQ(where.now_tour, "a");
  EXPECT_FALSE(where.has_was);
  EXPECT_EQ(where.changed_tour, "b");
  EXPECT_THAT(Uids(history.ChangedSince(1, Yaw3d())), ::testing::ElementsAre(1));
  EXPECT_THAT(Uids(history.ByLabel("lamp", Yaw3d())), ::testing::ElementsAre(1));

  // Unobserved again says nothing new: its last change stays tour b's.
  history.Apply(Report("b", "c", {Change(1, ObjectState::kUnobserved, &seen, nullptr)}), Yaw3d());
  EXPECT_EQ(history.Locate(1, Yaw3d()).changed_tour, "b");
  EXPECT_TRUE(history.ChangedSince(2, Yaw3d()).empty());
}

TEST(ObjectHistoryTest, AnUnalignedTourMovesNothingAndOnlyReservesItsNewUids) {
  ObjectHistory history;
  const Box3 seen = BoxAt(2, 3), elsewhere = BoxAt(-4, 1);
  history.Apply(Report("", "a", {Change(1, ObjectState::kAdded, nullptr, &seen)}), Yaw3d());
  // Tour b did not align: its box of object 1 and its own object 2 have no place in the environment.
  history.Apply(Report("a", "b", {Change(1, ObjectState::kUnobserved, nullptr, &elsewhere),
                                  Change(2, ObjectState::kUnobserved, nullptr, &elsewhere)}),
                std::nullopt);
  const proto::ObjectLocation where = history.Locate(1, Yaw3d());
  EXPECT_EQ(where.state, ObjectState::kUnobserved);
  EXPECT_TRUE(where.present);
  EXPECT_EQ(where.now.center, seen.center);
  EXPECT_EQ(where.now_tour, "a");
  EXPECT_FALSE(history.Has(2));
  EXPECT_EQ(history.max_uid(), 2u);
}

TEST(ObjectHistoryTest, ATourThatSeesItAgainContinuesItsIdentity) {
  ObjectHistory history;
  const Box3 first = BoxAt(2, 3), again = BoxAt(2.1, 3), later = BoxAt(6, 1);
  history.Apply(Report("", "a", {Change(1, ObjectState::kAdded, nullptr, &first)}), Yaw3d());
  history.Apply(Report("a", "b", {Change(1, ObjectState::kUnobserved, &first, nullptr)}), Yaw3d());
  // Seen in its place again: unchanged, which ends unobserved and so is a change of what is known.
  history.Apply(Report("b", "c", {Change(1, ObjectState::kUnchanged, &first, &again)}), Yaw3d());
  proto::ObjectLocation where = history.Locate(1, Yaw3d());
  EXPECT_EQ(history.max_uid(), 1u);
  EXPECT_EQ(where.state, ObjectState::kUnchanged);
  EXPECT_TRUE(where.present);
  EXPECT_EQ(where.now.center, again.center);
  EXPECT_EQ(where.now_tour, "c");
  EXPECT_EQ(where.changed_tour, "c");
  // Unobserved once more, then seen elsewhere: moved from where it was last seen.
  history.Apply(Report("c", "d", {Change(1, ObjectState::kUnobserved, &again, nullptr)}), Yaw3d());
  history.Apply(Report("d", "e", {Change(1, ObjectState::kMoved, &again, &later)}), Yaw3d());
  where = history.Locate(1, Yaw3d());
  EXPECT_EQ(where.state, ObjectState::kMoved);
  EXPECT_EQ(where.now.center, later.center);
  EXPECT_EQ(where.now_tour, "e");
  ASSERT_TRUE(where.has_was);
  EXPECT_EQ(where.was.center, again.center);
  EXPECT_EQ(where.was_tour, "c");
  EXPECT_EQ(where.changed_tour, "e");
}

TEST(ObjectHistoryTest, RemovedAndUnobservedDiffer) {
  ObjectHistory history;
  const Box3 shoe = BoxAt(1, 1), lamp = BoxAt(4, 4), plant = BoxAt(8, 0);
  history.Apply(Report("", "a", {Change(1, ObjectState::kAdded, nullptr, &shoe),
                                 Change(2, ObjectState::kAdded, nullptr, &lamp)}),
                Yaw3d());
  // b saw the shoe's place empty, never saw the lamp's, and saw a plant where a never looked.
  history.Apply(Report("a", "b", {Change(1, ObjectState::kRemoved, &shoe, nullptr),
                                  Change(2, ObjectState::kUnobserved, &lamp, nullptr),
                                  Change(3, ObjectState::kUnobserved, nullptr, &plant)}),
                Yaw3d());
  EXPECT_FALSE(history.Locate(1, Yaw3d()).present);
  EXPECT_EQ(history.Locate(1, Yaw3d()).state, ObjectState::kRemoved);
  EXPECT_TRUE(history.Locate(2, Yaw3d()).present);
  const proto::ObjectLocation new_one = history.Locate(3, Yaw3d());
  EXPECT_EQ(new_one.state, ObjectState::kUnobserved);
  EXPECT_TRUE(new_one.present);
  EXPECT_EQ(new_one.now.center, plant.center);
  EXPECT_EQ(new_one.now_tour, "b");
  // Boxes are kept in the environment frame and answered in the latest tour's.
  const Yaw3d latest_from_env(0.0, Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR((history.Locate(2, latest_from_env).now.center - Eigen::Vector3d(5, 4, 0.5)).norm(), 0.0, 1e-12);
}

}  // namespace
}  // namespace smnet::service
