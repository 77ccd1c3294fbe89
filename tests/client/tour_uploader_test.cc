// TourUploader against the fake server of this folder: streamed chunks decode to the points the voxel
// grid let through and the commit's checksum is theirs; listed missing chunks are re-sent, exactly;
// CRC-mismatch drops are sent again; busy commits are repeated; failures, silence and no server end
// Finish or the constructor with clear results within the configured times.
#include "client/tour_uploader.h"

#include <chrono>
#include <map>
#include <set>
#include <tuple>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/draco_codec.h"
#include "common/error.h"
#include "proto/tour_chunks.h"
#include "tests/client/client_testing.h"
#include "tests/client/fake_server.h"

namespace smnet::client {
namespace {

using proto::TourState;
using testing::FakeServer;
using testing::FakeServerBehaviour;
using testing::TestBusOptions;
using testing::UniqueName;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

using Clock = std::chrono::steady_clock;

TourUploaderOptions TestOptions(const std::string& environment) {
  TourUploaderOptions options;
  options.environment = environment;
  options.tour = "t2";
  options.chunking.max_points_per_chunk = 50;
  options.server_timeout_s = 5.0;
  options.commit_answer_timeout_s = 5.0;
  options.processing_timeout_s = 20.0;
  options.chunk_settle_s = 0.3;
  options.busy_retry_s = 0.2;
  options.resend_interval_s = 0.5;
  return options;
}

// `n` points at the centres of every other 3 cm voxel of a 20-wide grid at height `z`, coloured by index.
PointCloud GridPoints(int n, float z) {
  PointCloud cloud;
  for (int i = 0; i < n; ++i) {
    cloud.Add(Eigen::Vector3f(0.06f * (i % 20) + 0.015f, 0.06f * (i / 20) + 0.015f, z + 0.015f),
              Rgb(static_cast<uint8_t>(i), static_cast<uint8_t>(i / 256), 7));
  }
  return cloud;
}

// Every chunk the server kept, decoded in index order.
PointCloud DecodeKept(const std::map<uint32_t, proto::TourChunk>& kept) {
  PointCloud points;
  for (const auto& [index, chunk] : kept) {
    points.Append(DecodePointCloud(chunk.payload.data(), chunk.payload.size(), DecodeLimits(), "chunk"));
  }
  return points;
}

std::vector<proto::TourChunk> InOrder(const std::map<uint32_t, proto::TourChunk>& kept) {
  std::vector<proto::TourChunk> chunks;
  for (const auto& [index, chunk] : kept) chunks.push_back(chunk);
  return chunks;
}

// How many times each index arrived.
std::map<uint32_t, int> CountArrivals(const std::vector<uint32_t>& arrivals) {
  std::map<uint32_t, int> counts;
  for (uint32_t index : arrivals) ++counts[index];
  return counts;
}

class TourUploaderTest : public ::testing::Test {
 protected:
  proto::Bus server_bus_{TestBusOptions()};
  proto::Bus client_bus_{TestBusOptions()};
  const std::string env_ = UniqueName("home");
};

TEST_F(TourUploaderTest, StreamsEachVoxelOnceAndCommitsTheirChecksum) {
  FakeServerBehaviour behaviour;
  behaviour.tour_a = "t1";
  behaviour.objects.push_back(testing::MakeChange(4, "chair", ObjectState::kMoved, {1, 1, 0.5}, {3, 1, 0.5}));
  FakeServer server(server_bus_, behaviour);
  std::vector<UploadProgress> progress;
  TourUploader uploader(client_bus_, TestOptions(env_), [&](const UploadProgress& p) { progress.push_back(p); });

  // 120 new voxels, then the same voxels again with other points inside them, then 30 new ones.
  const PointCloud first = GridPoints(120, 0.0f);
  PointCloud again = first;
  for (auto& p : again.positions) p += Eigen::Vector3f(0.01f, 0.01f, 0.01f);
  const PointCloud third = GridPoints(30, 0.3f);
  uploader.AddPoints(first);
  // Two full chunks of 50 went out while the tour was still being added.
  EXPECT_EQ(uploader.chunks_sent(), 2u);
  uploader.AddPoints(again);
  uploader.AddPoints(third);
  EXPECT_EQ(uploader.points_kept(), 150u);
  const UploadResult result = uploader.Finish();

  ASSERT_EQ(result.state, TourState::kDone) << result.reason;
  EXPECT_EQ(result.chunk_count, 3u);
  EXPECT_EQ(result.point_count, 150u);
  EXPECT_EQ(result.chunks_resent, 0u);
  ASSERT_TRUE(result.report.has_value());
  EXPECT_EQ(result.report->tour_b, "t2");
  EXPECT_EQ(result.report->tour_a, "t1");
  ASSERT_EQ(result.report->objects.size(), 1u);
  EXPECT_EQ(result.report->objects[0].label, "chair");

  const std::map<uint32_t, proto::TourChunk> kept = server.Kept();
  ASSERT_EQ(kept.size(), 3u);
  const PointCloud decoded = DecodeKept(kept);
  PointCloud expected = first;
  expected.Append(third);
  ASSERT_EQ(decoded.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    // 11-bit quantization of a chunk under 1 m across errs by well under a millimetre.
    EXPECT_LT((decoded.positions[i] - expected.positions[i]).cwiseAbs().maxCoeff(), 1e-3f) << i;
    EXPECT_EQ(decoded.colors[i], expected.colors[i]) << i;
  }
  const std::vector<proto::TourCommit> commits = server.Commits();
  ASSERT_EQ(commits.size(), 1u);
  EXPECT_EQ(commits[0].chunk_count, 3u);
  EXPECT_EQ(commits[0].point_count, 150u);
  EXPECT_EQ(commits[0].checksum, proto::ChunksChecksum(InOrder(kept)));
  std::vector<uint8_t> all;
  for (const auto& [index, chunk] : kept) all.insert(all.end(), chunk.payload.begin(), chunk.payload.end());
  EXPECT_EQ(commits[0].checksum, Crc32(all.data(), all.size()));

  ASSERT_FALSE(progress.empty());
  EXPECT_EQ(progress.front().phase, UploadProgress::Phase::kUploading);
  EXPECT_EQ(progress.front().chunks_sent, 1u);
  EXPECT_EQ(progress.back().phase, UploadProgress::Phase::kProcessing);
  EXPECT_EQ(progress.back().status.state, TourState::kDone);
}

TEST_F(TourUploaderTest, SendsACloudAlreadyOnAGridAsItIsWithoutVoxelizePoints) {
  FakeServer server(server_bus_, FakeServerBehaviour());
  TourUploaderOptions options = TestOptions(env_);
  options.voxelize_points = false;
  TourUploader uploader(client_bus_, options);
  PointCloud twice = GridPoints(40, 0.0f);
  twice.Append(GridPoints(40, 0.0f));  // the same voxels again: the grid would drop them
  uploader.AddPoints(twice);
  EXPECT_EQ(uploader.points_kept(), 80u);
  const UploadResult result = uploader.Finish();
  ASSERT_EQ(result.state, TourState::kDone) << result.reason;
  EXPECT_EQ(result.point_count, 80u);
  EXPECT_EQ(DecodeKept(server.Kept()).size(), 80u);
}

TEST_F(TourUploaderTest, ReSendsExactlyTheMissingChunks) {
  FakeServerBehaviour behaviour;
  behaviour.lose = {{1, 1}, {3, 1}};
  behaviour.report_after_done = true;
  FakeServer server(server_bus_, behaviour);
  TourUploader uploader(client_bus_, TestOptions(env_));
  uploader.AddPoints(GridPoints(220, 0.0f));
  const UploadResult result = uploader.Finish();
  ASSERT_EQ(result.state, TourState::kDone) << result.reason;
  EXPECT_EQ(result.chunks_resent, 2u);
  ASSERT_TRUE(result.report.has_value()) << result.reason;
  const std::map<uint32_t, int> counts = CountArrivals(server.Arrivals());
  EXPECT_EQ(counts, (std::map<uint32_t, int>{{0, 1}, {1, 2}, {2, 1}, {3, 2}, {4, 1}}));
  EXPECT_EQ(DecodeKept(server.Kept()).size(), 220u);
}

TEST_F(TourUploaderTest, SendsAChunkAgainAfterACrcMismatch) {
  FakeServerBehaviour behaviour;
  behaviour.lose = {{2, 1}};
  behaviour.corrupt = {{2, 1}};
  FakeServer server(server_bus_, behaviour);
  TourUploader uploader(client_bus_, TestOptions(env_));
  uploader.AddPoints(GridPoints(150, 0.0f));
  const UploadResult result = uploader.Finish();
  ASSERT_EQ(result.state, TourState::kDone) << result.reason;
  // Lost, re-sent and dropped for its CRC, sent once more.
  EXPECT_EQ(CountArrivals(server.Arrivals()), (std::map<uint32_t, int>{{0, 1}, {1, 1}, {2, 3}}));
  EXPECT_EQ(result.chunks_resent, 2u);
}

TEST_F(TourUploaderTest, CommitsAgainWhenTheServerIsBusy) {
  FakeServerBehaviour behaviour;
  behaviour.busy_commits = 2;
  FakeServer server(server_bus_, behaviour);
  TourUploader uploader(client_bus_, TestOptions(env_));
  uploader.AddPoints(GridPoints(60, 0.0f));
  const Clock::time_point start = Clock::now();
  const UploadResult result = uploader.Finish();
  ASSERT_EQ(result.state, TourState::kDone) << result.reason;
  EXPECT_EQ(result.busy_commits, 2);
  EXPECT_EQ(server.Commits().size(), 3u);
  EXPECT_GE(Clock::now() - start, std::chrono::milliseconds(400));
  // Chunks are kept by the server across busy answers: none was sent twice.
  EXPECT_EQ(server.Arrivals(), (std::vector<uint32_t>{0, 1}));
}

TEST_F(TourUploaderTest, ReturnsTheServersReasonWhenTheTourFails) {
  FakeServerBehaviour behaviour;
  behaviour.fail_reason = "lab/t2 chunk 0: point 3 is not finite";
  FakeServer server(server_bus_, behaviour);
  TourUploader uploader(client_bus_, TestOptions(env_));
  uploader.AddPoints(GridPoints(10, 0.0f));
  const UploadResult result = uploader.Finish();
  EXPECT_EQ(result.state, TourState::kFailed);
  EXPECT_EQ(result.reason, behaviour.fail_reason);
  EXPECT_FALSE(result.report.has_value());
}

TEST_F(TourUploaderTest, AnEmptyTourIsOneEmptyChunk) {
  FakeServer server(server_bus_, FakeServerBehaviour());
  TourUploader uploader(client_bus_, TestOptions(env_));
  const UploadResult result = uploader.Finish();
  ASSERT_EQ(result.state, TourState::kDone) << result.reason;
  EXPECT_EQ(result.chunk_count, 1u);
  EXPECT_EQ(result.point_count, 0u);
  EXPECT_EQ(DecodeKept(server.Kept()).size(), 0u);
}

TEST_F(TourUploaderTest, UnprojectsFramesDroppingPointsAboveTheCamera) {
  FakeServer server(server_bus_, FakeServerBehaviour());
  TourUploaderOptions options = TestOptions(env_);
  options.chunking.max_points_per_chunk = 1000;
  TourUploader uploader(client_bus_, options);
  // 2 m away, fy = 10, cy = 4.7: row v is 0.2 (4.7 - v) m above the camera; rows 0-2 are over 0.5 m.
  const PinholeCamera camera{8, 10, 10.0, 10.0, 3.5, 4.7};
  const RgbdFrame frame = testing::FlatFrame(camera, 2000);
  const Rigid3d pose = testing::LookingAlongX(Eigen::Vector3d(0.0, 0.0, 1.0));
  uploader.AddFrame(frame, camera, pose);
  // The same view again adds no voxel.
  uploader.AddFrame(frame, camera, pose);
  EXPECT_EQ(uploader.points_kept(), 8u * 7u);
  const UploadResult result = uploader.Finish();
  ASSERT_EQ(result.state, TourState::kDone) << result.reason;
  const PointCloud decoded = DecodeKept(server.Kept());
  ASSERT_EQ(decoded.size(), 56u);
  for (const Eigen::Vector3f& p : decoded.positions) EXPECT_LT(p.z(), 1.35f);
}

TEST_F(TourUploaderTest, GivesUpWhenChunksStayMissing) {
  FakeServerBehaviour behaviour;
  behaviour.lose = {{1, 100}};
  FakeServer server(server_bus_, behaviour);
  TourUploaderOptions options = TestOptions(env_);
  options.max_resend_rounds = 2;
  options.resend_interval_s = 0.2;
  TourUploader uploader(client_bus_, options);
  uploader.AddPoints(GridPoints(80, 0.0f));
  EXPECT_THAT([&] { uploader.Finish(); },
              ThrowsMessage<Error>(HasSubstr("still lists chunks 1 as missing after 2 rounds")));
  EXPECT_EQ(CountArrivals(server.Arrivals())[1], 3);
}

TEST_F(TourUploaderTest, FailsWhenTheCommitIsNotAnswered) {
  FakeServerBehaviour behaviour;
  behaviour.answer_commits = false;
  FakeServer server(server_bus_, behaviour);
  TourUploaderOptions options = TestOptions(env_);
  options.commit_answer_timeout_s = 0.5;
  TourUploader uploader(client_bus_, options);
  uploader.AddPoints(GridPoints(10, 0.0f));
  const Clock::time_point start = Clock::now();
  EXPECT_THAT([&] { uploader.Finish(); },
              ThrowsMessage<Error>(HasSubstr("did not answer the commit of " + env_ + "/t2 within 0.5 s")));
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(3));
}

TEST(TourUploaderNoServerTest, TimesOutWithTheDomainInTheMessage) {
  proto::Bus bus(TestBusOptions());
  TourUploaderOptions options = TestOptions(UniqueName("lonely"));
  options.server_timeout_s = 0.5;
  const Clock::time_point start = Clock::now();
  EXPECT_THAT([&] { TourUploader uploader(bus, options); },
              ThrowsMessage<Error>(HasSubstr("no smnet server on DDS domain " +
                                             std::to_string(TestBusOptions().domain_id) +
                                             " (configs/cyclonedds.xml) answered within 0.5 s")));
  const auto elapsed = Clock::now() - start;
  EXPECT_GE(elapsed, std::chrono::milliseconds(500));
  EXPECT_LT(elapsed, std::chrono::seconds(2));
}

TEST_F(TourUploaderTest, RejectsAMixOfColourModes) {
  FakeServer server(server_bus_, FakeServerBehaviour());
  TourUploader uploader(client_bus_, TestOptions(env_));
  uploader.AddPoints(GridPoints(3, 0.0f));
  PointCloud plain;
  plain.positions.push_back(Eigen::Vector3f(5.0f, 5.0f, 0.0f));
  EXPECT_THAT([&] { uploader.AddPoints(plain); },
              ThrowsMessage<InputError>(HasSubstr("points without colours after points with colours")));
  plain.positions[0].x() = std::nanf("");
  plain.colors.push_back(Rgb(1, 1, 1));
  EXPECT_THAT([&] { uploader.AddPoints(plain); }, ThrowsMessage<InputError>(HasSubstr("point 0 of the input is not finite")));
}

TEST(TourUploaderOptionsTest, CheckNamesTheFieldAndReadOptionsReadsEveryKey) {
  TourUploaderOptions options;
  options.environment = "flat";
  options.tour = "bad tour";
  EXPECT_THAT([&] { options.Check(); }, ThrowsMessage<OptionsError>(HasSubstr("TourUploaderOptions.tour = 'bad tour'")));
  options.tour = "monday";
  options.busy_retry_s = 0.0;
  EXPECT_THAT([&] { options.Check(); }, ThrowsMessage<OptionsError>(HasSubstr("TourUploaderOptions.busy_retry_s")));

  TourUploaderOptions read;
  LoadOptions(OptionsNode::Parse("environment: flat\ntour: monday\nvoxel_grid: {voxel_size: 0.05}\nvoxelize_points: false\n"
                                 "max_height_above_camera: 0.7\nchunking: {max_points_per_chunk: 1000, encode: {speed: 9}}\n"
                                 "server_timeout_s: 3\ncommit_answer_timeout_s: 4\nprocessing_timeout_s: 5\n"
                                 "chunk_settle_s: 0.5\nbusy_retry_s: 6\nresend_interval_s: 7\nmax_resend_rounds: 8\n"
                                 "server_lost_timeout_s: 9\n",
                                 "client.yaml"),
              &read);
  EXPECT_EQ(read.environment, "flat");
  EXPECT_EQ(read.tour, "monday");
  EXPECT_EQ(read.voxel_grid.voxel_size, 0.05);
  EXPECT_FALSE(read.voxelize_points);
  EXPECT_EQ(read.max_height_above_camera, 0.7);
  EXPECT_EQ(read.chunking.max_points_per_chunk, 1000);
  EXPECT_EQ(read.chunking.encode.speed, 9);
  EXPECT_EQ(std::make_tuple(read.server_timeout_s, read.commit_answer_timeout_s, read.processing_timeout_s,
                            read.chunk_settle_s, read.busy_retry_s, read.resend_interval_s, read.max_resend_rounds,
                            read.server_lost_timeout_s),
            std::make_tuple(3.0, 4.0, 5.0, 0.5, 6.0, 7.0, 8, 9.0));
}

}  // namespace
}  // namespace smnet::client
