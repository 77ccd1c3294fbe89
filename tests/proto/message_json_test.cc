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

TEST(MessageJsonTest, MalformedReportsNameTheFieldAndTheSource) {
  std::string text = ChangeReportToJson(SampleReport());
  const std::string moved = "\"moved\"";
  text.replace(text.find(moved), moved.size(), "\"teleported\"");
  EXPECT_THAT([&] { ChangeReportFromJson(text, "r.json"); },
              ::testing::ThrowsMessage<InputError>(::testing::AllOf(::testing::HasSubstr("r.json"),
                                                                   ::testing::HasSubstr("$.objects[0].state"))));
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
