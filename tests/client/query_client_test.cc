// QueryClient against the fake server: concurrent queries each get their own reply whatever the order,
// replies to other clients are ignored, a query whose reply was lost is sent again, error replies come
// back as they are, and no server or no reply end in a clear Error in time.
#include "client/query_client.h"

#include <chrono>
#include <mutex>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "tests/client/client_testing.h"
#include "tests/client/fake_server.h"

namespace smnet::client {
namespace {

using std::chrono::milliseconds;
using testing::FakeServer;
using testing::FakeServerBehaviour;
using testing::TestBusOptions;
using testing::UniqueName;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// A reply whose only object is labelled with the query's label (or uid), so a test sees which query it answers.
proto::ObjectQueryReply Answer(const proto::ObjectQuery& query) {
  proto::ObjectQueryReply reply;
  reply.client = query.client;
  reply.correlation_id = query.correlation_id;
  reply.ok = true;
  proto::ObjectLocation location;
  location.uid = query.uid;
  location.label = query.label;
  location.now = testing::UnitBox(Eigen::Vector3d(1, 2, 0.5));
  reply.objects.push_back(location);
  return reply;
}

class QueryClientTest : public ::testing::Test {
 protected:
  proto::Bus server_bus_{TestBusOptions()};
  proto::Bus client_bus_{TestBusOptions()};
  const std::string env_ = UniqueName("office");
};

TEST_F(QueryClientTest, ConcurrentQueriesGetTheirOwnReplies) {
  // The fake server's thread records queries while this one reads them (the client may send one again).
  std::mutex mutex;
  std::vector<proto::ObjectQuery> held;
  FakeServer server(server_bus_, FakeServerBehaviour(), [&](FakeServer& fake, const proto::ObjectQuery& query) {
    std::lock_guard<std::mutex> guard(mutex);
    held.push_back(query);
    if (held.size() < 2) return;
    // Another client's reply with the same correlation id comes first, then the replies in reverse order.
    proto::ObjectQueryReply other = Answer(held[1]);
    other.client = "someone-else";
    other.objects[0].label = "not yours";
    fake.Reply(other);
    fake.Reply(Answer(held[1]));
    fake.Reply(Answer(held[0]));
  });
  QueryClient client(client_bus_);
  std::future<proto::ObjectQueryReply> chairs = client.QueryAsync(LabelQuery(env_, "chair"), milliseconds(5000));
  std::future<proto::ObjectQueryReply> beds = client.QueryAsync(LabelQuery(env_, "bed"), milliseconds(5000));
  const proto::ObjectQueryReply chair_reply = chairs.get();
  const proto::ObjectQueryReply bed_reply = beds.get();
  ASSERT_TRUE(chair_reply.ok);
  ASSERT_EQ(chair_reply.objects.size(), 1u);
  EXPECT_EQ(chair_reply.objects[0].label, "chair");
  ASSERT_EQ(bed_reply.objects.size(), 1u);
  EXPECT_EQ(bed_reply.objects[0].label, "bed");
  EXPECT_EQ(chair_reply.client, client.client_id());
  EXPECT_LT(chair_reply.correlation_id, bed_reply.correlation_id);
  std::lock_guard<std::mutex> guard(mutex);
  EXPECT_EQ(held[0].environment, env_);
  EXPECT_EQ(held[0].kind, proto::QueryKind::kLabel);
}

TEST_F(QueryClientTest, SendsAQueryAgainWhenItsReplyIsLost) {
  std::mutex mutex;
  std::vector<proto::ObjectQuery> seen;
  FakeServer server(server_bus_, FakeServerBehaviour(), [&](FakeServer& fake, const proto::ObjectQuery& query) {
    std::lock_guard<std::mutex> guard(mutex);
    seen.push_back(query);
    if (seen.size() > 1) fake.Reply(Answer(query));
  });
  QueryClientOptions options;
  options.resend_interval_s = 0.2;
  QueryClient client(client_bus_, options);
  const proto::ObjectQueryReply reply = client.Query(UidQuery(env_, 17), milliseconds(3000));
  ASSERT_TRUE(reply.ok);
  EXPECT_EQ(reply.objects[0].uid, 17u);
  std::lock_guard<std::mutex> guard(mutex);
  ASSERT_GE(seen.size(), 2u);
  EXPECT_EQ(seen[0].correlation_id, seen[1].correlation_id);
  EXPECT_EQ(seen[0].kind, proto::QueryKind::kUid);
}

TEST_F(QueryClientTest, ReturnsErrorRepliesAndTimesOutWithoutOne) {
  FakeServer server(server_bus_, FakeServerBehaviour(), [&](FakeServer& fake, const proto::ObjectQuery& query) {
    if (query.kind != proto::QueryKind::kChangesSince) return;  // label queries get no answer
    proto::ObjectQueryReply reply;
    reply.client = query.client;
    reply.correlation_id = query.correlation_id;
    reply.error = "unknown environment '" + query.environment + "'";
    fake.Reply(reply);
  });
  QueryClient client(client_bus_);
  const proto::ObjectQueryReply reply = client.Query(ChangesSinceQuery("nowhere", "monday"), milliseconds(3000));
  EXPECT_FALSE(reply.ok);
  EXPECT_EQ(reply.error, "unknown environment 'nowhere'");
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THAT([&] { client.Query(LabelQuery(env_, "sofa"), milliseconds(500)); },
              ThrowsMessage<Error>(HasSubstr("no reply from the smnet server on DDS domain " +
                                             std::to_string(TestBusOptions().domain_id) +
                                             " (configs/cyclonedds.xml) within 0.5 s to the query of label 'sofa'")));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
}

TEST(QueryClientNoServerTest, TimesOutWithTheDomainInTheMessage) {
  proto::Bus bus(TestBusOptions());
  QueryClientOptions options;
  options.server_timeout_s = 0.5;
  EXPECT_THAT([&] { QueryClient client(bus, options); },
              ThrowsMessage<Error>(HasSubstr("no smnet server on DDS domain " + std::to_string(TestBusOptions().domain_id))));
}

TEST(QueryClientOptionsTest, ClientIdsAreValidNames) {
  QueryClientOptions options;
  options.client_id = "has space";
  EXPECT_THAT([&] { options.Check(); }, ThrowsMessage<OptionsError>(HasSubstr("QueryClientOptions.client_id")));
  options = QueryClientOptions();
  LoadOptions(OptionsNode::Parse("client_id: robot-7\nserver_timeout_s: 2\nresend_interval_s: 0.5\n", "client.yaml"),
              &options);
  EXPECT_EQ(options.client_id, "robot-7");
  EXPECT_EQ(options.server_timeout_s, 2.0);
  EXPECT_EQ(options.resend_interval_s, 0.5);
}

}  // namespace
}  // namespace smnet::client
