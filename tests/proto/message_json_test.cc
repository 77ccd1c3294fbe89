#include "proto/message_json.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"

namespace smnet::proto {
namespace {

ChangeReport SampleReport() {
  ChangeReport report;
  report.environment = "lab";
  report.tour_a = "a";
  report.tour_b = "b";
  report.checksum_b = 0x89ABCDEF;
  report.aligned = true;
  report.b_from_a_yaw = 0.5;
  report.b_from_a_translation = {1, 2, 3};
  report.stamp_ns = 1'800'000'000'000'000'123;
  ObjectChange moved;
  moved.uid = 4;
  moved.label = "chair";
  moved.state = ObjectState::kMoved;
  moved.has_before = true;
  moved.before.center = {1, 1, 0.5};
  moved.has_after = true;
  moved.after.center = {3, 1, 0.5};
  moved.after.yaw = 0.25;
  moved.displacement = {2, 0, 0};
  moved.confidence = 0.995;
  ObjectChange added;
  added.uid = 9;
  added.label = "table";
  added.state = ObjectState::kAdded;
  added.has_after = true;
  added.after.size = {1.2, 0.8, 0.75};
  report.objects = {moved, added};
  return report;
}

TEST(MessageJsonTest, ChangeReportRoundTripsExactly) {
  const ChangeReport report = SampleReport();
  const ChangeReport back = ChangeReportFromJson(ChangeReportToJson(report), "r.json");
  EXPECT_EQ(ChangeReportToJson(back), ChangeReportToJson(report));
  ASSERT_EQ(back.objects.size(), 2u);
  EXPECT_EQ(back.stamp_ns, report.stamp_ns);
  EXPECT_EQ(back.objects[0].state, ObjectState::kMoved);
  EXPECT_TRUE(back.objects[0].has_before);
  EXPECT_FALSE(back.objects[1].has_before);
  EXPECT_EQ(back.objects[0].after.yaw, 0.25);
}

TEST(MessageJsonTest, UnobservedObjectsRoundTripByName) {
  ChangeReport report = SampleReport();
  ObjectChange seen_by_a;  // tour B never saw its place
  seen_by_a.uid = 11;
  seen_by_a.label = "lamp";
  seen_by_a.state = ObjectState::kUnobserved;
  seen_by_a.has_before = true;
  seen_by_a.before.center = {5, 5, 0.5};
  ObjectChange seen_by_b = seen_by_a;  // tour A never saw its place
  seen_by_b.uid = 12;
  seen_by_b.has_before = false;
  seen_by_b.has_after = true;
  seen_by_b.after.center = {6, 5, 0.5};
  report.objects.push_back(seen_by_a);
  report.objects.push_back(seen_by_b);
  const std::string text = ChangeReportToJson(report, -1);
  EXPECT_THAT(text, ::testing::HasSubstr("\"state\":\"unobserved\""));
  const ChangeReport back = ChangeReportFromJson(text, "r.json");
  EXPECT_EQ(ChangeReportToJson(back, -1), text);
  ASSERT_EQ(back.objects.size(), 4u);
  EXPECT_EQ(back.objects[2].state, ObjectState::kUnobserved);
  EXPECT_TRUE(back.objects[2].has_before);
  EXPECT_FALSE(back.objects[2].has_after);
  EXPECT_EQ(back.objects[3].state, ObjectState::kUnobserved);
  EXPECT_FALSE(back.objects[3].has_before);
  EXPECT_TRUE(back.objects[3].has_after);
  ObjectQueryReply reply;
  reply.ok = true;
  ObjectLocation where;
  where.uid = 11;
  where.label = "lamp";
  where.state = ObjectState::kUnobserved;
  reply.objects = {where};
  EXPECT_THAT(QueryReplyToJson(reply, -1), ::testing::HasSubstr("\"state\":\"unobserved\""));
}

TEST(MessageJsonTest, ReportsStoredBeforeUnobservedStillParse) {
  // A report.json as the server wrote it with four states: the names are unchanged.
  const std::string text = R"({"schema": "smnet.change_report", "version": 1, "environment": "lab",
    "tour_a": "a", "tour_b": "b", "aligned": false, "b_from_a": {"yaw": 0.0, "translation": [0, 0, 0]},
    "stamp_ns": 1, "objects": [
    {"uid": 1, "label": "chair", "state": "unchanged", "displacement": [0, 0, 0], "confidence": 0.9,
     "before": {"center": [0, 0, 0.5], "size": [1, 1, 1], "yaw": 0},
     "after": {"center": [0, 0, 0.5], "size": [1, 1, 1], "yaw": 0}},
    {"uid": 2, "label": "chair", "state": "moved", "displacement": [0, 0, 0], "confidence": 0.9},
    {"uid": 3, "label": "bed", "state": "added", "displacement": [0, 0, 0], "confidence": 0.9},
    {"uid": 4, "label": "shoe", "state": "removed", "displacement": [0, 0, 0], "confidence": 0.9}]})";
  const ChangeReport report = ChangeReportFromJson(text, "report.json");
  ASSERT_EQ(report.objects.size(), 4u);
  EXPECT_EQ(report.objects[0].state, ObjectState::kUnchanged);
  EXPECT_EQ(report.objects[1].state, ObjectState::kMoved);
  EXPECT_EQ(report.objects[2].state, ObjectState::kAdded);
  EXPECT_EQ(report.objects[3].state, ObjectState::kRemoved);
}

TEST(MessageJsonTest, MalformedReportsNameTheFieldAndTheSource) {
  std::string text = ChangeReportToJson(SampleReport());
  const std::string moved = "\"moved\"";
  text.replace(text.find(moved), moved.size(), "\"teleported\"");
  EXPECT_THAT([&] { ChangeReportFromJson(text, "r.json"); },
              ::testing::ThrowsMessage<InputError>(::testing::AllOf(::testing::HasSubstr("r.json"),
                                                                   ::testing::HasSubstr("$.objects[0].state"),
                                                                   ::testing::HasSubstr("'teleported'"),
                                                                   ::testing::HasSubstr("unobserved"))));
  EXPECT_THROW(ChangeReportFromJson("{\"schema\": \"smnet.object_map\", \"version\": 1}", "r.json"), InputError);
  EXPECT_THROW(ChangeReportFromJson("not json", "r.json"), InputError);
}

TEST(MessageJsonTest, StatusAndReplyCarryTheirFields) {
  TourStatus status;
  status.environment = "lab";
  status.tour = "t";
  status.state = TourState::kReceiving;
  status.missing_chunks = {3, 7};
  EXPECT_THAT(TourStatusToJson(status, -1), ::testing::HasSubstr("\"missing_chunks\":[3,7]"));
  EXPECT_THAT(TourStatusToJson(status, -1), ::testing::HasSubstr("\"state\":\"receiving\""));
  ObjectQueryReply reply;
  reply.ok = true;
  ObjectLocation where;
  where.uid = 4;
  where.label = "chair";
  where.has_was = true;
  reply.objects = {where};
  EXPECT_THAT(QueryReplyToJson(reply, -1), ::testing::HasSubstr("\"was_tour\""));
}

}  // namespace
}  // namespace smnet::proto
