// ViewerPoints against a direct decode of the stored chunks, its cache, its background warming, and the
// Outbox that warms it.
#include "server/service/viewer_points.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <thread>

#include "common/draco_codec.h"
#include "common/error.h"
#include "proto/tour_chunks.h"
#include "server/service/tour_store.h"
#include "tests/testing/synthetic.h"

namespace smnet::service {
namespace {

namespace fs = std::filesystem;

class CountingOutbox : public Outbox {
 public:
  void Status(const proto::TourStatus&) override { ++statuses; }
  void Report(const proto::ChangeReport&) override { ++reports; }
  int statuses = 0;
  int reports = 0;
};

class ViewerPointsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("smnet_viewer_points_test_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Stores `cloud` as the committed tour env/tour in chunks of 1000 points; the report that names it.
  proto::ChangeReport Store(const std::string& env, const std::string& tour, const PointCloud& cloud) {
    proto::ChunkingOptions chunking;
    chunking.max_points_per_chunk = 1000;
    const proto::EncodedTour encoded = proto::EncodeTour(env, tour, cloud, chunking);
    TourStore store(dir_.string());
    for (const proto::TourChunk& chunk : encoded.chunks) store.WriteChunk(EnvId(env), TourId(tour), chunk.index, chunk.payload);
    StoredCommit commit;
    commit.commit = encoded.commit;
    commit.order = 1;
    store.WriteCommit(EnvId(env), TourId(tour), commit);
    proto::ChangeReport report;
    report.environment = env;
    report.tour_b = tour;
    report.checksum_b = encoded.commit.checksum;
    return report;
  }

  void RemoveChunks(const std::string& env, const std::string& tour) {
    fs::remove_all(fs::path(TourStore(dir_.string()).TourDir(EnvId(env), TourId(tour))) / "chunks");
  }

  fs::path dir_;
};

// The reference: every stride-th point of the tour's chunks decoded one by one, as the header's table lays them out.
std::string SlowEncoding(const PointCloud& decoded, size_t stride) {
  std::string body = "SMPT";
  uint32_t n = 0;
  for (size_t i = 0; i < decoded.size(); i += stride) ++n;
  body.append(reinterpret_cast<const char*>(&n), 4);
  for (size_t i = 0; i < decoded.size(); i += stride) {
    for (int k = 0; k < 3; ++k) body.append(reinterpret_cast<const char*>(&decoded.positions[i][k]), 4);
  }
  for (size_t i = 0; i < decoded.size(); i += stride) {
    for (int k = 0; k < 3; ++k) body.push_back(static_cast<char>(decoded.colors[i][k]));
  }
  return body;
}

TEST_F(ViewerPointsTest, GetThinsTheStoredTourByAStrideToAtMostMaxPoints) {
  const PointCloud cloud = testing::MakeIndoorCloud(3500, 3);
  const proto::ChangeReport report = Store("home", "a", cloud);
  PointCloud decoded;
  const proto::EncodedTour encoded = [&] {
    proto::ChunkingOptions chunking;
    chunking.max_points_per_chunk = 1000;
    return proto::EncodeTour("home", "a", cloud, chunking);
  }();
  for (const proto::TourChunk& chunk : encoded.chunks) {
    decoded.Append(DecodePointCloud(chunk.payload.data(), chunk.payload.size(), DecodeLimits(), "chunk"));
  }
  ASSERT_EQ(decoded.size(), 3500u);
  ASSERT_TRUE(decoded.HasColors());

  ViewerPoints points(dir_.string(), 1000, 8);
  const HttpReply reply = points.Get(report);
  EXPECT_EQ(reply.status, 200);
  EXPECT_EQ(reply.content_type, "application/octet-stream");
  // 3500 points at most 1000: stride 4, 875 points.
  EXPECT_EQ(reply.body.size(), 8u + 15u * 875u);
  EXPECT_EQ(reply.body, SlowEncoding(decoded, 4));

  ViewerPoints all(dir_.string(), 5000, 8);
  EXPECT_EQ(all.Get(report).body, SlowEncoding(decoded, 1));
}

TEST_F(ViewerPointsTest, WarmEncodesInTheBackgroundAndGetServesTheCacheWithoutTheChunks) {
  const proto::ChangeReport report = Store("home", "a", testing::MakeIndoorCloud(3000, 4));
  ViewerPoints points(dir_.string(), 1000, 8);
  EXPECT_FALSE(points.Cached(report));
  points.Warm(report);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!points.Cached(report) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(points.Cached(report));
  RemoveChunks("home", "a");
  EXPECT_EQ(points.Get(report).body.size(), 8u + 15u * 1000u);

  // Another checksum is another tour content: it is read again, and with the chunks gone that fails.
  proto::ChangeReport changed = report;
  changed.checksum_b += 1;
  EXPECT_FALSE(points.Cached(changed));
  EXPECT_THROW(points.Get(changed), Error);
}

TEST_F(ViewerPointsTest, AFailedTourIsNotCachedAndTheNextGetTriesAgain) {
  ViewerPoints points(dir_.string(), 1000, 8);
  proto::ChangeReport missing;
  missing.environment = "home";
  missing.tour_b = "a";
  try {
    points.Get(missing);
    FAIL() << "a tour the data directory lacks was served";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no committed tour home/a"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(points.Cached(missing));
  const proto::ChangeReport report = Store("home", "a", testing::MakeIndoorCloud(1500, 5));
  missing.checksum_b = report.checksum_b;
  EXPECT_EQ(points.Get(missing).body.size(), 8u + 15u * 750u);
}

TEST_F(ViewerPointsTest, EachEnvironmentKeepsItsLatestTour) {
  const proto::ChangeReport a = Store("home", "a", testing::MakeIndoorCloud(1200, 6));
  const proto::ChangeReport b = Store("home", "b", testing::MakeIndoorCloud(1800, 7));
  const proto::ChangeReport lab = Store("lab", "a", testing::MakeIndoorCloud(900, 8));
  ViewerPoints points(dir_.string(), 100000, 8);
  EXPECT_EQ(points.Get(a).body.size(), 8u + 15u * 1200u);
  EXPECT_EQ(points.Get(lab).body.size(), 8u + 15u * 900u);
  EXPECT_EQ(points.Get(b).body.size(), 8u + 15u * 1800u);
  EXPECT_TRUE(points.Cached(b));
  EXPECT_FALSE(points.Cached(a));
  EXPECT_TRUE(points.Cached(lab));
}

TEST_F(ViewerPointsTest, OnlyTheMostRecentlyUsedEnvironmentsAreKept) {
  const proto::ChangeReport home = Store("home", "a", testing::MakeIndoorCloud(1000, 11));
  const proto::ChangeReport lab = Store("lab", "a", testing::MakeIndoorCloud(1000, 12));
  const proto::ChangeReport flat = Store("flat", "a", testing::MakeIndoorCloud(1000, 13));
  ViewerPoints points(dir_.string(), 100000, 2);
  points.Get(home);
  points.Get(lab);
  points.Get(home);  // lab is now the least recently used
  points.Get(flat);
  EXPECT_TRUE(points.Cached(home));
  EXPECT_FALSE(points.Cached(lab));
  EXPECT_TRUE(points.Cached(flat));
}

TEST_F(ViewerPointsTest, TheOutboxPassesEverythingOnAndWarmsEachReport) {
  const proto::ChangeReport report = Store("home", "a", testing::MakeIndoorCloud(1000, 9));
  ViewerPoints points(dir_.string(), 1000, 8);
  CountingOutbox inner;
  ViewerPointsOutbox outbox(&inner, &points);
  outbox.Status(proto::TourStatus());
  outbox.Report(report);
  EXPECT_EQ(inner.statuses, 1);
  EXPECT_EQ(inner.reports, 1);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!points.Cached(report) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(points.Cached(report));
}

TEST_F(ViewerPointsTest, ManyConcurrentGetsOfOneTourAllGetTheSameBytes) {
  const proto::ChangeReport report = Store("home", "a", testing::MakeIndoorCloud(5000, 10));
  ViewerPoints points(dir_.string(), 2000, 8);
  std::vector<std::string> bodies(6);
  std::vector<std::thread> threads;
  for (size_t t = 0; t < bodies.size(); ++t) {
    threads.emplace_back([&, t] { bodies[t] = points.Get(report).body; });
  }
  points.Warm(report);
  for (std::thread& thread : threads) thread.join();
  for (const std::string& body : bodies) EXPECT_EQ(body, bodies[0]);
  EXPECT_EQ(bodies[0].size(), 8u + 15u * 1667u);
}

}  // namespace
}  // namespace smnet::service
