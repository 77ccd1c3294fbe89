// ServiceMetrics from status sequences as the service publishes them, its exposition text, and the HTTP
// endpoint that serves it (over loopback, with cpp-httplib's client).
#include "server/service/metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <map>
#include <sstream>
#include <thread>

#include <httplib.h>

#include "common/error.h"
#include "server/service/http_endpoint.h"

namespace smnet::service {
namespace {

using ::testing::HasSubstr;
using proto::TourState;

proto::TourStatus Status(const std::string& env, const std::string& tour, TourState state, float progress = 0.0f) {
  proto::TourStatus status;
  status.environment = env;
  status.tour = tour;
  status.state = state;
  status.progress = progress;
  return status;
}

proto::ServerHealth SomeHealth() {
  proto::ServerHealth health;
  health.version = "0.1.0";
  health.models = {"detector \"homes\" 1a2b", "matcher 3c4d"};
  health.queue_depth = 2;
  health.queue_capacity = 16;
  health.environments = {"home", "lab"};
  health.started_ns = 1'700'000'000'123'000'000;
  return health;
}

// The samples of an exposition text: "name{labels}" to value; every non-comment line must be one sample.
std::map<std::string, double> Samples(const std::string& text) {
  std::map<std::string, double> samples;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t space = line.rfind(' ');
    EXPECT_NE(space, std::string::npos) << line;
    samples[line.substr(0, space)] = std::stod(line.substr(space + 1));
  }
  return samples;
}

TEST(ServiceMetricsTest, StateChangesGiveTourCountersAndStageTimes) {
  ServiceMetrics metrics;
  metrics.ObserveChunk(1000, 0.002);
  metrics.ObserveChunk(500, 0.2);
  for (TourState state : {TourState::kReceiving, TourState::kQueued, TourState::kDetecting}) {
    metrics.ObserveStatus(Status("home", "a", state));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  metrics.ObserveStatus(Status("home", "a", TourState::kDetecting, 0.5f));  // progress, not a new state
  metrics.ObserveStatus(Status("home", "b", TourState::kQueued));
  metrics.ObserveStatus(Status("home", "b", TourState::kFailed));
  metrics.ObserveStatus(Status("home", "a", TourState::kMatching));
  metrics.ObserveStatus(Status("home", "a", TourState::kDone));
  metrics.ObserveStatus(Status("lab", "x", TourState::kBusy));

  const std::map<std::string, double> s = Samples(metrics.Exposition(SomeHealth()));
  EXPECT_EQ(s.at("smnet_upload_chunks_total"), 2);
  EXPECT_EQ(s.at("smnet_upload_bytes_total"), 1500);
  EXPECT_EQ(s.at("smnet_tours_total{state=\"done\"}"), 1);
  EXPECT_EQ(s.at("smnet_tours_total{state=\"failed\"}"), 1);
  EXPECT_EQ(s.at("smnet_tours_total{state=\"busy\"}"), 1);
  EXPECT_EQ(s.at("smnet_stage_seconds_count{stage=\"decode\"}"), 2);
  EXPECT_EQ(s.at("smnet_stage_seconds_bucket{stage=\"decode\",le=\"0.005\"}"), 1);
  EXPECT_EQ(s.at("smnet_stage_seconds_bucket{stage=\"decode\",le=\"0.25\"}"), 2);
  EXPECT_EQ(s.at("smnet_stage_seconds_bucket{stage=\"decode\",le=\"+Inf\"}"), 2);
  EXPECT_NEAR(s.at("smnet_stage_seconds_sum{stage=\"decode\"}"), 0.202, 1e-9);
  // a's detection lasted from its first detecting status to matching, at least the 30 ms slept; the repeat
  // of detecting did not restart it. b failed from the queue, so it timed no stage.
  EXPECT_EQ(s.at("smnet_stage_seconds_count{stage=\"queue\"}"), 1);
  EXPECT_EQ(s.at("smnet_stage_seconds_count{stage=\"detect\"}"), 1);
  EXPECT_GE(s.at("smnet_stage_seconds_sum{stage=\"detect\"}"), 0.03);
  EXPECT_EQ(s.at("smnet_stage_seconds_count{stage=\"match\"}"), 1);
  EXPECT_EQ(s.at("smnet_queue_depth"), 2);
  EXPECT_EQ(s.at("smnet_environments"), 2);
  EXPECT_NEAR(s.at("smnet_start_time_seconds"), 1'700'000'000.123, 1e-3);
  EXPECT_GT(s.at("smnet_resident_memory_bytes"), 1e6);
  // Label values are escaped as the exposition format requires.
  EXPECT_EQ(s.count("smnet_model_info{model=\"detector \\\"homes\\\" 1a2b\"}"), 1u);
}

TEST(ServiceMetricsTest, HistogramBucketsAreCumulativeAndEndAtTheCount) {
  ServiceMetrics metrics;
  for (double seconds : {0.001, 0.03, 0.03, 0.7, 12.0, 1000.0}) metrics.ObserveChunk(1, seconds);
  const std::string text = metrics.Exposition(SomeHealth());
  EXPECT_THAT(text, HasSubstr("# TYPE smnet_stage_seconds histogram\n"));
  double previous = 0;
  std::istringstream lines(text);
  std::string line;
  int buckets = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("smnet_stage_seconds_bucket{stage=\"decode\"", 0) != 0) continue;
    const double value = std::stod(line.substr(line.rfind(' ') + 1));
    EXPECT_GE(value, previous) << line;
    previous = value;
    ++buckets;
  }
  EXPECT_EQ(buckets, 15);
  EXPECT_EQ(previous, 6);
}

// A loopback port that was free a moment ago: the kernel's pick for a socket bound to port 0.
int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof(address);
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    ADD_FAILURE() << "no free loopback port";
  }
  ::close(fd);
  return ntohs(address.sin_port);
}

TEST(HttpEndpointTest, ServesMetricsAndHealthOnLoopback) {
  std::atomic<bool> healthy{true};
  HttpOptions options;
  options.port = FreePort();
  HttpEndpoint endpoint(options, [] { return std::string("smnet_up 1\n"); }, [&] { return healthy.load(); });
  httplib::Client client("127.0.0.1", endpoint.port());
  auto metrics = client.Get("/metrics");
  ASSERT_TRUE(metrics);
  EXPECT_EQ(metrics->status, 200);
  EXPECT_EQ(metrics->body, "smnet_up 1\n");
  EXPECT_THAT(metrics->get_header_value("Content-Type"), HasSubstr("text/plain; version=0.0.4"));
  auto health = client.Get("/health");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  healthy = false;
  health = client.Get("/health");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 503);
  auto missing = client.Get("/reports");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);

  // The port is taken: a second endpoint says which address and port it could not bind.
  EXPECT_THAT([&] { HttpEndpoint(options, [] { return std::string(); }, [] { return true; }); },
              ::testing::ThrowsMessage<Error>(HasSubstr("cannot serve HTTP on 127.0.0.1:" + std::to_string(options.port))));
}

TEST(HttpEndpointTest, AThrowingMetricsCallIsA500AndTheEndpointGoesOn) {
  HttpOptions options;
  options.port = FreePort();
  std::atomic<int> calls{0};
  HttpEndpoint endpoint(options, [&]() -> std::string {
    if (++calls == 1) throw Error("metrics failed");
    return "ok 1\n";
  }, [] { return true; });
  httplib::Client client("127.0.0.1", endpoint.port());
  auto first = client.Get("/metrics");
  ASSERT_TRUE(first);
  EXPECT_EQ(first->status, 500);
  auto second = client.Get("/metrics");
  ASSERT_TRUE(second);
  EXPECT_EQ(second->status, 200);
}

TEST(HttpEndpointTest, RoutesMatchTheirExactPathAndGetTheQuery) {
  HttpOptions options;
  options.port = FreePort();
  std::map<std::string, HttpHandler> routes;
  routes["/api/echo.v1"] = [](const std::map<std::string, std::string>& query) {
    const auto env = query.find("env");
    if (env == query.end()) return HttpReply{400, "text/plain", "missing env"};
    return HttpReply{200, "application/json", "{\"env\":\"" + env->second + "\"}"};
  };
  HttpEndpoint endpoint(options, [] { return std::string(); }, [] { return true; }, routes);
  httplib::Client client("127.0.0.1", endpoint.port());
  auto echo = client.Get("/api/echo.v1?env=my%20home");
  ASSERT_TRUE(echo);
  EXPECT_EQ(echo->status, 200);
  EXPECT_EQ(echo->body, "{\"env\":\"my home\"}");
  EXPECT_EQ(echo->get_header_value("Content-Type"), "application/json");
  auto missing = client.Get("/api/echo.v1");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 400);
  // The '.' is a character, not a pattern; a longer path is another path.
  for (const char* other : {"/api/echoXv1", "/api/echo.v12", "/api/echo.v1/x"}) {
    auto reply = client.Get(other);
    ASSERT_TRUE(reply);
    EXPECT_EQ(reply->status, 404) << other;
  }
}

TEST(HttpEndpointTest, OptionsNameTheBadField) {
  HttpOptions options;
  options.port = 70000;
  EXPECT_THAT([&] { options.Check(); }, ::testing::ThrowsMessage<OptionsError>(HasSubstr("HttpOptions.port")));
  options.port = 8080;
  options.address = "";
  EXPECT_THAT([&] { options.Check(); }, ::testing::ThrowsMessage<OptionsError>(HasSubstr("HttpOptions.address")));
  options = HttpOptions();
  EXPECT_THAT([&] { HttpEndpoint(options, [] { return std::string(); }, [] { return true; }); },
              ::testing::ThrowsMessage<OptionsError>(HasSubstr("port is 0")));
}

}  // namespace
}  // namespace smnet::service
