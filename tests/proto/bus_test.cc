// The bus in one process: every message type round-trips through DDS with configs/cyclonedds.xml, name
// bounds, keep-last-1 state topics, disposes, timeouts, options and configuration errors.
#include "proto/bus.h"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/draco_codec.h"
#include "common/error.h"
#include "tests/proto/bus_testing.h"

namespace smnet::proto {
namespace {

using std::chrono::milliseconds;
using testing::TestBusOptions;
using testing::UniqueName;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

constexpr milliseconds kDiscovery(5000);
constexpr milliseconds kArrival(5000);

// Writes `message` on a fresh writer and returns what a reader on the same bus takes.
template <typename M>
M RoundTrip(Bus& bus, const M& message) {
  Reader<M> reader(bus);
  Writer<M> writer(bus);
  EXPECT_TRUE(writer.WaitForReaders(1, kDiscovery));
  EXPECT_TRUE(reader.WaitForWriters(1, kDiscovery));
  writer.Write(message);
  std::vector<M> taken = reader.Take(kArrival);
  EXPECT_EQ(taken.size(), 1u);
  return taken.empty() ? M() : taken.front();
}

Box3 MakeBox(double seed) {
  Box3 box;
  box.center = Eigen::Vector3d(seed, -2.0 * seed, 0.5 + seed);
  box.size = Eigen::Vector3d(0.4 + seed, 0.6, 0.9);
  box.yaw = 0.1 * seed;
  return box;
}

void ExpectBoxEq(const Box3& a, const Box3& b) {
  EXPECT_EQ(a.center, b.center);
  EXPECT_EQ(a.size, b.size);
  EXPECT_EQ(a.yaw, b.yaw);
}

class BusTest : public ::testing::Test {
 protected:
  Bus bus_{TestBusOptions()};
  const std::string env_ = UniqueName("env");
};

TEST_F(BusTest, TourChunkRoundTrips) {
  TourChunk chunk;
  chunk.environment = env_;
  chunk.tour = "tour-1";
  chunk.index = 7;
  chunk.payload = {1, 2, 3, 250, 0, 9};
  chunk.crc32 = Crc32(chunk.payload.data(), chunk.payload.size());
  chunk.upload = 0xFEDCBA9876543210ull;
  chunk.replace = true;
  const TourChunk got = RoundTrip(bus_, chunk);
  EXPECT_EQ(got.upload, chunk.upload);
  EXPECT_TRUE(got.replace);
  EXPECT_EQ(got.environment, chunk.environment);
  EXPECT_EQ(got.tour, chunk.tour);
  EXPECT_EQ(got.index, 7u);
  EXPECT_EQ(got.crc32, chunk.crc32);
  EXPECT_EQ(got.payload, chunk.payload);
}

TEST_F(BusTest, TourCommitRoundTrips) {
  TourCommit commit;
  commit.environment = env_;
  commit.tour = "tour-1";
  commit.chunk_count = 12;
  commit.point_count = 5'000'000'000ull;
  commit.checksum = 0xDEADBEEF;
  commit.upload = 42;
  commit.replace = true;
  commit.views.camera = PinholeCamera{320, 240, 160.0, 161.0, 159.5, 119.5};
  const Rigid3d turned(Eigen::Quaterniond(0.6, 0.0, 0.0, 0.8), Eigen::Vector3d(1, 2, 1.5));
  commit.views.world_from_camera = {Rigid3d(), turned};
  const TourCommit got = RoundTrip(bus_, commit);
  ASSERT_EQ(got.views.world_from_camera.size(), 2u);
  EXPECT_EQ(got.views.camera.width, 320);
  EXPECT_EQ(got.views.camera.fy, 161.0);
  EXPECT_EQ(got.views.camera.cy, 119.5);
  EXPECT_TRUE(got.views.world_from_camera[1].translation.isApprox(Eigen::Vector3d(1, 2, 1.5)));
  EXPECT_NEAR(got.views.world_from_camera[1].rotation.angularDistance(turned.rotation), 0.0, 1e-12);
  EXPECT_EQ(got.upload, 42u);
  EXPECT_TRUE(got.replace);
  EXPECT_EQ(got.environment, commit.environment);
  EXPECT_EQ(got.tour, commit.tour);
  EXPECT_EQ(got.chunk_count, 12u);
  EXPECT_EQ(got.point_count, 5'000'000'000ull);
  EXPECT_EQ(got.checksum, 0xDEADBEEFu);
}

TEST_F(BusTest, TourStatusRoundTrips) {
  TourStatus status;
  status.environment = env_;
  status.tour = "tour-1";
  status.state = TourState::kDetecting;
  status.progress = 0.25f;
  status.chunks_received = 10;
  status.missing_chunks = {3, 8, 11};
  status.reason = "waiting for 3 chunks";
  status.stamp_ns = NowNs();
  const TourStatus got = RoundTrip(bus_, status);
  EXPECT_EQ(got.environment, status.environment);
  EXPECT_EQ(got.tour, status.tour);
  EXPECT_EQ(got.state, TourState::kDetecting);
  EXPECT_EQ(got.progress, 0.25f);
  EXPECT_EQ(got.chunks_received, 10u);
  EXPECT_EQ(got.missing_chunks, status.missing_chunks);
  EXPECT_EQ(got.reason, status.reason);
  EXPECT_EQ(got.stamp_ns, status.stamp_ns);
}

TEST_F(BusTest, ChangeReportRoundTrips) {
  ChangeReport report;
  report.environment = env_;
  report.tour_a = "monday";
  report.tour_b = "tuesday";
  report.checksum_b = 0xCAFEF00D;
  report.aligned = true;
  report.b_from_a_yaw = 0.3;
  report.b_from_a_translation = Eigen::Vector3d(1.0, -2.0, 0.01);
  for (int i = 0; i < 3; ++i) {
    ObjectChange change;
    change.uid = 100 + i;
    change.label = i == 0 ? "chair" : "table";
    change.state = i == 0 ? ObjectState::kMoved : i == 1 ? ObjectState::kAdded : ObjectState::kRemoved;
    change.has_before = i != 1;
    change.before = MakeBox(i);
    change.has_after = i != 2;
    change.after = MakeBox(i + 0.5);
    change.displacement = Eigen::Vector3d(0.5 * i, 0.0, -0.1);
    change.confidence = 0.9 - 0.1 * i;
    report.objects.push_back(change);
  }
  report.stamp_ns = NowNs();
  const ChangeReport got = RoundTrip(bus_, report);
  EXPECT_EQ(got.environment, report.environment);
  EXPECT_EQ(got.tour_a, "monday");
  EXPECT_EQ(got.tour_b, "tuesday");
  EXPECT_EQ(got.checksum_b, 0xCAFEF00Du);
  EXPECT_TRUE(got.aligned);
  EXPECT_EQ(got.b_from_a_yaw, 0.3);
  EXPECT_EQ(got.b_from_a_translation, report.b_from_a_translation);
  EXPECT_EQ(got.stamp_ns, report.stamp_ns);
  ASSERT_EQ(got.objects.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const ObjectChange& a = got.objects[i];
    const ObjectChange& b = report.objects[i];
    EXPECT_EQ(a.uid, b.uid);
    EXPECT_EQ(a.label, b.label);
    EXPECT_EQ(a.state, b.state);
    EXPECT_EQ(a.has_before, b.has_before);
    ExpectBoxEq(a.before, b.before);
    EXPECT_EQ(a.has_after, b.has_after);
    ExpectBoxEq(a.after, b.after);
    EXPECT_EQ(a.displacement, b.displacement);
    EXPECT_EQ(a.confidence, b.confidence);
  }
}

TEST_F(BusTest, EveryObjectStateRoundTripsThroughTheIdl) {
  // Unobserved, the last IDL enumerator, and every other state survive the C sample conversion and Cyclone.
  ChangeReport report;
  report.environment = env_;
  report.tour_b = "tuesday";
  ObjectQueryReply reply;
  reply.client = UniqueName("client");
  reply.correlation_id = 44;
  reply.ok = true;
  for (int s = 0; s < kNumObjectStates; ++s) {
    ObjectChange change;
    change.uid = 200 + s;
    change.label = "lamp";
    change.state = static_cast<ObjectState>(s);
    change.has_before = true;
    change.before = MakeBox(s);
    report.objects.push_back(change);
    ObjectLocation location;
    location.uid = 200 + s;
    location.label = "lamp";
    location.state = static_cast<ObjectState>(s);
    reply.objects.push_back(location);
  }
  const ChangeReport got_report = RoundTrip(bus_, report);
  const ObjectQueryReply got_reply = RoundTrip(bus_, reply);
  ASSERT_EQ(got_report.objects.size(), static_cast<size_t>(kNumObjectStates));
  ASSERT_EQ(got_reply.objects.size(), static_cast<size_t>(kNumObjectStates));
  for (int s = 0; s < kNumObjectStates; ++s) {
    EXPECT_EQ(got_report.objects[s].state, static_cast<ObjectState>(s)) << ObjectStateName(static_cast<ObjectState>(s));
    EXPECT_EQ(got_reply.objects[s].state, static_cast<ObjectState>(s)) << ObjectStateName(static_cast<ObjectState>(s));
  }
  EXPECT_EQ(got_report.objects.back().state, ObjectState::kUnobserved);
}

TEST_F(BusTest, ObjectQueryRoundTrips) {
  ObjectQuery query;
  query.client = UniqueName("client");
  query.correlation_id = 42;
  query.environment = env_;
  query.kind = QueryKind::kChangesSince;
  query.label = "chair";
  query.uid = 77;
  query.since_tour = "monday";
  const ObjectQuery got = RoundTrip(bus_, query);
  EXPECT_EQ(got.client, query.client);
  EXPECT_EQ(got.correlation_id, 42u);
  EXPECT_EQ(got.environment, query.environment);
  EXPECT_EQ(got.kind, QueryKind::kChangesSince);
  EXPECT_EQ(got.label, "chair");
  EXPECT_EQ(got.uid, 77u);
  EXPECT_EQ(got.since_tour, "monday");
}

TEST_F(BusTest, ObjectQueryReplyRoundTrips) {
  ObjectQueryReply reply;
  reply.client = UniqueName("client");
  reply.correlation_id = 43;
  reply.ok = false;
  reply.error = "unknown uid 9";
  for (int i = 0; i < 2; ++i) {
    ObjectLocation location;
    location.uid = 9 + i;
    location.label = "sofa";
    location.state = i == 0 ? ObjectState::kUnchanged : ObjectState::kRemoved;
    location.present = i == 0;
    location.now = MakeBox(2 + i);
    location.now_tour = "tuesday";
    location.has_was = i == 1;
    location.was = MakeBox(3 + i);
    location.was_tour = "monday";
    location.changed_tour = "tuesday";
    location.changed_ns = 123456789 + i;
    reply.objects.push_back(location);
  }
  const ObjectQueryReply got = RoundTrip(bus_, reply);
  EXPECT_EQ(got.client, reply.client);
  EXPECT_EQ(got.correlation_id, 43u);
  EXPECT_FALSE(got.ok);
  EXPECT_EQ(got.error, reply.error);
  ASSERT_EQ(got.objects.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const ObjectLocation& a = got.objects[i];
    const ObjectLocation& b = reply.objects[i];
    EXPECT_EQ(a.uid, b.uid);
    EXPECT_EQ(a.label, b.label);
    EXPECT_EQ(a.state, b.state);
    EXPECT_EQ(a.present, b.present);
    ExpectBoxEq(a.now, b.now);
    EXPECT_EQ(a.now_tour, b.now_tour);
    EXPECT_EQ(a.has_was, b.has_was);
    ExpectBoxEq(a.was, b.was);
    EXPECT_EQ(a.was_tour, b.was_tour);
    EXPECT_EQ(a.changed_tour, b.changed_tour);
    EXPECT_EQ(a.changed_ns, b.changed_ns);
  }
}

TEST_F(BusTest, ServerHealthRoundTrips) {
  ServerHealth health;
  health.server_id = UniqueName("server");
  health.version = "0.1.0";
  health.models = {"detector 2024-1", "matcher smnet-3"};
  health.queue_depth = 2;
  health.queue_capacity = 8;
  health.environments = {env_, std::string(64, 'x'), "office"};
  health.started_ns = 1000;
  health.stamp_ns = NowNs();
  const ServerHealth got = RoundTrip(bus_, health);
  EXPECT_EQ(got.server_id, health.server_id);
  EXPECT_EQ(got.version, "0.1.0");
  EXPECT_EQ(got.models, health.models);
  EXPECT_EQ(got.queue_depth, 2u);
  EXPECT_EQ(got.queue_capacity, 8u);
  EXPECT_EQ(got.environments, health.environments);
  EXPECT_EQ(got.started_ns, 1000u);
  EXPECT_EQ(got.stamp_ns, health.stamp_ns);
}

TEST_F(BusTest, EmptySequencesAndStringsRoundTrip) {
  ServerHealth health;
  health.server_id = UniqueName("server");
  const ServerHealth got = RoundTrip(bus_, health);
  EXPECT_EQ(got.server_id, health.server_id);
  EXPECT_TRUE(got.version.empty());
  EXPECT_TRUE(got.models.empty());
  EXPECT_TRUE(got.environments.empty());
}

TEST_F(BusTest, NameLongerThan64IsAnInputErrorNamingTheField) {
  Writer<TourCommit> commits(bus_);
  TourCommit commit;
  commit.environment = env_;
  commit.tour = std::string(65, 't');
  EXPECT_THAT([&] { commits.Write(commit); },
              ThrowsMessage<InputError>(HasSubstr("TourCommit.tour is 65 characters long")));
  commit.tour = std::string(64, 't');
  EXPECT_NO_THROW(commits.Write(commit));
  Writer<ServerHealth> health_writer(bus_);
  ServerHealth health;
  health.server_id = UniqueName("server");
  health.environments = {"ok", std::string(70, 'e')};
  EXPECT_THAT([&] { health_writer.Write(health); },
              ThrowsMessage<InputError>(HasSubstr("ServerHealth.environments[1] is 70 characters long")));
  Writer<ChangeReport> reports(bus_);
  ChangeReport report;
  report.environment = env_;
  report.objects.resize(2);
  report.objects[1].label = std::string(100, 'l');
  EXPECT_THAT([&] { reports.Write(report); },
              ThrowsMessage<InputError>(HasSubstr("ChangeReport.objects[1].label is 100 characters long")));
}

TEST_F(BusTest, LateReaderGetsOnlyTheLastOfThreeWritesOfAnInstance) {
  Writer<TourStatus> writer(bus_);
  for (uint32_t version = 0; version < 3; ++version) {
    TourStatus status;
    status.environment = env_;
    status.tour = "tour-1";
    status.chunks_received = version;
    writer.Write(status);
  }
  Reader<TourStatus> reader(bus_);
  const std::vector<TourStatus> taken = reader.Take(kArrival);
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken[0].chunks_received, 2u);
  EXPECT_TRUE(reader.Take(milliseconds(100)).empty());
}

TEST_F(BusTest, DisposeOfAGoneWriterIsNotAMessage) {
  Reader<TourStatus> reader(bus_);
  {
    Writer<TourStatus> writer(bus_);
    TourStatus status;
    status.environment = env_;
    status.tour = "tour-1";
    writer.Write(status);
    ASSERT_EQ(reader.Take(kArrival).size(), 1u);
    EXPECT_EQ(reader.MatchedWriters(), 1);
  }
  // The writer disposed its instance when it went: Take skips that sample and times out.
  EXPECT_TRUE(reader.Take(milliseconds(200)).empty());
  EXPECT_EQ(reader.MatchedWriters(), 0);
}

TEST_F(BusTest, TakeReturnsAtMostMaxSamplesAndTimesOutEmpty) {
  Reader<ObjectQuery> reader(bus_);
  Writer<ObjectQuery> writer(bus_);
  ASSERT_TRUE(writer.WaitForReaders(1, kDiscovery));
  for (uint64_t id = 1; id <= 5; ++id) {
    ObjectQuery query;
    query.client = UniqueName("client");
    query.correlation_id = id;
    writer.Write(query);
  }
  std::vector<uint64_t> ids;
  while (ids.size() < 5) {
    const std::vector<ObjectQuery> taken = reader.Take(kArrival, 2);
    ASSERT_FALSE(taken.empty());
    ASSERT_LE(taken.size(), 2u);
    for (const ObjectQuery& query : taken) ids.push_back(query.correlation_id);
  }
  EXPECT_EQ(ids, (std::vector<uint64_t>{1, 2, 3, 4, 5}));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_TRUE(reader.Take(milliseconds(150)).empty());
  EXPECT_GE(std::chrono::steady_clock::now() - start, milliseconds(140));
}

TEST_F(BusTest, PartitionsSeparateTrafficAndTravelWithEachSample) {
  const std::string a = EnvironmentPartition(UniqueName("a"));
  const std::string b = EnvironmentPartition(UniqueName("b"));
  Reader<TourCommit> every(bus_, {kEveryEnvironment});
  Reader<TourCommit> only_b(bus_, {b});
  Reader<TourCommit> unpartitioned(bus_);
  Writer<TourCommit> writer_a(bus_, {a, ClientPartition("c")});
  ASSERT_TRUE(writer_a.WaitForReaders(1, kDiscovery));
  TourCommit commit;
  commit.environment = env_;
  commit.tour = "in-a";
  writer_a.Write(commit);
  const std::vector<Received<TourCommit>> taken = every.TakeReceived(kArrival);
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken[0].message.tour, "in-a");
  EXPECT_EQ(taken[0].writer_partitions, (Partitions{a, ClientPartition("c")}));
  EXPECT_TRUE(HasPartition(taken[0].writer_partitions, a));
  EXPECT_FALSE(HasPartition(taken[0].writer_partitions, b));
  // The pattern reader matched; the reader of b and the one in the default partition did not.
  EXPECT_EQ(writer_a.MatchedReaders(), 1);
  EXPECT_TRUE(only_b.Take(milliseconds(200)).empty());
  EXPECT_TRUE(unpartitioned.Take(milliseconds(0)).empty());
  // A writer that left before its sample was taken still vouches for it.
  {
    Writer<TourCommit> gone(bus_, {b});
    ASSERT_TRUE(gone.WaitForReaders(2, kDiscovery));
    commit.tour = "from-a-writer-that-left";
    gone.Write(commit);
  }
  const std::vector<Received<TourCommit>> late = every.TakeReceived(kArrival);
  ASSERT_EQ(late.size(), 1u);
  EXPECT_EQ(late[0].message.tour, "from-a-writer-that-left");
  EXPECT_EQ(late[0].writer_partitions, Partitions{b});
  EXPECT_EQ(DescribePartitions({}), "[the default partition]");
  EXPECT_EQ(DescribePartitions({a, "x"}), "[" + a + ", x]");
}

TEST_F(BusTest, SecondBusOnTheDomainSharesItsConfiguration) {
  Bus other(TestBusOptions());
  Reader<TourCommit> reader(other);
  Writer<TourCommit> writer(bus_);
  ASSERT_TRUE(writer.WaitForReaders(1, kDiscovery));
  TourCommit commit;
  commit.environment = env_;
  commit.tour = "tour-2";
  writer.Write(commit);
  const std::vector<TourCommit> taken = reader.Take(kArrival);
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken[0].tour, "tour-2");

  BusOptions defaults = TestBusOptions();
  defaults.config_file.clear();
  EXPECT_THAT([&] { Bus third(defaults); },
              ThrowsMessage<Error>(HasSubstr("already runs the domain with 'configs/cyclonedds.xml'")));
}

TEST(BusOptionsTest, CheckNamesTheBadField) {
  BusOptions options;
  EXPECT_NO_THROW(options.Check());
  options.domain_id = 230;
  EXPECT_THAT([&] { options.Check(); }, ThrowsMessage<OptionsError>(HasSubstr("BusOptions.domain_id = 230")));
  options = BusOptions();
  options.max_blocking_s = 0.0;
  EXPECT_THAT([&] { options.Check(); }, ThrowsMessage<OptionsError>(HasSubstr("BusOptions.max_blocking_s = 0")));
  EXPECT_THAT([&] { Bus bus(options); }, ThrowsMessage<OptionsError>(HasSubstr("BusOptions.max_blocking_s")));
}

TEST(BusOptionsTest, ReadsEveryField) {
  BusOptions options;
  LoadOptions(OptionsNode::Parse("domain_id: 12\nconfig_file: a.xml\nmax_blocking_s: 2.5\n", "test"), &options);
  EXPECT_EQ(options.domain_id, 12);
  EXPECT_EQ(options.config_file, "a.xml");
  EXPECT_EQ(options.max_blocking_s, 2.5);
  EXPECT_THROW(LoadOptions(OptionsNode::Parse("domain_ids: 1\n", "test"), &options), OptionsError);
}

TEST(BusConfigTest, MissingConfigurationFileIsNamed) {
  BusOptions options = TestBusOptions();
  options.config_file = "configs/no-such-cyclonedds.xml";
  const std::string domain = "DDS domain " + std::to_string(options.domain_id);
  EXPECT_THAT([&] { Bus bus(options); },
              ThrowsMessage<InputError>(AllOf(HasSubstr(domain), HasSubstr("configs/no-such-cyclonedds.xml"))));
}

TEST(BusConfigTest, ConfigurationCycloneRejectsIsNamed) {
  const std::string path = ::testing::TempDir() + UniqueName("bad-cyclonedds") + ".xml";
  std::ofstream(path) << "<CycloneDDS><Domain><General><NoSuchSetting/></General></Domain></CycloneDDS>";
  BusOptions options = TestBusOptions();
  options.config_file = path;
  const std::string domain = "DDS domain " + std::to_string(options.domain_id);
  EXPECT_THAT([&] { Bus bus(options); }, ThrowsMessage<Error>(AllOf(HasSubstr(domain), HasSubstr(path))));
  std::remove(path.c_str());
}

// The domain this test process claimed is refused to a script that asks for it first (scripts/dds-domain.sh).
TEST(TestDomainTest, AClaimedDomainIsSkippedByTheDemoScriptsClaim) {
  const int domain = smnet::testing::ClaimTestDomain();
  EXPECT_GE(domain, 10);
  EXPECT_LE(domain, 209);
  EXPECT_EQ(smnet::testing::ClaimTestDomain(), domain);
  const std::string command = "bash -c '. scripts/dds-domain.sh && claim_dds_domain " + std::to_string(domain) +
                              " && echo $dds_domain'";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  int script_domain = -1;
  EXPECT_EQ(std::fscanf(pipe, "%d", &script_domain), 1);
  EXPECT_EQ(pclose(pipe), 0);
  EXPECT_NE(script_domain, domain);
  EXPECT_GE(script_domain, 10);
  EXPECT_LE(script_domain, 209);
}

}  // namespace
}  // namespace smnet::proto
