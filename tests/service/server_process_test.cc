// smnet-server as its own process on loopback DDS, with the shipped detector and matcher, driven by this
// test as the client: two tours of a generated episode give a change report that agrees with the
// episode's ground truth, "where did X go" finds a moved object, a kill -9 loses nothing, bad input is
// answered without harm, four environments upload at once, and a tour name keeps one content.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <optional>
#include <thread>

#include "client/tour_uploader.h"
#include "common/options.h"
#include "proto/bus.h"
#include "proto/tour_chunks.h"
#include "server/match/tools/report_truth.h"
#include "sim/assets.h"
#include "sim/episode.h"
#include "tests/testing/dds_domain.h"
// After Eigen (through the headers above): OpenSSL's headers, which httplib.h includes, define a macro that
// breaks Eigen's product kernels when they come first.
#include <httplib.h>

namespace smnet::service {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;
using std::chrono::seconds;

const char* const kServer = SMNET_SERVER_BINARY;

int DomainId() { return smnet::testing::ClaimTestDomain(); }

// The server's HTTP port: one per claimed DDS domain (10 to 209), so parallel test processes never share it.
int HttpPort() { return 20000 + DomainId(); }

// A running smnet-server; killed (SIGKILL) if the test did not stop it.
class ServerProcess {
 public:
  ServerProcess(const std::string& config, const std::string& data_dir) {
    const std::string domain = std::to_string(DomainId());  // claimed before fork, by this process
    pid_ = fork();
    if (pid_ == 0) {
      execl(kServer, kServer, "--config", config.c_str(), "--data-dir", data_dir.c_str(), "--domain", domain.c_str(),
            "--log-level", "warn", static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  ~ServerProcess() {
    if (pid_ > 0) Kill(SIGKILL);
  }
  // Sends `signal` and returns the exit status (or 128 + the signal that ended it).
  int Kill(int signal) {
    kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

 private:
  pid_t pid_ = -1;
};

// The client side: the protocol's writers and readers, and waits on what the server says.
class Client {
 public:
  Client()
      : bus_(Options()),
        statuses_(bus_, {proto::kEveryEnvironment}),
        reports_(bus_, {proto::kEveryEnvironment}),
        replies_(bus_, {proto::ClientPartition(Name())}),
        health_(bus_) {}

  static proto::BusOptions Options() {
    proto::BusOptions options;
    options.domain_id = DomainId();
    options.config_file = "configs/cyclonedds.xml";
    return options;
  }

  // This client's name in queries, and so its reply partition.
  static std::string Name() { return "test-" + std::to_string(getpid()); }

  void Upload(const proto::EncodedTour& tour) {
    for (const proto::TourChunk& chunk : tour.chunks) Send(chunk);
    Send(tour.commit);
  }
  void Send(const proto::TourChunk& chunk) { WriterOf(chunks_, chunk.environment).Write(chunk); }
  void Send(const proto::TourCommit& commit) { WriterOf(commits_, commit.environment).Write(commit); }

  // True once the server's health writer is alive and its readers of chunks, commits and queries match.
  bool WaitForServer(seconds timeout) {
    return health_.WaitForWriters(1, timeout) && WriterOf(chunks_, "home").WaitForReaders(1, timeout) &&
           WriterOf(commits_, "home").WaitForReaders(1, timeout) &&
           WriterOf(queries_, "home", {proto::ClientPartition(Name())}).WaitForReaders(1, timeout);
  }

  // The first status of (env, tour) that satisfies `done`, or none after `timeout`.
  std::optional<proto::TourStatus> WaitStatus(const std::string& env, const std::string& tour,
                                              const std::function<bool(const proto::TourStatus&)>& done, seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      for (const proto::TourStatus& s : statuses_.Take(milliseconds(100), 256)) {
        latest_[s.environment + "/" + s.tour] = s;
      }
      const auto it = latest_.find(env + "/" + tour);
      if (it != latest_.end() && done(it->second)) return it->second;
    }
    return std::nullopt;
  }
  std::optional<proto::TourStatus> WaitFinal(const std::string& env, const std::string& tour, seconds timeout) {
    return WaitStatus(env, tour, [](const proto::TourStatus& s) { return proto::IsFinal(s.state); }, timeout);
  }

  std::optional<proto::ChangeReport> WaitReport(const std::string& env, const std::string& tour_b, seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      for (const proto::ChangeReport& r : reports_.Take(milliseconds(100))) {
        if (r.environment == env && r.tour_b == tour_b) return r;
      }
    }
    return std::nullopt;
  }

  std::optional<proto::ObjectQueryReply> Ask(proto::ObjectQuery query, seconds timeout) {
    query.client = Name();
    query.correlation_id = ++next_id_;
    WriterOf(queries_, query.environment, {proto::ClientPartition(Name())}).Write(query);
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      for (const proto::ObjectQueryReply& r : replies_.Take(milliseconds(100))) {
        if (r.client == query.client && r.correlation_id == query.correlation_id) return r;
      }
    }
    return std::nullopt;
  }

  int ServersAlive() const { return health_.MatchedWriters(); }

  // Writes `chunk` and `commit` from a writer in `partitions`, whatever environment they name.
  void SendFrom(const proto::Partitions& partitions, const proto::TourChunk& chunk, const proto::TourCommit& commit) {
    proto::Writer<proto::TourChunk> chunks(bus_, partitions);
    proto::Writer<proto::TourCommit> commits(bus_, partitions);
    chunks.WaitForReaders(1, seconds(10));
    commits.WaitForReaders(1, seconds(10));
    chunks.Write(chunk);
    commits.Write(commit);
  }

 private:
  // Writers of M by environment, each in its environment's partition (and `extra`), as a client writes;
  // a new one waits for the server's reader first.
  template <typename M>
  using Writers = std::map<std::string, std::unique_ptr<proto::Writer<M>>>;
  template <typename M>
  proto::Writer<M>& WriterOf(Writers<M>& writers, const std::string& env, proto::Partitions extra = {}) {
    std::unique_ptr<proto::Writer<M>>& writer = writers[env];
    if (writer == nullptr) {
      extra.insert(extra.begin(), proto::EnvironmentPartition(env));
      writer = std::make_unique<proto::Writer<M>>(bus_, extra);
      writer->WaitForReaders(1, seconds(10));
    }
    return *writer;
  }

  proto::Bus bus_;
  Writers<proto::TourChunk> chunks_;
  Writers<proto::TourCommit> commits_;
  Writers<proto::ObjectQuery> queries_;
  proto::Reader<proto::TourStatus> statuses_;
  proto::Reader<proto::ChangeReport> reports_;
  proto::Reader<proto::ObjectQueryReply> replies_;
  proto::Reader<proto::ServerHealth> health_;
  std::map<std::string, proto::TourStatus> latest_;
  uint64_t next_id_ = 0;
};

class ServerProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const sim::AssetLibrary assets(LoadOptionsFile<sim::CategoryCatalogOptions>("configs/categories.yaml", "catalog"));
    const sim::EpisodeOptions options = sim::LoadEpisodeOptions("configs/sim.yaml", "small");
    episode_ = new sim::Episode(sim::GenerateEpisode(options, assets, sim::Split::kTest, 4242, "server-test"));
  }
  static void TearDownTestSuite() { delete episode_; }

  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("smnet_server_test_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    config_ = (dir_ / "server.yaml").string();
    std::ofstream(config_) << "service:\n"
                              "  detector_model: models/detector-homes-2026.pt\n"
                              "  matcher: models/matcher-smnet.pt\n"
                              "  health_period_s: 0.5\n"
                              "  limits: {commit_timeout_s: 5}\n"
                              "bus:\n"
                              "  config_file: configs/cyclonedds.xml\n"
                              "http:\n"
                              "  port: " << HttpPort() << "\n";
  }
  void TearDown() override { fs::remove_all(dir_); }

  static proto::EncodedTour Tour(const std::string& env, const std::string& name, const PointCloud& cloud) {
    return proto::EncodeTour(env, name, cloud, proto::ChunkingOptions());
  }

  static sim::Episode* episode_;
  fs::path dir_;
  std::string config_;
};
sim::Episode* ServerProcessTest::episode_ = nullptr;

TEST_F(ServerProcessTest, TwoToursGiveAReportThatAgreesWithTheGroundTruth) {
  ServerProcess server(config_, (dir_ / "data").string());
  Client client;
  ASSERT_TRUE(client.WaitForServer(seconds(60)));
  client.Upload(Tour("home", "a", episode_->a.cloud));
  client.Upload(Tour("home", "b", episode_->b.cloud));
  const std::optional<proto::ChangeReport> report = client.WaitReport("home", "b", seconds(120));
  ASSERT_TRUE(report.has_value());
  EXPECT_EQ(report->tour_a, "a");

  const match::ReportAgreement agreement = match::CompareReportWithTruth(*report, *episode_);
  ASSERT_GT(agreement.rows.size(), 10u);
  RecordProperty("state_agreement", std::to_string(agreement.Fraction()));
  std::cout << agreement.Table();
  EXPECT_GE(agreement.Fraction(), SERVER_MIN_STATE_AGREEMENT);
  std::optional<proto::ObjectChange> moved_found;
  for (const match::ReportAgreement::Row& row : agreement.rows) {
    if (!row.agrees || row.truth != ObjectState::kMoved) continue;
    for (const proto::ObjectChange& c : report->objects) {
      if (c.uid == row.uid) moved_found = c;
    }
  }

  // "Where did X go" for a moved object the report got right: its new place.
  ASSERT_TRUE(moved_found.has_value()) << "no moved object was reported as moved";
  proto::ObjectQuery query;
  query.environment = "home";
  query.kind = proto::QueryKind::kUid;
  query.uid = moved_found->uid;
  const std::optional<proto::ObjectQueryReply> reply = client.Ask(query, seconds(10));
  ASSERT_TRUE(reply.has_value());
  ASSERT_TRUE(reply->ok) << reply->error;
  ASSERT_EQ(reply->objects.size(), 1u);
  EXPECT_EQ(reply->objects[0].state, ObjectState::kMoved);
  EXPECT_NEAR((reply->objects[0].now.center - moved_found->after.center).norm(), 0.0, 1e-6);
  EXPECT_TRUE(reply->objects[0].has_was);

  query.environment = "elsewhere";
  const std::optional<proto::ObjectQueryReply> unknown = client.Ask(query, seconds(10));
  ASSERT_TRUE(unknown.has_value());
  EXPECT_FALSE(unknown->ok);
  EXPECT_THAT(unknown->error, ::testing::HasSubstr("unknown environment"));

  // What a monitoring system reads meanwhile: both tours done, their chunks, each stage timed.
  httplib::Client http("127.0.0.1", HttpPort());
  const auto health = http.Get("/health");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  const auto metrics = http.Get("/metrics");
  ASSERT_TRUE(metrics);
  ASSERT_EQ(metrics->status, 200);
  const size_t chunks = proto::EncodeTour("home", "a", episode_->a.cloud, proto::ChunkingOptions()).chunks.size() +
                        proto::EncodeTour("home", "b", episode_->b.cloud, proto::ChunkingOptions()).chunks.size();
  EXPECT_THAT(metrics->body, ::testing::HasSubstr("\nsmnet_tours_total{state=\"done\"} 2\n"));
  EXPECT_THAT(metrics->body, ::testing::HasSubstr("\nsmnet_upload_chunks_total " + std::to_string(chunks) + "\n"));
  EXPECT_THAT(metrics->body, ::testing::HasSubstr("\nsmnet_stage_seconds_count{stage=\"detect\"} 2\n"));
  EXPECT_THAT(metrics->body, ::testing::HasSubstr("\nsmnet_stage_seconds_count{stage=\"match\"} 2\n"));
  EXPECT_THAT(metrics->body, ::testing::HasSubstr("smnet_model_info{model=\"detector-homes-2026.pt "));

  EXPECT_EQ(server.Kill(SIGTERM), 0);
}

TEST_F(ServerProcessTest, KillNineDuringProcessingLosesNothing) {
  const std::string data = (dir_ / "data").string();
  {
    ServerProcess server(config_, data);
    Client client;
    ASSERT_TRUE(client.WaitForServer(seconds(60)));
    client.Upload(Tour("home", "a", episode_->a.cloud));
    ASSERT_TRUE(client.WaitStatus("home", "a", [](const proto::TourStatus& s) {
      return s.state == proto::TourState::kDetecting;
    }, seconds(60)));
    server.Kill(SIGKILL);
  }
  ServerProcess server(config_, data);
  Client client;
  ASSERT_TRUE(client.WaitForServer(seconds(60)));
  // The report reaches a client that joins after it was published (TRANSIENT_LOCAL), or once the restarted
  // server has processed the tour again.
  const std::optional<proto::ChangeReport> report = client.WaitReport("home", "a", seconds(120));
  ASSERT_TRUE(report.has_value());
  EXPECT_GT(report->objects.size(), 5u);
  const std::optional<proto::TourStatus> status = client.WaitFinal("home", "a", seconds(10));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->state, proto::TourState::kDone);
}

TEST_F(ServerProcessTest, BadInputIsAnsweredAndFourEnvironmentsUploadAtOnce) {
  ServerProcess server(config_, (dir_ / "data").string());
  Client client;
  ASSERT_TRUE(client.WaitForServer(seconds(60)));
  const proto::EncodedTour tour = Tour("bad", "t", episode_->a.cloud);

  // A tour of "bad" sent from the partition of another environment is refused before the service sees it.
  proto::TourChunk intruder = tour.chunks[0];
  intruder.tour = "intruder";
  proto::TourCommit intruder_commit = tour.commit;
  intruder_commit.tour = "intruder";
  client.SendFrom({proto::EnvironmentPartition("other")}, intruder, intruder_commit);

  proto::TourChunk corrupt = tour.chunks[0];
  corrupt.payload[100] ^= 0xff;
  client.Send(corrupt);
  ASSERT_TRUE(client.WaitStatus("bad", "t", [](const proto::TourStatus& s) {
    return s.reason.find("CRC mismatch") != std::string::npos;
  }, seconds(20)));

  proto::TourChunk garbage = tour.chunks[0];
  garbage.tour = "garbage";
  garbage.payload.assign(4096, 0x17);
  garbage.crc32 = Crc32(garbage.payload.data(), garbage.payload.size());
  client.Send(garbage);
  const std::optional<proto::TourStatus> failed = client.WaitFinal("bad", "garbage", seconds(20));
  ASSERT_TRUE(failed.has_value());
  EXPECT_EQ(failed->state, proto::TourState::kFailed);

  proto::TourCommit incomplete = tour.commit;
  incomplete.tour = "incomplete";
  client.Send(incomplete);
  const std::optional<proto::TourStatus> waiting = client.WaitStatus("bad", "incomplete", [](const proto::TourStatus& s) {
    return !s.missing_chunks.empty();
  }, seconds(20));
  ASSERT_TRUE(waiting.has_value());
  EXPECT_EQ(waiting->missing_chunks.size(), tour.chunks.size());
  const std::optional<proto::TourStatus> timed_out = client.WaitFinal("bad", "incomplete", seconds(30));
  ASSERT_TRUE(timed_out.has_value());
  EXPECT_THAT(timed_out->reason, ::testing::HasSubstr("still missing"));
  // By now the intruder's samples, sent first, have long been taken: refused, they left no status or file.
  EXPECT_FALSE(client.WaitStatus("bad", "intruder", [](const proto::TourStatus&) { return true; }, seconds(1)));
  EXPECT_FALSE(fs::exists(dir_ / "data" / "envs" / "bad" / "tours" / "intruder"));

  // Four environments at once, each uploading from its own thread.
  std::vector<std::thread> uploads;
  for (int e = 0; e < 4; ++e) {
    uploads.emplace_back([e] {
      Client uploader;
      uploader.WaitForServer(seconds(60));
      uploader.Upload(Tour("env" + std::to_string(e), "a", episode_->a.cloud));
    });
  }
  for (std::thread& t : uploads) t.join();
  for (int e = 0; e < 4; ++e) {
    const std::optional<proto::TourStatus> done = client.WaitFinal("env" + std::to_string(e), "a", seconds(180));
    ASSERT_TRUE(done.has_value()) << e;
    EXPECT_EQ(done->state, proto::TourState::kDone) << done->reason;
  }
  EXPECT_EQ(client.ServersAlive(), 1);
  EXPECT_EQ(server.Kill(SIGTERM), 0);
}

client::TourUploaderOptions UploaderOptions(const std::string& env, const std::string& tour, uint64_t upload_id) {
  client::TourUploaderOptions options;
  options.environment = env;
  options.tour = tour;
  options.voxelize_points = false;
  options.server_timeout_s = 60;
  options.commit_answer_timeout_s = 60;
  options.upload_id = upload_id;
  return options;
}

// One upload of `cloud` as the smnet client makes it (client::TourUploader), on its own bus.
client::UploadResult UploadAs(const std::string& env, const std::string& tour, const PointCloud& cloud) {
  proto::Bus bus(Client::Options());
  client::TourUploader uploader(bus, UploaderOptions(env, tour, 0));
  uploader.AddPoints(cloud);
  return uploader.Finish();
}

TEST_F(ServerProcessTest, ATourNameKeepsOneContentWhateverOtherClientsUpload) {
  ServerProcess server(config_, (dir_ / "data").string());
  Client client;
  ASSERT_TRUE(client.WaitForServer(seconds(60)));

  // Two clients upload different clouds as home/a at once: one tour is processed, the other client is told.
  client::UploadResult results[2];
  std::thread other([&] { results[1] = UploadAs("home", "a", episode_->b.cloud); });
  results[0] = UploadAs("home", "a", episode_->a.cloud);
  other.join();
  const int done = (results[0].state == proto::TourState::kDone) + (results[1].state == proto::TourState::kDone);
  ASSERT_EQ(done, 1) << results[0].reason << " | " << results[1].reason;
  const client::UploadResult& refused = results[0].state == proto::TourState::kDone ? results[1] : results[0];
  EXPECT_THAT(refused.reason, ::testing::AnyOf(::testing::HasSubstr("already exists with other content"),
                                               ::testing::HasSubstr("is being uploaded by another client")));
  const PointCloud& kept = results[0].state == proto::TourState::kDone ? episode_->a.cloud : episode_->b.cloud;
  const PointCloud& lost = results[0].state == proto::TourState::kDone ? episode_->b.cloud : episode_->a.cloud;

  // Later: other content under the name is refused, the same content again is the same done tour.
  const client::UploadResult again_other = UploadAs("home", "a", lost);
  EXPECT_EQ(again_other.state, proto::TourState::kFailed);
  EXPECT_THAT(again_other.reason, ::testing::HasSubstr("already exists with other content"));
  const client::UploadResult again_same = UploadAs("home", "a", kept);
  EXPECT_EQ(again_same.state, proto::TourState::kDone) << again_same.reason;
  ASSERT_TRUE(again_same.report.has_value());
  EXPECT_EQ(again_same.report->tour_b, "a");
  EXPECT_EQ(server.Kill(SIGTERM), 0);
}

// Each object's (label, state) of a report, sorted: two reports of the same clouds agree on it.
std::vector<std::pair<std::string, ObjectState>> LabelStates(const proto::ChangeReport& report) {
  std::vector<std::pair<std::string, ObjectState>> states;
  for (const proto::ObjectChange& change : report.objects) states.emplace_back(change.label, change.state);
  std::sort(states.begin(), states.end());
  return states;
}

TEST_F(ServerProcessTest, AReplacedTourIsReportedAsIfItsFirstContentHadNeverCome) {
  ServerProcess server(config_, (dir_ / "data").string());
  Client client;
  ASSERT_TRUE(client.WaitForServer(seconds(60)));
  // home: a, then b uploaded with a's cloud by mistake, then b replaced by its own cloud; clean: a, then b.
  ASSERT_EQ(UploadAs("home", "a", episode_->a.cloud).state, proto::TourState::kDone);
  ASSERT_EQ(UploadAs("home", "b", episode_->a.cloud).state, proto::TourState::kDone);
  proto::Bus bus(Client::Options());
  client::TourUploaderOptions options = UploaderOptions("home", "b", 0);
  options.replace = true;
  client::TourUploader replacing(bus, options);
  replacing.AddPoints(episode_->b.cloud);
  const client::UploadResult replaced = replacing.Finish();
  ASSERT_EQ(replaced.state, proto::TourState::kDone) << replaced.reason;
  ASSERT_TRUE(replaced.report.has_value());
  EXPECT_EQ(replaced.report->tour_a, "a");
  ASSERT_EQ(UploadAs("clean", "a", episode_->a.cloud).state, proto::TourState::kDone);
  const client::UploadResult clean = UploadAs("clean", "b", episode_->b.cloud);
  ASSERT_TRUE(clean.report.has_value());
  EXPECT_EQ(LabelStates(*replaced.report), LabelStates(*clean.report));
  // a is no longer the latest tour of home, so it cannot be replaced.
  client::TourUploaderOptions replace_a = UploaderOptions("home", "a", 0);
  replace_a.replace = true;
  client::TourUploader refused(bus, replace_a);
  refused.AddPoints(episode_->b.cloud);
  const client::UploadResult refusal = refused.Finish();
  EXPECT_EQ(refusal.state, proto::TourState::kFailed);
  EXPECT_THAT(refusal.reason, ::testing::HasSubstr("home/b came after a"));
  EXPECT_EQ(server.Kill(SIGTERM), 0);
}

TEST_F(ServerProcessTest, AnUploadRunAgainWithItsIdContinuesWhereAnotherIdIsRefused) {
  ServerProcess server(config_, (dir_ / "data").string());
  Client client;
  ASSERT_TRUE(client.WaitForServer(seconds(60)));
  client::TourUploaderOptions options = UploaderOptions("home", "a", 1234);
  options.chunking.max_points_per_chunk = static_cast<int>(episode_->a.cloud.size() / 4 + 1);
  proto::Bus bus(Client::Options());
  {  // a client that dies after its chunks, before its commit
    client::TourUploader uploader(bus, options);
    uploader.AddPoints(episode_->a.cloud);
    ASSERT_TRUE(client.WaitStatus("home", "a", [](const proto::TourStatus& s) { return s.chunks_received >= 3; },
                                  seconds(20)));
  }
  client::TourUploaderOptions other_id = options;
  other_id.upload_id = 99;
  client::TourUploader other(bus, other_id);
  other.AddPoints(episode_->a.cloud);
  const client::UploadResult refused = other.Finish();
  EXPECT_EQ(refused.state, proto::TourState::kFailed);
  EXPECT_THAT(refused.reason, ::testing::HasSubstr("is being uploaded by another client"));
  client::TourUploader again(bus, options);
  again.AddPoints(episode_->a.cloud);
  const client::UploadResult result = again.Finish();
  EXPECT_EQ(result.state, proto::TourState::kDone) << result.reason;
  EXPECT_EQ(server.Kill(SIGTERM), 0);
}

TEST_F(ServerProcessTest, AnUploadGoesOnAfterTheServerIsKilledAndRestartedMidUpload) {
  const std::string data = (dir_ / "data").string();
  auto server = std::make_unique<ServerProcess>(config_, data);
  Client client;
  ASSERT_TRUE(client.WaitForServer(seconds(60)));
  proto::Bus bus(Client::Options());
  client::TourUploaderOptions options;
  options.environment = "home";
  options.tour = "a";
  options.voxelize_points = false;
  options.chunking.max_points_per_chunk = static_cast<int>(episode_->a.cloud.size() / 10 + 1);
  options.server_timeout_s = 60;
  options.commit_answer_timeout_s = 60;
  std::vector<std::string> events;
  bool restarted = false;
  client::TourUploader uploader(bus, options, [&](const client::UploadProgress& progress) {
    if (!progress.event.empty()) events.push_back(progress.event);
    // kill -9 after the third chunk and start again at once: the chunks sent meanwhile reach no server.
    if (!restarted && progress.phase == client::UploadProgress::Phase::kUploading && progress.chunks_sent == 3) {
      server->Kill(SIGKILL);
      server = std::make_unique<ServerProcess>(config_, data);
      restarted = true;
    }
  });
  uploader.AddPoints(episode_->a.cloud);
  const client::UploadResult result = uploader.Finish();
  ASSERT_TRUE(restarted);
  EXPECT_EQ(result.state, proto::TourState::kDone) << result.reason;
  EXPECT_TRUE(result.report.has_value());
  EXPECT_GT(result.chunks_resent, 0u);
  EXPECT_THAT(events, ::testing::Contains(::testing::HasSubstr("committing home/a again")));
  EXPECT_EQ(server->Kill(SIGTERM), 0);
}

}  // namespace
}  // namespace smnet::service
