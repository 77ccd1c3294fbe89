// ReportSubscriber, FetchLatestReport and ReadServerSnapshot against the fake server: the latest report
// on join, the environment filter, later reports, health and tour statuses, and no server.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "client/report_subscriber.h"
#include "client/status_client.h"
#include "common/error.h"
#include "tests/client/client_testing.h"
#include "tests/client/fake_server.h"

namespace smnet::client {
namespace {

using testing::FakeServer;
using testing::FakeServerBehaviour;
using testing::TestBusOptions;
using testing::UniqueName;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

proto::ChangeReport MakeReport(const std::string& environment, const std::string& tour_b) {
  proto::ChangeReport report;
  report.environment = environment;
  report.tour_a = "a";
  report.tour_b = tour_b;
  report.objects.push_back(
      testing::MakeChange(1, "chair", ObjectState::kAdded, Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 1, 0)));
  report.stamp_ns = proto::NowNs();
  return report;
}

class ReportStatusTest : public ::testing::Test {
 protected:
  proto::Bus server_bus_{TestBusOptions()};
  proto::Bus client_bus_{TestBusOptions()};
  FakeServer server_{server_bus_, FakeServerBehaviour()};
  const std::string home_ = UniqueName("home");
  const std::string lab_ = UniqueName("lab");
};

TEST_F(ReportStatusTest, SubscriberGetsTheLatestOnJoinThenLaterReportsOfItsEnvironment) {
  server_.Report(MakeReport(home_, "b"));
  server_.Report(MakeReport(home_, "c"));
  server_.Report(MakeReport(lab_, "x"));
  std::mutex mutex;
  std::condition_variable arrived;
  std::vector<proto::ChangeReport> got;
  ReportSubscriberOptions options;
  options.environment = home_;
  ReportSubscriber subscriber(client_bus_, options, [&](const proto::ChangeReport& report) {
    std::lock_guard<std::mutex> guard(mutex);
    got.push_back(report);
    arrived.notify_all();
  });
  std::unique_lock<std::mutex> lock(mutex);
  ASSERT_TRUE(arrived.wait_for(lock, std::chrono::seconds(5), [&] { return got.size() == 1; }));
  EXPECT_EQ(got[0].tour_b, "c");
  lock.unlock();
  server_.Report(MakeReport(lab_, "y"));
  server_.Report(MakeReport(home_, "d"));
  lock.lock();
  ASSERT_TRUE(arrived.wait_for(lock, std::chrono::seconds(5), [&] { return got.size() == 2; }));
  EXPECT_EQ(got[1].tour_b, "d");
  EXPECT_EQ(got[1].environment, home_);
  EXPECT_EQ(got[1].objects.size(), 1u);
}

TEST_F(ReportStatusTest, FetchLatestReportReadsOneEnvironment) {
  server_.Report(MakeReport(home_, "b"));
  const std::optional<proto::ChangeReport> report = FetchLatestReport(client_bus_, home_, 5.0);
  ASSERT_TRUE(report.has_value());
  EXPECT_EQ(report->tour_b, "b");
  EXPECT_FALSE(FetchLatestReport(client_bus_, lab_, 5.0, 0.3).has_value());
}

TEST_F(ReportStatusTest, SnapshotHoldsHealthAndEveryTour) {
  proto::ServerHealth health;
  health.server_id = UniqueName("server");
  health.version = "0.1.0";
  health.models = {"detector 1"};
  health.queue_capacity = 16;
  health.environments = {home_, lab_};
  health.stamp_ns = proto::NowNs();
  server_.Health(health);
  for (const auto& [env, tour, state] : {std::make_tuple(lab_, "t1", proto::TourState::kDone),
                                         std::make_tuple(home_, "b", proto::TourState::kDetecting),
                                         std::make_tuple(home_, "a", proto::TourState::kFailed)}) {
    proto::TourStatus status;
    status.environment = env;
    status.tour = tour;
    status.state = state;
    server_.Status(status);
  }
  const ServerSnapshot snapshot = ReadServerSnapshot(client_bus_);
  EXPECT_EQ(snapshot.alive_servers, 1);
  ASSERT_EQ(snapshot.servers.size(), 1u);
  EXPECT_EQ(snapshot.servers[0].server_id, health.server_id);
  EXPECT_EQ(snapshot.servers[0].environments, health.environments);
  ASSERT_EQ(snapshot.tours.size(), 3u);
  EXPECT_EQ(snapshot.tours[0].environment, home_);
  EXPECT_EQ(snapshot.tours[0].tour, "a");
  EXPECT_EQ(snapshot.tours[0].state, proto::TourState::kFailed);
  EXPECT_EQ(snapshot.tours[1].tour, "b");
  EXPECT_EQ(snapshot.tours[2].environment, lab_);
}

TEST_F(ReportStatusTest, ASnapshotDoesNotWaitForABusyServerToFallQuiet) {
  proto::ServerHealth health;
  health.server_id = "busy";
  health.stamp_ns = proto::NowNs();
  server_.Health(health);
  // One tour's status updated every 20 ms, as a server receiving an upload sends them, for 5 s.
  std::atomic<bool> stop{false};
  std::thread updates([&] {
    proto::TourStatus status;
    status.environment = home_;
    status.tour = "uploading";
    for (int i = 0; i < 250 && !stop; ++i) {
      status.chunks_received = static_cast<uint32_t>(i);
      server_.Status(status);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  StatusReadOptions options;
  options.server_timeout_s = 5.0;
  options.settle_s = 0.3;
  const auto start = std::chrono::steady_clock::now();
  const ServerSnapshot snapshot = ReadServerSnapshot(client_bus_, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  stop = true;
  updates.join();
  ASSERT_EQ(snapshot.tours.size(), 1u);
  EXPECT_EQ(snapshot.tours[0].tour, "uploading");
  // Before, it read until the 5 s timeout.
  EXPECT_LT(seconds, 2.5);
}

TEST(ReportStatusNoServerTest, EachNamesTheDomain) {
  proto::Bus bus(TestBusOptions());
  const std::string domain = "no smnet server on DDS domain " + std::to_string(TestBusOptions().domain_id);
  StatusReadOptions status;
  status.server_timeout_s = 0.3;
  EXPECT_THAT([&] { ReadServerSnapshot(bus, status); }, ThrowsMessage<Error>(HasSubstr(domain)));
  EXPECT_THAT([&] { FetchLatestReport(bus, "home", 0.3); }, ThrowsMessage<Error>(HasSubstr(domain)));
  ReportSubscriberOptions options;
  options.server_timeout_s = 0.3;
  EXPECT_THAT([&] { ReportSubscriber subscriber(bus, options, [](const proto::ChangeReport&) {}); },
              ThrowsMessage<Error>(HasSubstr(domain)));
  options.environment = "not valid";
  EXPECT_THAT([&] { options.Check(); }, ThrowsMessage<OptionsError>(HasSubstr("ReportSubscriberOptions.environment")));
}

}  // namespace
}  // namespace smnet::client
