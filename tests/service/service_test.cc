// The service without DDS: uploads, processing, identities, queries, persistence and every bad input,
// with stage doubles (a detector that finds the coloured blobs of a synthetic cloud and a matcher that
// pairs equal descriptors) and an outbox that records what the service says.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "common/draco_codec.h"
#include "proto/tour_chunks.h"
#include "server/service/service.h"
#include "server/service/tour_store.h"
#include "tests/testing/synthetic.h"

namespace smnet::service {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;
using ::testing::HasSubstr;

// A tour cloud: object k as 300 points in a 0.5 m cube around its centre, coloured (k, 0, 0).
PointCloud ObjectsCloud(const std::map<int, Eigen::Vector3d>& centres, const Yaw3d& tour_from_world, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.25f, 0.25f);
  PointCloud cloud;
  for (const auto& [k, centre] : centres) {
    for (int i = 0; i < 300; ++i) {
      const Eigen::Vector3d p = centre + Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
      cloud.Add((tour_from_world * p).cast<float>(), Rgb(static_cast<uint8_t>(k), 0, 0));
    }
  }
  return cloud;
}

// ObjectsCloud in a 14 x 14 m walled room around the world origin with two partitions, so that the change
// step can align two tours and see which places they saw.
PointCloud RoomCloud(const std::map<int, Eigen::Vector3d>& centres, const Yaw3d& tour_from_world, uint64_t seed) {
  PointCloud cloud = tour_from_world.Apply(testing::MakeWalledCloud(
      {{{-7, -7}, {7, -7}}, {{7, -7}, {7, 7}}, {{7, 7}, {-7, 7}}, {{-7, 7}, {-7, -7}}, {{-7, -5}, {-1, -5}}, {{5, -7}, {5, -2}}},
      {-7, -7}, {7, 7}, [](double, double) { return true; }, 0.1));
  cloud.Append(ObjectsCloud(centres, tour_from_world, seed));
  return cloud;
}

// Makes the first `count` callers of Meet wait (up to 20 s) until all of them have come, so that a test of
// concurrent detection does not depend on how fast the machine uploads; later callers do not wait.
class Rendezvous {
 public:
  explicit Rendezvous(int count) : count_(count) {}
  void Meet() {
    std::unique_lock<std::mutex> lock(mutex_);
    if (met_) return;
    if (++arrived_ >= count_) {
      met_ = true;
      cv_.notify_all();
      return;
    }
    cv_.wait_for(lock, std::chrono::seconds(20), [this] { return met_; });
  }

 private:
  const int count_;
  std::mutex mutex_;
  std::condition_variable cv_;
  int arrived_ = 0;
  bool met_ = false;
};

// Finds one object per red value of the points with no green (the room has some): its centre is the mean of its points, its descriptor encodes the value.
// One detection per coloured blob of the room (its points with green 0), labelled and described by
// its red value.
std::vector<detect::Detection> DetectBlobs(const PointCloud& cloud) {
  std::map<int, std::pair<Eigen::Vector3d, int>> sums;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.colors[i].y() != 0) continue;  // the room
    auto [it, inserted] = sums.try_emplace(cloud.colors[i].x(), Eigen::Vector3d::Zero(), 0);
    auto& [sum, n] = it->second;
    sum += cloud.positions[i].cast<double>();
    ++n;
  }
  std::vector<detect::Detection> detections;
  for (const auto& [k, sum_n] : sums) {
    detect::Detection d;
    d.box.center = sum_n.first / sum_n.second;
    d.box.size = Eigen::Vector3d::Constant(0.5);
    d.label = k % 2;
    d.score = 0.99;
    d.descriptor = {static_cast<float>(k), 1.0f, 0.0f};
    detections.push_back(d);
  }
  return detections;
}

// What the stages' streams did, over every stream.
struct StreamCounts {
  std::atomic<int> adds{0};
  std::atomic<int> runs{0};
  std::atomic<int> finishes{0};
};

// A stream double: holds the chunks it is given and detects their blobs at Finish; RunReady has work
// once after each Add.
class BlobStream : public TourStream {
 public:
  explicit BlobStream(StreamCounts* counts) : counts_(counts) {}
  void Add(uint32_t index, std::shared_ptr<const PointCloud> points) override {
    std::lock_guard<std::mutex> guard(mutex_);
    parts_[index] = std::move(points);
    fresh_ = true;
    ++counts_->adds;
  }
  bool RunReady() override {
    std::lock_guard<std::mutex> guard(mutex_);
    if (!fresh_) return false;
    fresh_ = false;
    ++counts_->runs;
    return true;
  }
  int64_t points() const override {
    std::lock_guard<std::mutex> guard(mutex_);
    int64_t total = 0;
    for (const auto& [index, part] : parts_) total += static_cast<int64_t>(part->size());
    return total;
  }
  std::vector<detect::Detection> Finish(const std::function<void(double)>& progress) override {
    PointCloud cloud;
    {
      std::lock_guard<std::mutex> guard(mutex_);
      for (const auto& [index, part] : parts_) cloud.Append(*part);
    }
    if (progress) progress(0.5);
    ++counts_->finishes;
    return DetectBlobs(cloud);
  }

 private:
  StreamCounts* counts_;
  mutable std::mutex mutex_;
  std::map<uint32_t, std::shared_ptr<const PointCloud>> parts_;
  bool fresh_ = false;
};

class BlobStages : public TourStages {
 public:
  std::vector<detect::Detection> Detect(const PointCloud& cloud, const std::function<void(double)>& progress) override {
    ++calls;
    last_cloud = cloud;
    if (rendezvous != nullptr) rendezvous->Meet();
    for (int step = 0; step < detect_steps; ++step) {
      if (progress) progress(static_cast<double>(step) / detect_steps);
      std::this_thread::sleep_for(milliseconds(step_ms));
    }
    return DetectBlobs(cloud);
  }
  std::unique_ptr<TourStream> StartStream() override {
    return stream_counts != nullptr ? std::make_unique<BlobStream>(stream_counts) : nullptr;
  }
  const std::vector<std::string>& class_names() const override { return names_; }
  match::MatchResult Match(const std::vector<detect::Detection>& a, const std::vector<detect::Detection>& b) const override {
    Eigen::MatrixXd scores(a.size(), b.size());
    std::vector<std::pair<int, int>> pairs;
    for (size_t i = 0; i < a.size(); ++i) {
      for (size_t j = 0; j < b.size(); ++j) {
        const bool same = a[i].descriptor == b[j].descriptor;
        scores(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = same ? 1.0 : 0.0;
        if (same) pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
      }
    }
    return match::MakeMatchResult(scores, pairs);
  }

  std::atomic<int> calls{0};
  PointCloud last_cloud;  // what the latest Detect call got
  int detect_steps = 1;
  int step_ms = 0;
  Rendezvous* rendezvous = nullptr;  // shared by the stages of every worker
  StreamCounts* stream_counts = nullptr;  // streams when set

 private:
  std::vector<std::string> names_{"chair", "table"};
};

class RecordingOutbox : public Outbox {
 public:
  void Status(const proto::TourStatus& status) override {
    std::lock_guard<std::mutex> guard(mutex_);
    statuses_.push_back(status);
  }
  void Report(const proto::ChangeReport& report) override {
    std::lock_guard<std::mutex> guard(mutex_);
    reports_.push_back(report);
  }
  void Forget(const std::string& environment) override {
    std::lock_guard<std::mutex> guard(mutex_);
    forgotten_.push_back(environment);
  }
  std::vector<std::string> Forgotten() const {
    std::lock_guard<std::mutex> guard(mutex_);
    return forgotten_;
  }
  // The latest status of a tour, or a receiving status with reason "none" when there is none yet.
  proto::TourStatus Latest(const std::string& env, const std::string& tour) const {
    std::lock_guard<std::mutex> guard(mutex_);
    for (auto it = statuses_.rbegin(); it != statuses_.rend(); ++it) {
      if (it->environment == env && it->tour == tour) return *it;
    }
    proto::TourStatus none;
    none.reason = "none";
    return none;
  }
  std::vector<proto::ChangeReport> reports() const {
    std::lock_guard<std::mutex> guard(mutex_);
    return reports_;
  }
  std::vector<proto::TourStatus> statuses() const {
    std::lock_guard<std::mutex> guard(mutex_);
    return statuses_;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<proto::TourStatus> statuses_;
  std::vector<proto::ChangeReport> reports_;
  std::vector<std::string> forgotten_;
};

class ServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("smnet_service_test_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    options_.data_dir = dir_.string();
    options_.detector_model = "no-model";
    options_.matcher = "blob-matcher";
    options_.status_period_s = 0.0;
    options_.change_step.alignment.seed = 1;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<Service> Start() {
    return std::make_unique<Service>(options_, [this] {
      auto stages = std::make_unique<BlobStages>();
      stages->detect_steps = detect_steps_;
      stages->step_ms = step_ms_;
      stages->rendezvous = rendezvous_.get();
      stages->stream_counts = stream_counts_.get();
      last_stages_ = stages.get();
      return stages;
    }, &outbox_);
  }

  static proto::EncodedTour Encode(const std::string& env, const std::string& tour, const PointCloud& cloud) {
    proto::ChunkingOptions chunking;
    chunking.max_points_per_chunk = 500;
    return proto::EncodeTour(env, tour, cloud, chunking);
  }

  static void Upload(Service& service, const proto::EncodedTour& tour) {
    for (const proto::TourChunk& chunk : tour.chunks) service.OnChunk(chunk);
    service.OnCommit(tour.commit);
  }

  // Tour A: objects 1-5 (0.5 m cubes on the floor); tour B, in a frame turned 30 degrees and shifted: 1-3 in place, 4 moved 2 m,
  // 5 removed, 6 added.
  static std::map<int, Eigen::Vector3d> CentresA() {
    return {{1, {0, 0, 0.25}}, {2, {4, 0, 0.25}}, {3, {0, 5, 0.25}}, {4, {3, 3, 0.25}}, {5, {-3, 2, 0.25}}};
  }
  static std::map<int, Eigen::Vector3d> CentresB() {
    std::map<int, Eigen::Vector3d> centres = CentresA();
    centres[4] += Eigen::Vector3d(2, 0, 0);
    centres.erase(5);
    centres[6] = {-2, -3, 0.25};
    return centres;
  }
  static Yaw3d BFromWorld() { return Yaw3d(M_PI / 6, Eigen::Vector3d(1, 2, 0)); }

  void UploadBothTours(Service& service) {
    Upload(service, Encode("lab", "a", RoomCloud(CentresA(), Yaw3d(), 1)));
    Upload(service, Encode("lab", "b", RoomCloud(CentresB(), BFromWorld(), 2)));
    ASSERT_TRUE(service.WaitIdle(milliseconds(20000)));
  }

  fs::path dir_;
  ServiceOptions options_;
  RecordingOutbox outbox_;
  BlobStages* last_stages_ = nullptr;
  int detect_steps_ = 1;
  int step_ms_ = 0;
  std::unique_ptr<Rendezvous> rendezvous_;
  std::unique_ptr<StreamCounts> stream_counts_;
};

std::map<uint64_t, proto::ObjectChange> ByUid(const proto::ChangeReport& report) {
  std::map<uint64_t, proto::ObjectChange> changes;
  for (const proto::ObjectChange& c : report.objects) changes[c.uid] = c;
  return changes;
}

// Detection gets the same cloud whether intake kept every chunk decoded, some of them (the rest decoded
// again from disk) or none.
TEST_F(ServiceTest, DetectionGetsTheSameCloudFromHeldAndStoredChunks) {
  const proto::EncodedTour tour = Encode("lab", "a", RoomCloud(CentresA(), Yaw3d(), 1));
  ASSERT_GT(tour.chunks.size(), 3u);
  std::vector<PointCloud> clouds;
  for (const int64_t held : {int64_t{4'000'000}, int64_t{700}, int64_t{0}}) {
    options_.data_dir = (dir_ / std::to_string(held)).string();
    options_.held_decoded_points = held;
    auto service = Start();
    Upload(*service, tour);
    ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
    ASSERT_EQ(outbox_.Latest("lab", "a").state, proto::TourState::kDone) << held;
    clouds.push_back(last_stages_->last_cloud);
  }
  for (size_t i = 1; i < clouds.size(); ++i) {
    ASSERT_EQ(clouds[i].size(), clouds[0].size());
    EXPECT_EQ(clouds[i].positions, clouds[0].positions);
    EXPECT_EQ(clouds[i].colors, clouds[0].colors);
  }
  EXPECT_GT(clouds[0].size(), 1000u);
}

// A tour streamed into the detector while its chunks arrive gives the report of one detected whole at its
// commit; a tour whose chunks are not all held decoded is detected whole.
TEST_F(ServiceTest, ToursDetectedWhileTheyArriveGiveTheReportsOfWholeDetection) {
  auto whole = Start();
  UploadBothTours(*whole);
  const std::vector<proto::ChangeReport> want = outbox_.reports();
  ASSERT_EQ(want.size(), 2u);
  whole.reset();
  for (const int64_t held : {int64_t{4'000'000}, int64_t{700}}) {
    SCOPED_TRACE(held);
    options_.data_dir = (dir_ / ("streamed-" + std::to_string(held))).string();
    options_.held_decoded_points = held;
    stream_counts_ = std::make_unique<StreamCounts>();
    const size_t reports_before = outbox_.reports().size();
    auto service = Start();
    const proto::EncodedTour a = Encode("lab", "a", RoomCloud(CentresA(), Yaw3d(), 1));
    for (const proto::TourChunk& chunk : a.chunks) service->OnChunk(chunk);
    // An idle worker takes the stream's ready work before the commit.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (held > 700 && stream_counts_->runs == 0 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(milliseconds(5));
    }
    service->OnCommit(a.commit);
    Upload(*service, Encode("lab", "b", RoomCloud(CentresB(), BFromWorld(), 2)));
    ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
    const std::vector<proto::ChangeReport> all = outbox_.reports();
    const std::vector<proto::ChangeReport> got(all.begin() + static_cast<std::ptrdiff_t>(reports_before), all.end());
    ASSERT_EQ(got.size(), want.size());
    for (size_t r = 0; r < got.size(); ++r) {
      ASSERT_EQ(got[r].objects.size(), want[r].objects.size());
      for (size_t i = 0; i < got[r].objects.size(); ++i) {
        EXPECT_EQ(got[r].objects[i].uid, want[r].objects[i].uid);
        EXPECT_EQ(got[r].objects[i].state, want[r].objects[i].state);
        EXPECT_EQ(got[r].objects[i].after.center, want[r].objects[i].after.center);
      }
    }
    if (held > 700) {
      EXPECT_GT(stream_counts_->runs, 0);
      EXPECT_EQ(stream_counts_->finishes, 2);
      EXPECT_EQ(last_stages_->calls, 0);
    } else {
      EXPECT_EQ(stream_counts_->finishes, 0);
      EXPECT_EQ(last_stages_->calls, 2);
    }
  }
}

TEST_F(ServiceTest, TwoToursGiveTheChangesIdentitiesAndAnswers) {
  auto service = Start();
  UploadBothTours(*service);
  ASSERT_EQ(outbox_.Latest("lab", "b").state, proto::TourState::kDone) << outbox_.Latest("lab", "b").reason;
  const std::vector<proto::ChangeReport> reports = outbox_.reports();
  ASSERT_EQ(reports.size(), 2u);
  EXPECT_EQ(reports[0].tour_a, "");
  ASSERT_EQ(reports[0].objects.size(), 5u);
  for (const proto::ObjectChange& c : reports[0].objects) EXPECT_EQ(c.state, ObjectState::kAdded);

  // Uids 1-5 follow A's objects in A's order (the blob detector sorts by colour), 6 is new.
  const proto::ChangeReport& report = reports[1];
  EXPECT_EQ(report.tour_a, "a");
  EXPECT_EQ(report.tour_b, "b");
  ASSERT_TRUE(report.aligned);
  EXPECT_NEAR(report.b_from_a_yaw, M_PI / 6, 0.02);
  EXPECT_NEAR((report.b_from_a_translation - Eigen::Vector3d(1, 2, 0)).norm(), 0.0, 0.05);
  const auto changes = ByUid(report);
  ASSERT_EQ(changes.size(), 6u);
  for (uint64_t uid : {1, 2, 3}) EXPECT_EQ(changes.at(uid).state, ObjectState::kUnchanged) << uid;
  EXPECT_EQ(changes.at(4).state, ObjectState::kMoved);
  EXPECT_NEAR(changes.at(4).displacement.norm(), 2.0, 0.05);
  EXPECT_EQ(changes.at(5).state, ObjectState::kRemoved);
  EXPECT_FALSE(changes.at(5).has_after);
  EXPECT_EQ(changes.at(6).state, ObjectState::kAdded);
  EXPECT_FALSE(changes.at(6).has_before);

  // "Where did object 4 go": to its place in tour B, and it was at its place in tour A.
  proto::ObjectQuery query;
  query.client = "t";
  query.correlation_id = 7;
  query.environment = "lab";
  query.kind = proto::QueryKind::kUid;
  query.uid = 4;
  proto::ObjectQueryReply reply = service->OnQuery(query);
  ASSERT_TRUE(reply.ok) << reply.error;
  EXPECT_EQ(reply.correlation_id, 7u);
  ASSERT_EQ(reply.objects.size(), 1u);
  const proto::ObjectLocation& where = reply.objects[0];
  EXPECT_EQ(where.state, ObjectState::kMoved);
  EXPECT_TRUE(where.present);
  EXPECT_EQ(where.changed_tour, "b");
  EXPECT_NEAR((where.now.center - BFromWorld() * CentresB()[4]).norm(), 0.0, 0.05);
  ASSERT_TRUE(where.has_was);
  EXPECT_NEAR((where.was.center - BFromWorld() * CentresA()[4]).norm(), 0.0, 0.1);

  query.kind = proto::QueryKind::kLabel;
  query.label = "table";
  reply = service->OnQuery(query);
  ASSERT_TRUE(reply.ok);
  std::vector<uint64_t> uids;
  for (const auto& o : reply.objects) uids.push_back(o.uid);
  EXPECT_THAT(uids, ::testing::ElementsAre(1, 3, 5));
  EXPECT_FALSE(reply.objects[2].present);

  query.kind = proto::QueryKind::kChangesSince;
  query.since_tour = "a";
  reply = service->OnQuery(query);
  ASSERT_TRUE(reply.ok);
  uids.clear();
  for (const auto& o : reply.objects) uids.push_back(o.uid);
  EXPECT_THAT(uids, ::testing::ElementsAre(4, 5, 6));
}

// The clean a -> b report: 1-3 in place, 4 moved 2 m, 5 removed, 6 added, every object under A's uids.
void ExpectCleanChangesFromA(const proto::ChangeReport& report) {
  EXPECT_EQ(report.tour_a, "a");
  EXPECT_EQ(report.tour_b, "b");
  EXPECT_TRUE(report.aligned);
  const auto changes = ByUid(report);
  ASSERT_EQ(changes.size(), 6u);
  for (uint64_t uid : {1, 2, 3}) EXPECT_EQ(changes.at(uid).state, ObjectState::kUnchanged) << uid;
  EXPECT_EQ(changes.at(4).state, ObjectState::kMoved);
  EXPECT_EQ(changes.at(5).state, ObjectState::kRemoved);
  EXPECT_EQ(changes.at(6).state, ObjectState::kAdded);
}

TEST_F(ServiceTest, ATourThatSawNothingKeepsEveryIdentityAndPlace) {
  {
    auto service = Start();
    Upload(*service, Encode("lab", "a", RoomCloud(CentresA(), Yaw3d(), 1)));
    Upload(*service, Encode("lab", "empty", PointCloud()));
    ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
    ASSERT_EQ(outbox_.Latest("lab", "empty").state, proto::TourState::kDone) << outbox_.Latest("lab", "empty").reason;
    const proto::ChangeReport nothing = outbox_.reports().back();
    EXPECT_EQ(nothing.tour_a, "a");
    EXPECT_FALSE(nothing.aligned);
    const auto unseen = ByUid(nothing);
    ASSERT_EQ(unseen.size(), 5u);
    for (const auto& [uid, change] : unseen) EXPECT_EQ(change.state, ObjectState::kUnobserved) << uid;

    // The toilets are not gone: object 1 is still where tour a saw it.
    proto::ObjectQuery query;
    query.environment = "lab";
    query.kind = proto::QueryKind::kUid;
    query.uid = 1;
    const proto::ObjectQueryReply reply = service->OnQuery(query);
    ASSERT_TRUE(reply.ok) << reply.error;
    EXPECT_TRUE(reply.objects[0].present);
    EXPECT_EQ(reply.objects[0].state, ObjectState::kUnobserved);
    EXPECT_NEAR((reply.objects[0].now.center - CentresA()[1]).norm(), 0.0, 0.05);
  }
  // After a restart too, b is compared with a, the last tour that saw the place.
  auto service = Start();
  Upload(*service, Encode("lab", "b", RoomCloud(CentresB(), BFromWorld(), 2)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  ASSERT_EQ(outbox_.Latest("lab", "b").state, proto::TourState::kDone) << outbox_.Latest("lab", "b").reason;
  ExpectCleanChangesFromA(outbox_.reports().back());
}

TEST_F(ServiceTest, AnEmptyFirstTourGivesWayToTheFirstTourThatSawSomething) {
  auto service = Start();
  Upload(*service, Encode("lab", "empty", PointCloud()));
  Upload(*service, Encode("lab", "a", RoomCloud(CentresA(), Yaw3d(), 1)));
  Upload(*service, Encode("lab", "b", RoomCloud(CentresB(), BFromWorld(), 2)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  ASSERT_EQ(outbox_.reports().size(), 3u);
  EXPECT_EQ(outbox_.reports()[1].tour_a, "empty");
  EXPECT_EQ(ByUid(outbox_.reports()[1]).size(), 5u);
  ExpectCleanChangesFromA(outbox_.reports()[2]);
}

TEST_F(ServiceTest, BadQueriesGetErrorReplies) {
  auto service = Start();
  UploadBothTours(*service);
  proto::ObjectQuery query;
  query.environment = "nowhere";
  EXPECT_THAT(service->OnQuery(query).error, HasSubstr("unknown environment 'nowhere'"));
  query.environment = "lab";
  query.kind = proto::QueryKind::kUid;
  query.uid = 99;
  EXPECT_THAT(service->OnQuery(query).error, HasSubstr("no object with uid 99"));
  query.kind = proto::QueryKind::kLabel;
  query.label = "piano";
  EXPECT_THAT(service->OnQuery(query).error, HasSubstr("unknown label 'piano'"));
  query.kind = proto::QueryKind::kChangesSince;
  query.since_tour = "zz";
  EXPECT_THAT(service->OnQuery(query).error, HasSubstr("no processed tour 'zz'"));
  EXPECT_FALSE(service->OnQuery(query).ok);
}

TEST_F(ServiceTest, RestartReloadsMapsIdentitiesAndReports) {
  {
    auto service = Start();
    UploadBothTours(*service);
  }
  const size_t reports_before = outbox_.reports().size();
  auto service = Start();
  // The latest report is sent again on start, for readers that join late.
  const std::vector<proto::ChangeReport> reports = outbox_.reports();
  ASSERT_EQ(reports.size(), reports_before + 1);
  EXPECT_EQ(reports.back().tour_b, "b");
  EXPECT_EQ(ByUid(reports.back()).size(), 6u);
  EXPECT_EQ(last_stages_->calls, 0);

  // A third tour: object 6 stays, object 7 is new and gets the next uid.
  std::map<int, Eigen::Vector3d> centres = CentresB();
  centres[7] = {5, 5, 0.25};
  Upload(*service, Encode("lab", "c", RoomCloud(centres, BFromWorld(), 3)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  const auto changes = ByUid(outbox_.reports().back());
  EXPECT_EQ(changes.at(6).state, ObjectState::kUnchanged);
  EXPECT_EQ(changes.at(7).state, ObjectState::kAdded);
  EXPECT_EQ(outbox_.reports().back().tour_a, "b");
}

TEST_F(ServiceTest, OutOfOrderAndDuplicateChunksAreIdempotent) {
  auto service = Start();
  const proto::EncodedTour tour = Encode("lab", "a", ObjectsCloud(CentresA(), Yaw3d(), 1));
  ASSERT_GE(tour.chunks.size(), 3u);
  service->OnCommit(tour.commit);  // before any chunk: it waits for them
  proto::TourStatus status = outbox_.Latest("lab", "a");
  EXPECT_EQ(status.state, proto::TourState::kReceiving);
  EXPECT_EQ(status.missing_chunks.size(), tour.chunks.size());
  for (auto it = tour.chunks.rbegin(); it != tour.chunks.rend(); ++it) {
    service->OnChunk(*it);
    service->OnChunk(*it);
  }
  service->OnCommit(tour.commit);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  for (const proto::TourChunk& chunk : tour.chunks) service->OnChunk(chunk);
  service->OnCommit(tour.commit);
  EXPECT_EQ(outbox_.Latest("lab", "a").state, proto::TourState::kDone);
  EXPECT_EQ(outbox_.reports().size(), 1u);
  EXPECT_EQ(last_stages_->calls, 1);
}

// Sets every chunk's and the commit's upload id to `upload`, as a streaming client's own id.
proto::EncodedTour AsUpload(proto::EncodedTour tour, uint64_t upload) {
  for (proto::TourChunk& chunk : tour.chunks) chunk.upload = upload;
  tour.commit.upload = upload;
  return tour;
}

TEST_F(ServiceTest, ATourNameHoldsOneContentAndOtherContentIsRefused) {
  auto service = Start();
  const proto::EncodedTour first = Encode("lab", "a", ObjectsCloud(CentresA(), Yaw3d(), 1));
  const proto::EncodedTour other = Encode("lab", "a", ObjectsCloud(CentresB(), Yaw3d(), 2));
  ASSERT_NE(first.commit.upload, other.commit.upload);
  Upload(*service, first);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  ASSERT_EQ(outbox_.Latest("lab", "a").state, proto::TourState::kDone);

  // Other content under the done tour's name: chunk 0 is refused at once, then the commit, each naming the
  // refused upload; the tour keeps its content, its state and its one report.
  service->OnChunk(other.chunks[0]);
  proto::TourStatus status = outbox_.Latest("lab", "a");
  EXPECT_THAT(status.reason, HasSubstr("refused upload"));
  EXPECT_THAT(status.reason, HasSubstr("chunk 0 differs"));
  for (size_t i = 1; i < other.chunks.size(); ++i) service->OnChunk(other.chunks[i]);
  service->OnCommit(other.commit);
  status = outbox_.Latest("lab", "a");
  EXPECT_EQ(status.state, proto::TourState::kDone);
  EXPECT_THAT(status.reason, HasSubstr("lab/a already exists with other content"));
  EXPECT_THAT(status.reason, HasSubstr("use a new tour name"));
  EXPECT_EQ(status.upload, first.commit.upload);
  EXPECT_EQ(status.committed_checksum, first.commit.checksum);
  EXPECT_EQ(status.committed_points, first.commit.point_count);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.reports().size(), 1u);
  EXPECT_EQ(last_stages_->calls, 1);

  // The same content from another upload is idempotent: the tour's status, no refusal.
  Upload(*service, AsUpload(first, 77));
  status = outbox_.Latest("lab", "a");
  EXPECT_EQ(status.state, proto::TourState::kDone);
  EXPECT_EQ(status.reason, "");
  EXPECT_EQ(last_stages_->calls, 1);
}

proto::EncodedTour AsReplacing(proto::EncodedTour tour) {
  for (proto::TourChunk& chunk : tour.chunks) chunk.replace = true;
  tour.commit.replace = true;
  return tour;
}

TEST_F(ServiceTest, AReplacingUploadSupersedesTheLatestTourAndOnlyIt) {
  auto service = Start();
  // Tour a, then a wrong b (a's objects and a stray object 7 in b's frame), then b replaced by its right content.
  std::map<int, Eigen::Vector3d> wrong_centres = CentresA();
  wrong_centres[7] = {2, -2, 0.25};
  Upload(*service, Encode("lab", "a", RoomCloud(CentresA(), Yaw3d(), 1)));
  Upload(*service, Encode("lab", "b", RoomCloud(wrong_centres, BFromWorld(), 3)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  ASSERT_EQ(outbox_.reports().size(), 2u);
  ASSERT_EQ(ByUid(outbox_.reports()[1]).count(6), 1u);  // the stray object's uid
  const proto::EncodedTour right = Encode("lab", "b", RoomCloud(CentresB(), BFromWorld(), 2));

  // Without asking, other content is refused; asking replaces b, and a is what it is compared with.
  Upload(*service, right);
  EXPECT_THAT(outbox_.Latest("lab", "b").reason, HasSubstr("already exists with other content"));
  Upload(*service, AsReplacing(right));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  const proto::TourStatus status = outbox_.Latest("lab", "b");
  ASSERT_EQ(status.state, proto::TourState::kDone) << status.reason;
  EXPECT_EQ(status.committed_checksum, right.commit.checksum);
  ASSERT_EQ(outbox_.reports().size(), 3u);
  const proto::ChangeReport replaced = outbox_.reports()[2];
  EXPECT_EQ(replaced.tour_a, "a");
  const auto changes = ByUid(replaced);
  ASSERT_EQ(changes.size(), 6u);
  for (uint64_t uid : {1, 2, 3}) EXPECT_EQ(changes.at(uid).state, ObjectState::kUnchanged) << uid;
  EXPECT_EQ(changes.at(4).state, ObjectState::kMoved);
  EXPECT_EQ(changes.at(5).state, ObjectState::kRemoved);
  // Object 6 of the clean run: uid 6 went to the superseded tour's stray object, so it is 7.
  EXPECT_EQ(changes.count(6), 0u);
  ASSERT_EQ(changes.count(7), 1u);
  EXPECT_EQ(changes.at(7).state, ObjectState::kAdded);
  EXPECT_TRUE(fs::exists(dir_ / "envs/lab/superseded/2-b/report.json"));

  // The same replacing upload again is a repeat; a, no longer the latest tour, cannot be replaced.
  Upload(*service, AsReplacing(right));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.reports().size(), 3u);
  Upload(*service, AsReplacing(Encode("lab", "a", RoomCloud(CentresB(), Yaw3d(), 4))));
  EXPECT_THAT(outbox_.Latest("lab", "a").reason, HasSubstr("lab/b came after a; only the latest tour can be replaced"));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.reports().size(), 3u);

  // After a restart the environment is a then the new b, and the next new object gets uid 8.
  service.reset();
  service = Start();
  const std::vector<proto::ChangeReport> latest = service->LatestReports();
  ASSERT_EQ(latest.size(), 1u);
  EXPECT_EQ(ByUid(latest[0]).size(), 6u);
  EXPECT_EQ(latest[0].tour_b, "b");
  std::map<int, Eigen::Vector3d> c_centres = CentresB();
  c_centres[8] = {-4, 4, 0.25};
  Upload(*service, Encode("lab", "c", RoomCloud(c_centres, BFromWorld(), 5)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  ASSERT_EQ(outbox_.Latest("lab", "c").state, proto::TourState::kDone) << outbox_.Latest("lab", "c").reason;
  const auto next = ByUid(outbox_.reports().back());
  EXPECT_EQ(next.at(7).state, ObjectState::kUnchanged);
  ASSERT_EQ(next.count(8), 1u);
  EXPECT_EQ(next.at(8).state, ObjectState::kAdded);
}

TEST_F(ServiceTest, TwoUploadsOfOneNameAtOnceKeepTheFirstWhole) {
  auto service = Start();
  const proto::EncodedTour first = AsUpload(Encode("lab", "a", ObjectsCloud(CentresA(), Yaw3d(), 1)), 1);
  const proto::EncodedTour second = AsUpload(Encode("lab", "a", ObjectsCloud(CentresB(), Yaw3d(), 2)), 2);
  ASSERT_GE(second.chunks.size(), first.chunks.size());
  // Interleaved chunks: the second upload's are refused while the first is receiving.
  for (size_t i = 0; i < second.chunks.size(); ++i) {
    if (i < first.chunks.size()) service->OnChunk(first.chunks[i]);
    service->OnChunk(second.chunks[i]);
    EXPECT_THAT(outbox_.Latest("lab", "a").reason, HasSubstr("refused upload 0000000000000002"));
    EXPECT_THAT(outbox_.Latest("lab", "a").reason, HasSubstr("is being uploaded by another client (upload 0000000000000001"));
  }
  service->OnCommit(second.commit);
  EXPECT_THAT(outbox_.Latest("lab", "a").reason, HasSubstr("refused upload 0000000000000002"));
  service->OnCommit(first.commit);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  const proto::TourStatus status = outbox_.Latest("lab", "a");
  ASSERT_EQ(status.state, proto::TourState::kDone) << status.reason;
  EXPECT_EQ(status.committed_checksum, first.commit.checksum);
  EXPECT_EQ(ByUid(outbox_.reports().back()).size(), CentresA().size());
}

TEST_F(ServiceTest, ASilentUploadGivesItsNameUpAfterTheIdleLimitAndAcrossARestart) {
  options_.limits.upload_idle_s = 0.3;
  const proto::EncodedTour abandoned = AsUpload(Encode("lab", "a", ObjectsCloud(CentresB(), Yaw3d(), 2)), 1);
  const proto::EncodedTour fresh = AsUpload(Encode("lab", "a", ObjectsCloud(CentresA(), Yaw3d(), 1)), 2);
  {
    auto service = Start();
    service->OnChunk(abandoned.chunks[0]);
    service->OnChunk(fresh.chunks[0]);
    EXPECT_THAT(outbox_.Latest("lab", "a").reason, HasSubstr("refused upload 0000000000000002"));
  }
  // The owner survives a restart, and is given its idle time again from the start.
  auto service = Start();
  service->OnChunk(fresh.chunks[0]);
  EXPECT_THAT(outbox_.Latest("lab", "a").reason, HasSubstr("refused upload 0000000000000002"));
  std::this_thread::sleep_for(milliseconds(400));
  Upload(*service, fresh);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  const proto::TourStatus status = outbox_.Latest("lab", "a");
  ASSERT_EQ(status.state, proto::TourState::kDone) << status.reason;
  EXPECT_EQ(status.upload, 2u);
  EXPECT_EQ(ByUid(outbox_.reports().back()).size(), CentresA().size());
}

TEST_F(ServiceTest, MissingChunksAreListedThenTheCommitTimesOut) {
  options_.limits.commit_timeout_s = 0.2;
  auto service = Start();
  const proto::EncodedTour tour = Encode("lab", "a", ObjectsCloud(CentresA(), Yaw3d(), 1));
  for (size_t i = 0; i < tour.chunks.size(); ++i) {
    if (i != 1) service->OnChunk(tour.chunks[i]);
  }
  service->OnCommit(tour.commit);
  proto::TourStatus status = outbox_.Latest("lab", "a");
  EXPECT_EQ(status.state, proto::TourState::kReceiving);
  EXPECT_THAT(status.missing_chunks, ::testing::ElementsAre(1u));
  std::this_thread::sleep_for(milliseconds(300));
  service->Tick();
  status = outbox_.Latest("lab", "a");
  EXPECT_EQ(status.state, proto::TourState::kFailed);
  EXPECT_THAT(status.reason, HasSubstr("chunks 1 still missing"));
  // Uploaded again in full, the tour starts clean and succeeds.
  Upload(*service, tour);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.Latest("lab", "a").state, proto::TourState::kDone);
}

TEST_F(ServiceTest, CorruptChunkIsDroppedAndCanBeSentAgain) {
  auto service = Start();
  const proto::EncodedTour tour = Encode("lab", "a", ObjectsCloud(CentresA(), Yaw3d(), 1));
  proto::TourChunk corrupt = tour.chunks[0];
  corrupt.payload[corrupt.payload.size() / 2] ^= 0x5a;
  service->OnChunk(corrupt);
  EXPECT_THAT(outbox_.Latest("lab", "a").reason, HasSubstr("chunk 0 dropped: CRC mismatch"));
  EXPECT_EQ(outbox_.Latest("lab", "a").chunks_received, 0u);
  EXPECT_THAT(outbox_.Latest("lab", "a").missing_chunks, ::testing::ElementsAre(0u));
  EXPECT_FALSE(fs::exists(dir_ / "envs/lab/tours/a/chunks/00000000.chunk"));
  Upload(*service, tour);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.Latest("lab", "a").state, proto::TourState::kDone);
}

TEST_F(ServiceTest, BadUploadsFailWithTheReasonAndLeaveOtherEnvironmentsAlone) {
  options_.limits.max_chunk_bytes = 64 << 10;
  options_.limits.max_tour_points = 1000;
  auto service = Start();
  const PointCloud cloud = ObjectsCloud(CentresA(), Yaw3d(), 1);
  const proto::EncodedTour good = Encode("other", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 9));

  // Undecodable: right CRC, but not a frame.
  proto::TourChunk garbage = Encode("e1", "t", cloud).chunks[0];
  garbage.payload.assign(1000, 0x42);
  garbage.crc32 = Crc32(garbage.payload.data(), garbage.payload.size());
  garbage.upload = 41;
  service->OnChunk(garbage);
  EXPECT_EQ(outbox_.Latest("e1", "t").state, proto::TourState::kFailed);
  EXPECT_THAT(outbox_.Latest("e1", "t").reason, HasSubstr("e1/t chunk 0"));
  EXPECT_EQ(outbox_.Latest("e1", "t").upload, 41u);  // so that the failure reaches that upload's client
  // The rest of that upload is ignored: the status keeps the reason.
  service->OnChunk(Encode("e1", "t", cloud).chunks[1]);
  EXPECT_EQ(outbox_.Latest("e1", "t").state, proto::TourState::kFailed);
  EXPECT_THAT(outbox_.Latest("e1", "t").reason, HasSubstr("e1/t chunk 0"));

  // Over the chunk size limit.
  proto::TourChunk big = garbage;
  big.environment = "e2";
  big.payload.assign(100 << 10, 0);
  big.crc32 = Crc32(big.payload.data(), big.payload.size());
  service->OnChunk(big);
  EXPECT_THAT(outbox_.Latest("e2", "t").reason, HasSubstr("limits.max_chunk_bytes"));

  // Over the tour point limit: the third chunk of 500 points passes 1000.
  const proto::EncodedTour many = Encode("e3", "t", cloud);
  for (const proto::TourChunk& chunk : many.chunks) service->OnChunk(chunk);
  EXPECT_EQ(outbox_.Latest("e3", "t").state, proto::TourState::kFailed);
  EXPECT_THAT(outbox_.Latest("e3", "t").reason, HasSubstr("limits.max_tour_points"));

  // A commit that disagrees with its chunks: point count, then checksum.
  const proto::EncodedTour small = Encode("e4", "t", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 4));
  for (const proto::TourChunk& chunk : small.chunks) service->OnChunk(chunk);
  proto::TourCommit commit = small.commit;
  commit.point_count += 1;
  service->OnCommit(commit);
  EXPECT_THAT(outbox_.Latest("e4", "t").reason, HasSubstr("points but the chunks hold"));
  const proto::EncodedTour small5 = Encode("e5", "t", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 5));
  for (const proto::TourChunk& chunk : small5.chunks) service->OnChunk(chunk);
  commit = small5.commit;
  commit.checksum ^= 1;
  service->OnCommit(commit);
  EXPECT_THAT(outbox_.Latest("e5", "t").reason, HasSubstr("checksum mismatch"));

  // Names that are not ids are dropped; nothing is stored for them.
  proto::TourChunk bad_name = good.chunks[0];
  bad_name.environment = "../etc";
  service->OnChunk(bad_name);
  EXPECT_FALSE(fs::exists(dir_ / "etc"));

  // Meanwhile another environment goes through untouched.
  Upload(*service, good);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.Latest("other", "a").state, proto::TourState::kDone);
  for (const char* env : {"e1", "e2", "e3", "e4", "e5"}) {
    EXPECT_EQ(outbox_.Latest(env, "t").state, proto::TourState::kFailed) << env;
    EXPECT_TRUE(fs::exists(dir_ / "envs" / env / "tours/t/failed.json")) << env;
    EXPECT_FALSE(fs::exists(dir_ / "envs" / env / "tours/t/chunks")) << env;
  }
}

TEST_F(ServiceTest, UploadsPastTheEnvironmentAndTourLimitsAreRefused) {
  options_.limits.max_environments = 2;
  options_.limits.max_tours_per_environment = 2;
  auto service = Start();
  auto tour = [](const std::string& env, const std::string& name) {
    return Encode(env, name, ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 3));
  };
  Upload(*service, tour("e1", "t1"));
  Upload(*service, tour("e2", "t1"));
  Upload(*service, tour("e3", "t1"));
  EXPECT_EQ(outbox_.Latest("e3", "t1").state, proto::TourState::kFailed);
  EXPECT_THAT(outbox_.Latest("e3", "t1").reason, HasSubstr("limits.max_environments"));
  EXPECT_EQ(outbox_.Latest("e3", "t1").upload, tour("e3", "t1").commit.upload);
  Upload(*service, tour("e1", "t2"));
  Upload(*service, tour("e1", "t3"));
  EXPECT_THAT(outbox_.Latest("e1", "t3").reason, HasSubstr("limits.max_tours_per_environment"));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  for (const auto& [env, name] : {std::pair{"e1", "t1"}, {"e2", "t1"}, {"e1", "t2"}}) {
    EXPECT_EQ(outbox_.Latest(env, name).state, proto::TourState::kDone) << env << "/" << name;
  }
  EXPECT_FALSE(fs::exists(dir_ / "envs" / "e3"));
  EXPECT_FALSE(fs::exists(dir_ / "envs" / "e1" / "tours" / "t3"));
}

TEST_F(ServiceTest, AnAbandonedUploadIsForgottenWithItsFilesAndFreesItsEnvironment) {
  options_.limits.max_environments = 2;
  options_.limits.abandoned_upload_s = 3.0;
  auto service = Start();
  Upload(*service, Encode("kept", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 1)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  // Chunks that are never committed, and a tour that failed on its first chunk, in a second environment.
  const proto::EncodedTour abandoned = Encode("idle", "t", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 2));
  service->OnChunk(abandoned.chunks[0]);
  proto::TourChunk garbage = abandoned.chunks[0];
  garbage.tour = "bad";
  garbage.payload.assign(24, 7);
  garbage.crc32 = Crc32(garbage.payload.data(), garbage.payload.size());
  service->OnChunk(garbage);
  EXPECT_EQ(outbox_.Latest("idle", "bad").state, proto::TourState::kFailed);
  ASSERT_TRUE(fs::exists(dir_ / "envs" / "idle" / "tours" / "t" / "chunks"));
  // The server is full: a third environment is refused.
  Upload(*service, Encode("new", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 3)));
  EXPECT_THAT(outbox_.Latest("new", "a").reason, HasSubstr("limits.max_environments"));

  // Still heard from within the period: kept.
  service->Tick();
  EXPECT_TRUE(fs::exists(dir_ / "envs" / "idle"));
  std::this_thread::sleep_for(milliseconds(3500));
  service->Tick();
  EXPECT_FALSE(fs::exists(dir_ / "envs" / "idle"));
  EXPECT_THAT(service->Health().environments, ::testing::ElementsAre("kept"));
  EXPECT_THAT(outbox_.Forgotten(), ::testing::ElementsAre("idle"));
  // The done tour of the other environment is untouched, however long it has been silent.
  EXPECT_TRUE(fs::exists(dir_ / "envs" / "kept" / "tours" / "a" / "report.json"));
  // Its place is free: the third environment is taken now, and after a restart the abandoned one stays gone.
  Upload(*service, Encode("new", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 3)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.Latest("new", "a").state, proto::TourState::kDone);
  service.reset();
  service = Start();
  EXPECT_THAT(service->Health().environments, ::testing::ElementsAre("kept", "new"));
}

TEST_F(ServiceTest, AnAcceptedTourWhoseCommitFileIsDamagedIsNeverForgotten) {
  options_.limits.abandoned_upload_s = 0.05;
  auto service = Start();
  Upload(*service, Encode("e1", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 1)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  service.reset();
  const fs::path tour = dir_ / "envs" / "e1" / "tours" / "a";
  { std::ofstream(tour / "commit.json") << "{ not json"; }
  service = Start();
  std::this_thread::sleep_for(milliseconds(200));
  service->Tick();
  EXPECT_TRUE(fs::exists(tour / "chunks"));
  EXPECT_TRUE(fs::exists(tour / "report.json"));
}

TEST_F(ServiceTest, AChunkPastADiskBudgetFailsItsTourNamingTheLimitAndOtherEnvironmentsGoOn) {
  const proto::EncodedTour first = Encode("e1", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 1));
  int64_t first_bytes = 0;
  for (const proto::TourChunk& chunk : first.chunks) first_bytes += static_cast<int64_t>(chunk.payload.size());
  // e1 may keep its first tour and its files, not a second tour of the same size.
  options_.limits.max_environment_bytes = first_bytes + first_bytes / 2;
  auto service = Start();
  Upload(*service, first);
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  ASSERT_EQ(outbox_.Latest("e1", "a").state, proto::TourState::kDone);
  const proto::EncodedTour second = Encode("e1", "b", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 2));
  Upload(*service, second);
  EXPECT_EQ(outbox_.Latest("e1", "b").state, proto::TourState::kFailed);
  EXPECT_THAT(outbox_.Latest("e1", "b").reason, HasSubstr("limits.max_environment_bytes"));
  EXPECT_EQ(outbox_.Latest("e1", "b").upload, second.commit.upload);  // so that its client hears of it
  EXPECT_FALSE(fs::exists(dir_ / "envs" / "e1" / "tours" / "b" / "chunks"));
  // Another environment has its own budget.
  Upload(*service, Encode("e2", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 3)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.Latest("e2", "a").state, proto::TourState::kDone);
  // After a restart the files on disk still count.
  service.reset();
  service = Start();
  Upload(*service, Encode("e1", "c", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 4)));
  EXPECT_THAT(outbox_.Latest("e1", "c").reason, HasSubstr("limits.max_environment_bytes"));

  // The budget of all environments, and the disk's free space.
  service.reset();
  options_.limits.max_environment_bytes = 0;
  options_.limits.max_stored_bytes = 2 * first_bytes;
  service = Start();
  Upload(*service, Encode("e3", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 5)));
  EXPECT_THAT(outbox_.Latest("e3", "a").reason, HasSubstr("limits.max_stored_bytes"));
  service.reset();
  options_.limits.max_stored_bytes = 0;
  options_.limits.min_free_bytes = std::numeric_limits<int64_t>::max() / 2;
  service = Start();
  Upload(*service, Encode("e3", "a", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 5)));
  EXPECT_THAT(outbox_.Latest("e3", "a").reason, HasSubstr("limits.min_free_bytes"));
  EXPECT_FALSE(fs::exists(dir_ / "envs" / "e3" / "tours" / "a" / "chunks"));
}

TEST_F(ServiceTest, FullQueueSaysBusy) {
  options_.queue_capacity = 1;
  detect_steps_ = 50;
  step_ms_ = 10;
  auto service = Start();
  Upload(*service, Encode("e1", "t", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 1)));
  const proto::EncodedTour second = Encode("e2", "t", ObjectsCloud({{1, {0, 0, 0}}}, Yaw3d(), 2));
  Upload(*service, second);
  EXPECT_EQ(outbox_.Latest("e2", "t").state, proto::TourState::kBusy);
  EXPECT_THAT(outbox_.Latest("e2", "t").reason, HasSubstr("queue_capacity 1"));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  service->OnCommit(second.commit);  // the chunks were kept: committing again is enough
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.Latest("e2", "t").state, proto::TourState::kDone);
}

TEST_F(ServiceTest, EnvironmentsAreProcessedConcurrentlyAndToursInOrder) {
  options_.tour_workers = 2;
  detect_steps_ = 10;
  step_ms_ = 20;
  rendezvous_ = std::make_unique<Rendezvous>(2);
  auto service = Start();
  for (const char* env : {"e1", "e2"}) {
    Upload(*service, Encode(env, "a", RoomCloud(CentresA(), Yaw3d(), 1)));
    Upload(*service, Encode(env, "b", RoomCloud(CentresB(), BFromWorld(), 2)));
  }
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  // Both environments were detecting at once at some point, and each matched b against a.
  bool overlap = false;
  std::map<std::string, bool> detecting;
  for (const proto::TourStatus& s : outbox_.statuses()) {
    detecting[s.environment] = s.state == proto::TourState::kDetecting;
    overlap = overlap || (detecting["e1"] && detecting["e2"]);
  }
  EXPECT_TRUE(overlap);
  for (const proto::ChangeReport& report : outbox_.reports()) {
    if (report.tour_b == "b") {
      EXPECT_EQ(report.tour_a, "a");
    }
  }
}

TEST_F(ServiceTest, EnvironmentsTakeTurnsSoThatOneCannotStarveAnother) {
  detect_steps_ = 5;
  step_ms_ = 20;
  auto service = Start();
  for (const char* tour : {"t1", "t2", "t3"}) Upload(*service, Encode("busy", tour, ObjectsCloud(CentresA(), Yaw3d(), 1)));
  Upload(*service, Encode("calm", "t1", ObjectsCloud(CentresA(), Yaw3d(), 1)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  std::vector<std::string> done;
  for (const proto::TourStatus& s : outbox_.statuses()) {
    if (s.state == proto::TourState::kDone) done.push_back(s.environment + "/" + s.tour);
  }
  EXPECT_THAT(done, ::testing::ElementsAre("busy/t1", "calm/t1", "busy/t2", "busy/t3"));
}

TEST_F(ServiceTest, ADetectionPastItsTimeLimitFailsTheTourAndFreesTheWorker) {
  options_.limits.max_detection_s = 0.1;
  detect_steps_ = 2000;
  step_ms_ = 10;
  auto service = Start();
  Upload(*service, Encode("slow", "t", ObjectsCloud(CentresA(), Yaw3d(), 1)));
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  // The whole detection would take 20 s; a quarter of that leaves room for a loaded or sanitized build.
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(5000));
  const proto::TourStatus status = outbox_.Latest("slow", "t");
  EXPECT_EQ(status.state, proto::TourState::kFailed);
  EXPECT_THAT(status.reason, HasSubstr("limits.max_detection_s (0.1 s)"));
  last_stages_->detect_steps = 1;
  Upload(*service, Encode("fast", "t", ObjectsCloud(CentresA(), Yaw3d(), 1)));
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  EXPECT_EQ(outbox_.Latest("fast", "t").state, proto::TourState::kDone);
}

TEST_F(ServiceTest, StopAbandonsDetectionAndTheNextStartFinishesIt) {
  detect_steps_ = 1000;
  step_ms_ = 10;
  {
    auto service = Start();
    Upload(*service, Encode("lab", "a", RoomCloud(CentresA(), Yaw3d(), 1)));
    while (outbox_.Latest("lab", "a").state != proto::TourState::kDetecting) std::this_thread::sleep_for(milliseconds(5));
    const auto start = std::chrono::steady_clock::now();
    service->Stop();
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
  }
  EXPECT_TRUE(fs::exists(dir_ / "envs/lab/tours/a/commit.json"));
  EXPECT_FALSE(fs::exists(dir_ / "envs/lab/tours/a/report.json"));
  detect_steps_ = 1;
  auto service = Start();
  ASSERT_TRUE(service->WaitIdle(milliseconds(20000)));
  // Its progress started again from 0, and its statuses said why until it was done.
  bool restart_said = false;
  for (const proto::TourStatus& status : outbox_.statuses()) {
    restart_said |= status.state == proto::TourState::kDetecting &&
                    status.reason.find("detection starts over") != std::string::npos;
  }
  EXPECT_TRUE(restart_said);
  EXPECT_EQ(outbox_.Latest("lab", "a").state, proto::TourState::kDone);
  EXPECT_EQ(outbox_.Latest("lab", "a").reason, "");
  EXPECT_EQ(outbox_.reports().back().objects.size(), 5u);
}

TEST(ServiceOptionsTest, CheckNamesTheBadField) {
  ServiceOptions options;
  options.tour_workers = 0;
  EXPECT_THROW(
      {
        try {
          options.Check();
        } catch (const OptionsError& e) {
          EXPECT_THAT(e.what(), HasSubstr("tour_workers"));
          throw;
        }
      },
      OptionsError);
  options = ServiceOptions();
  options.limits.commit_timeout_s = -1;
  EXPECT_THROW(options.Check(), OptionsError);
}

}  // namespace
}  // namespace smnet::service
