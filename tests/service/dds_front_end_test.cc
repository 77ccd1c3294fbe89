// The DDS outbox over a real bus: each environment's statuses go to its own partition only, and forgetting
// an environment deletes its writers.
#include "server/service/dds_front_end.h"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "proto/bus.h"
#include "tests/proto/bus_testing.h"

namespace smnet::service {
namespace {

using std::chrono::milliseconds;

TEST(DdsOutboxTest, AnEnvironmentsStatusesReachOnlyItsPartitionAndForgetDeletesItsWriters) {
  proto::Bus bus(proto::testing::TestBusOptions());
  const std::string x = proto::testing::UniqueName("x"), y = proto::testing::UniqueName("y");
  proto::Reader<proto::TourStatus> in_x(bus, {proto::EnvironmentPartition(x)});
  proto::Reader<proto::TourStatus> in_y(bus, {proto::EnvironmentPartition(y)});
  DdsOutbox outbox(bus);
  proto::TourStatus status;
  status.environment = x;
  status.tour = "a";
  outbox.Status(status);
  EXPECT_EQ(outbox.EnvironmentsWithWriters(), 1u);
  ASSERT_TRUE(in_x.WaitForWriters(1, milliseconds(5000)));
  const std::vector<proto::TourStatus> taken = in_x.Take(milliseconds(5000));
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken[0].environment, x);
  EXPECT_TRUE(in_y.Take(milliseconds(200)).empty());
  EXPECT_EQ(in_y.MatchedWriters(), 0);

  outbox.Forget(x);
  EXPECT_EQ(outbox.EnvironmentsWithWriters(), 0u);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (in_x.MatchedWriters() > 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  EXPECT_EQ(in_x.MatchedWriters(), 0);
}

}  // namespace
}  // namespace smnet::service
