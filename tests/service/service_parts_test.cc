// The service's parts on their own, without its threads: the intake state machine on a real data
// directory, recovery from what the intake stored, and the scheduler's order of work.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/file_io.h"
#include "proto/tour_chunks.h"
#include "server/service/environment_state.h"
#include "server/service/recovery.h"
#include "server/service/tour_intake.h"
#include "server/match/hungarian_matchers.h"
#include "server/service/tour_pipeline.h"
#include "server/service/tour_scheduler.h"
#include "server/service/tour_store.h"
#include "tests/testing/synthetic.h"

namespace smnet::service {
namespace {

namespace fs = std::filesystem;
using proto::TourState;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// A stream that does nothing: the scheduler only asks whether a tour has one.
class IdleStream : public TourStream {
 public:
  void Add(uint32_t, std::shared_ptr<const PointCloud>) override {}
  bool RunReady() override { return false; }
  int64_t points() const override { return 0; }
  std::vector<detect::Detection> Finish(const std::function<void(double)>&) override { return {}; }
};

// 1,500 points on a grid, cut into three chunks of 500.
proto::EncodedTour ThreeChunks(const std::string& env, const std::string& tour) {
  PointCloud cloud;
  for (int i = 0; i < 1500; ++i) {
    cloud.Add(Eigen::Vector3f(0.01f * static_cast<float>(i % 40), 0.01f * static_cast<float>(i / 40), 0.0f),
              Rgb(9, 9, 9));
  }
  proto::ChunkingOptions chunking;
  chunking.max_points_per_chunk = 500;
  return proto::EncodeTour(env, tour, cloud, chunking);
}

class TourIntakeTest : public ::testing::Test {
 protected:
  TourIntakeTest()
      : dir_(fs::temp_directory_path() / ("smnet-intake-" + std::to_string(::getpid()) + "-" +
                                          ::testing::UnitTest::GetInstance()->current_test_info()->name())),
        store_(dir_.string()),
        intake_(ServiceOptions(), &store_, &environments_, {nullptr, [this] { ++work_added_; }}) {}
  ~TourIntakeTest() override { fs::remove_all(dir_); }

  // Open, Decode and File, as the service runs them; whether the tour took the chunk.
  bool Receive(const proto::TourChunk& chunk) {
    std::shared_ptr<TourStream> stream;
    if (!intake_.Open(chunk, &stream, pending_)) return false;
    intake_.File(chunk, intake_.Decode(chunk, stream), pending_);
    return true;
  }
  const proto::TourStatus& LastStatus() const { return pending_.statuses.back(); }

  fs::path dir_;
  TourStore store_;
  Environments environments_;
  int work_added_ = 0;
  TourIntake intake_;
  Pending pending_;
};

TEST_F(TourIntakeTest, ACommitWaitsForItsMissingChunkThenQueuesTheTour) {
  const proto::EncodedTour tour = ThreeChunks("e", "t");
  ASSERT_EQ(tour.chunks.size(), 3u);
  EXPECT_TRUE(Receive(tour.chunks[0]));
  EXPECT_TRUE(Receive(tour.chunks[2]));
  intake_.OnCommit(tour.commit, pending_);
  const Tour& t = environments_.at("e").tours.at("t");
  EXPECT_EQ(t.state, TourState::kReceiving);
  EXPECT_THAT(LastStatus().missing_chunks, ElementsAre(1u));
  EXPECT_THAT(LastStatus().reason, HasSubstr("waiting for 1 missing chunks"));
  EXPECT_EQ(work_added_, 0);

  EXPECT_TRUE(Receive(tour.chunks[1]));
  EXPECT_EQ(t.state, TourState::kQueued);
  EXPECT_THAT(environments_.at("e").queue, ElementsAre("t"));
  EXPECT_EQ(work_added_, 1);
  // Accepted means stored: the commit is on disk with its place in the environment.
  const std::optional<StoredCommit> stored = store_.ReadCommit(EnvId("e"), TourId("t"));
  ASSERT_TRUE(stored.has_value());
  EXPECT_EQ(stored->order, 1);
  EXPECT_EQ(stored->commit.checksum, tour.commit.checksum);
  // Each chunk was decoded once, by Decode, and is held for detection.
  EXPECT_EQ(t.decoded.size(), 3u);
  EXPECT_EQ(ActiveTours(environments_), 1);
}

TEST_F(TourIntakeTest, TheCommitsCameraPosesAreStoredAndBadOnesFailTheTour) {
  proto::EncodedTour tour = ThreeChunks("e", "t");
  tour.commit.views.camera = PinholeCamera{320, 240, 160.0, 160.0, 159.5, 119.5};
  tour.commit.views.world_from_camera = {Rigid3d(Eigen::Quaterniond(0.6, 0.0, 0.0, 0.8), Eigen::Vector3d(1, 2, 1.5))};
  for (const proto::TourChunk& chunk : tour.chunks) EXPECT_TRUE(Receive(chunk));
  intake_.OnCommit(tour.commit, pending_);
  EXPECT_EQ(environments_.at("e").tours.at("t").state, TourState::kQueued);
  const std::optional<StoredCommit> stored = store_.ReadCommit(EnvId("e"), TourId("t"));
  ASSERT_TRUE(stored.has_value());
  ASSERT_EQ(stored->commit.views.world_from_camera.size(), 1u);
  EXPECT_EQ(stored->commit.views.camera.fx, 160.0);
  EXPECT_TRUE(stored->commit.views.world_from_camera[0].translation.isApprox(Eigen::Vector3d(1, 2, 1.5)));
  EXPECT_NEAR(stored->commit.views.world_from_camera[0].rotation.z(), 0.8, 1e-12);
  // A commit that the first servers with views stored, its camera as [width, height, fx, fy, cx, cy], reads.
  const std::string commit_json = store_.TourDir(EnvId("e"), TourId("t")) + "/commit.json";
  nlohmann::json doc = nlohmann::json::parse(ReadFileToString(commit_json));
  ASSERT_TRUE(doc["views"]["camera"].is_object());
  doc["views"]["camera"] = {320, 240, 160.0, 160.0, 159.5, 119.5};
  WriteFileAtomically(commit_json, doc.dump());
  const std::optional<StoredCommit> legacy = store_.ReadCommit(EnvId("e"), TourId("t"));
  ASSERT_TRUE(legacy.has_value());
  EXPECT_EQ(legacy->commit.views.camera.cy, 119.5);
  EXPECT_EQ(legacy->commit.views.world_from_camera.size(), 1u);

  // A pose whose rotation is not a unit quaternion fails its tour, naming the pose; nothing is stored.
  proto::EncodedTour bad = ThreeChunks("e", "u");
  bad.commit.views = tour.commit.views;
  bad.commit.views.world_from_camera.push_back(Rigid3d());
  bad.commit.views.world_from_camera.back().rotation = Eigen::Quaterniond(2.0, 0.0, 0.0, 0.0);
  for (const proto::TourChunk& chunk : bad.chunks) EXPECT_TRUE(Receive(chunk));
  intake_.OnCommit(bad.commit, pending_);
  EXPECT_EQ(LastStatus().state, TourState::kFailed);
  EXPECT_THAT(LastStatus().reason, HasSubstr("pose 1 has a rotation that is not a unit quaternion"));
  EXPECT_FALSE(store_.ReadCommit(EnvId("e"), TourId("u")).has_value());
}

TEST_F(TourIntakeTest, AnotherUploadIsRefusedWhileTheFirstIsHeardFrom) {
  const proto::EncodedTour tour = ThreeChunks("e", "t");
  EXPECT_TRUE(Receive(tour.chunks[0]));
  proto::TourChunk other = tour.chunks[1];
  other.upload = tour.chunks[1].upload + 1;
  EXPECT_FALSE(Receive(other));
  EXPECT_THAT(LastStatus().reason, HasSubstr("is being uploaded by another client"));
  EXPECT_EQ(environments_.at("e").tours.at("t").chunks.size(), 1u);
}

TEST_F(TourIntakeTest, AChunkThatDoesNotDecodeFailsItsTourNamingIt) {
  proto::TourChunk garbage = ThreeChunks("e", "t").chunks[0];
  garbage.payload.assign(64, 0x5a);
  garbage.crc32 = Crc32(garbage.payload.data(), garbage.payload.size());
  std::shared_ptr<TourStream> stream;
  ASSERT_TRUE(intake_.Open(garbage, &stream, pending_));
  TourIntake::Decoded decoded = intake_.Decode(garbage, stream);
  EXPECT_THAT(decoded.failure, HasSubstr("e/t chunk 0"));
  EXPECT_EQ(decoded.held, nullptr);
  intake_.File(garbage, std::move(decoded), pending_);
  EXPECT_EQ(environments_.at("e").tours.at("t").state, TourState::kFailed);
  EXPECT_EQ(LastStatus().state, TourState::kFailed);
  // The failure is stored, so a restart does not bring the tour back.
  const Environments reloaded = LoadEnvironments(&store_, DecodeLimits());
  EXPECT_EQ(reloaded.at("e").tours.at("t").state, TourState::kFailed);
}

TEST_F(TourIntakeTest, ACorruptedChunkIsDroppedAndTheTourGoesOn) {
  proto::TourChunk corrupt = ThreeChunks("e", "t").chunks[0];
  corrupt.crc32 ^= 1u;
  EXPECT_TRUE(Receive(corrupt));
  const Tour& t = environments_.at("e").tours.at("t");
  EXPECT_EQ(t.state, TourState::kReceiving);
  EXPECT_TRUE(t.chunks.empty());
  EXPECT_THAT(LastStatus().reason, HasSubstr("CRC mismatch"));
  EXPECT_THAT(LastStatus().missing_chunks, ElementsAre(0u));
}

// Recovery on the data directories the intake wrote.
class RecoveryTest : public TourIntakeTest {};

// Recovery rebuilds from the data directory what the intake accepted: a queued tour with its chunk
// records, and a tour still receiving.
TEST_F(RecoveryTest, QueuesAcceptedToursAgainAndKeepsReceivingOnes) {
  const proto::EncodedTour done = ThreeChunks("e", "a"), receiving = ThreeChunks("e", "b");
  for (const proto::TourChunk& chunk : done.chunks) Receive(chunk);
  intake_.OnCommit(done.commit, pending_);
  Receive(receiving.chunks[0]);

  const Environments reloaded = LoadEnvironments(&store_, DecodeLimits());
  const Environment& env = reloaded.at("e");
  EXPECT_THAT(env.queue, ElementsAre("a"));
  EXPECT_EQ(env.last_order, 1);
  const Tour& a = env.tours.at("a");
  EXPECT_EQ(a.state, TourState::kQueued);
  EXPECT_THAT(a.reason, HasSubstr("detection starts over"));
  ASSERT_EQ(a.chunks.size(), 3u);
  for (uint32_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a.chunks.at(i).crc32, done.chunks[i].crc32);
    EXPECT_EQ(a.chunks.at(i).points, 500u);
  }
  EXPECT_TRUE(a.decoded.empty());  // decoded again from disk when processed
  const Tour& b = env.tours.at("b");
  EXPECT_EQ(b.state, TourState::kReceiving);
  EXPECT_EQ(b.chunks.size(), 1u);
  EXPECT_EQ(b.upload, receiving.chunks[0].upload);
  EXPECT_EQ(env.stored_bytes, store_.EnvironmentBytes(EnvId("e")));
}

// A done tour's stored result becomes the environment's reference again, its uids known.
TEST_F(RecoveryTest, MakesADoneTourTheReferenceAgainWithItsUids) {
  const proto::EncodedTour tour = ThreeChunks("e", "a");
  for (const proto::TourChunk& chunk : tour.chunks) Receive(chunk);
  intake_.OnCommit(tour.commit, pending_);
  ObjectMap map;
  map.env = EnvId("e");
  map.tour = TourId("a");
  map.descriptor_dim = 0;
  MapObject chair;
  chair.uid = ObjectUid(7);
  chair.box.center = Eigen::Vector3d(1.0, 2.0, 0.4);
  chair.box.size = Eigen::Vector3d(0.5, 0.5, 0.8);
  chair.label = "chair";
  map.objects.push_back(chair);
  proto::ChangeReport report;
  report.environment = "e";
  report.tour_b = "a";
  proto::ObjectChange added;
  added.uid = 7;
  added.label = "chair";
  added.state = ObjectState::kAdded;
  added.has_after = true;
  added.after = chair.box;
  report.objects.push_back(added);
  store_.WriteResult(EnvId("e"), TourId("a"), map, report);

  const Environments reloaded = LoadEnvironments(&store_, DecodeLimits());
  const Environment& env = reloaded.at("e");
  EXPECT_TRUE(env.queue.empty());
  EXPECT_THAT(env.done_tours, ElementsAre("a"));
  ASSERT_TRUE(env.latest_map.has_value());
  EXPECT_EQ(env.latest_map->objects.size(), 1u);
  EXPECT_EQ(env.max_uid(), 7u);
  EXPECT_TRUE(env.history.Has(7));
  EXPECT_EQ(env.tours.at("a").state, TourState::kDone);
}

// What the detector found and what the store keeps of it convert both ways; a stored map of another
// detector's classes is refused by name.
TEST(TourPipelineTest, DetectionsAndTheirStoredMapConvertBothWays) {
  const std::vector<std::string> classes = {"chair", "bed"};
  detect::Detection bed;
  bed.box.center = Eigen::Vector3d(1.0, -2.0, 0.3);
  bed.box.size = Eigen::Vector3d(2.0, 1.6, 0.6);
  bed.label = 1;
  bed.score = 0.97;
  bed.descriptor = {0.5f, -1.0f, 2.0f};
  bed.class_probabilities = {0.25f, 0.75f};
  const ObjectMap map = DetectionsToMap(EnvId("e"), TourId("t"), {bed}, classes);
  ASSERT_EQ(map.objects.size(), 1u);
  EXPECT_EQ(map.objects[0].label, "bed");
  const std::vector<detect::Detection> back = MapToDetections(map, classes);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].label, 1);
  EXPECT_EQ(back[0].box.center, bed.box.center);
  EXPECT_EQ(back[0].descriptor, bed.descriptor);
  EXPECT_EQ(back[0].class_probabilities, bed.class_probabilities);
  EXPECT_DOUBLE_EQ(back[0].score, bed.score);
  EXPECT_FALSE(back[0].candidate);
  // A candidate goes to the map's candidates and comes back after the objects, marked.
  detect::Detection weak = bed;
  weak.score = 0.6;
  weak.candidate = true;
  const ObjectMap with = DetectionsToMap(EnvId("e"), TourId("t"), {weak, bed}, classes);
  ASSERT_EQ(with.objects.size(), 1u);
  ASSERT_EQ(with.candidates.size(), 1u);
  EXPECT_DOUBLE_EQ(with.candidates[0].score, 0.6);
  const std::vector<detect::Detection> both = MapToDetections(with, classes);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_FALSE(both[0].candidate);
  EXPECT_TRUE(both[1].candidate);
  EXPECT_DOUBLE_EQ(both[1].score, 0.6);
  try {
    MapToDetections(map, {"chair", "couch"});
    FAIL() << "a label the detector does not know was taken";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("label 'bed' is not one of the detector's 2 classes"));
  }
  try {
    MapToDetections(map, {"chair", "bed", "couch"});
    FAIL() << "class probabilities of another class list were taken";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("an object has 2 class probabilities for the detector's 3 classes"));
  }
}

// An object of A moves; B's detector sees it only as a candidate, and sees another candidate on nothing
// that changed. The first completes the move: the report's moved object keeps A's uid and B's map holds it
// as an object. The second is in neither the report nor the map's objects, only its candidates.
TEST(TourPipelineTest, ACandidateThatCompletesAMoveBecomesAnObjectOfTheMap) {
  const std::vector<std::string> classes = {"chair", "bed"};
  const testing::MovedCubeFlat flat = testing::MakeMovedCubeFlat(true);
  const Box3& from = flat.from;
  const Box3& to = flat.to;
  ObjectMap map_a;
  map_a.env = EnvId("e");
  map_a.tour = TourId("a");
  map_a.descriptor_dim = 2;
  MapObject chair;
  chair.uid = ObjectUid(7);
  chair.box = from;
  chair.label = "chair";
  chair.score = 0.95;
  chair.descriptor = {1.0f, 0.0f};
  map_a.objects.push_back(chair);
  detect::Detection moved, on_furniture;
  moved.box = to;
  moved.score = 0.6;
  moved.descriptor = {1.0f, 0.0f};
  moved.candidate = true;
  on_furniture = moved;
  on_furniture.box = to;
  on_furniture.box.center = Eigen::Vector3d(1.5, 1.0, 0.3);  // on the grey cube both tours hold
  on_furniture.score = 0.55;
  match::ChangeStepOptions step;
  step.change.candidate_min_match_score = -1e6;  // H-L2's scores are minus the descriptor distance
  const match::TourGeometry geometry_a(flat.cloud_a, step.geometry), geometry_b(flat.cloud_b, step.geometry);
  const match::Reidentifier l2 = [](const std::vector<detect::Detection>& a, const std::vector<detect::Detection>& b) {
    return match::HungarianL2Matcher().Match(a, b);
  };
  const MatchedTour matched = MatchTour(&map_a, EnvId("e"), TourId("b"), {on_furniture, moved}, classes, l2, step,
                                        &geometry_a, &geometry_b, 7, 0);
  ASSERT_TRUE(matched.report.aligned);
  ASSERT_EQ(matched.report.objects.size(), 1u);
  EXPECT_EQ(matched.report.objects[0].state, ObjectState::kMoved);
  EXPECT_EQ(matched.report.objects[0].uid, 7u);
  EXPECT_LT((matched.report.objects[0].after.center - to.center).norm(), 1e-9);
  ASSERT_EQ(matched.map.objects.size(), 1u);
  EXPECT_EQ(matched.map.objects[0].uid, ObjectUid(7));
  EXPECT_DOUBLE_EQ(matched.map.objects[0].score, 0.6);
  ASSERT_EQ(matched.map.candidates.size(), 1u);
  EXPECT_DOUBLE_EQ(matched.map.candidates[0].score, 0.55);
  EXPECT_EQ(matched.map.candidates[0].uid, ObjectUid());
  // B detected nothing above its threshold: its map still carries the candidates' descriptor length.
  const ObjectMap only_candidates =
      MatchTour(nullptr, EnvId("e"), TourId("b"), {on_furniture}, classes, l2, step, nullptr, nullptr, 0, 0).map;
  EXPECT_TRUE(only_candidates.objects.empty());
  EXPECT_EQ(only_candidates.descriptor_dim, 2);
  EXPECT_NO_THROW(only_candidates.Check());
}

TEST(TourSchedulerTest, TakesEnvironmentsInTurnOneTourEachThenStreams) {
  Environments environments;
  environments["e1"].queue = {"t1", "t2"};
  environments["e2"].queue = {"u1"};
  Tour& streaming = environments["e3"].tours["s"];
  streaming.stream = std::make_shared<IdleStream>();
  streaming.stream_ready = true;
  TourScheduler scheduler;

  auto next = [&] {
    const std::optional<TourScheduler::Job> job = scheduler.Next(&environments);
    return job ? job->environment + "/" + job->tour + (job->stream ? " stream" : "") : std::string("none");
  };
  EXPECT_EQ(next(), "e1/t1");
  EXPECT_TRUE(environments["e1"].running);
  EXPECT_EQ(next(), "e2/u1");
  EXPECT_EQ(next(), "e3/s stream");
  EXPECT_EQ(next(), "none");  // every environment is busy

  // e1's tour ends; e2's too: e2 was served after e1, so e1 comes next although both have work.
  environments["e1"].queue.pop_front();
  environments["e1"].running = false;
  environments["e2"].queue = {"u2"};
  environments["e2"].running = false;
  environments["e3"].running = false;
  EXPECT_EQ(next(), "e1/t2");
  EXPECT_EQ(next(), "e2/u2");
  // A stream with no ready work is not a job.
  streaming.stream_ready = false;
  EXPECT_EQ(next(), "none");
}

}  // namespace
}  // namespace smnet::service
