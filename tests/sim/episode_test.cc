#include "sim/episode.h"

#include <filesystem>
#include <map>
#include <regex>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "common/error.h"
#include "common/file_io.h"
#include "sim/episode_io.h"
#include "sim/place_visibility.h"
#include "sim/topdown.h"

namespace smnet::sim {
namespace {

namespace fs = std::filesystem;

// The small preset with a low-resolution camera and a short tour, so a test episode takes seconds.
EpisodeOptions TestOptions() {
  EpisodeOptions options = LoadEpisodeOptions("configs/sim.yaml", "small");
  options.camera = PinholeCamera::FromFov(96, 72, 90.0);
  options.tour.max_steps = 160;
  options.min_observed_voxels = 5;
  return options;
}

const AssetLibrary& Assets() {
  static const AssetLibrary assets(DefaultCatalogOptions());
  return assets;
}

std::string TempDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/smnet_episode_test_" + name;
  fs::remove_all(dir);
  return dir;
}

TEST(Episode, StatesFollowThePaperAndTruthIsConsistent) {
  const Episode episode = GenerateEpisode(TestOptions(), Assets(), Split::kTest, 11, "test-00000");
  std::map<ObjectState, int> counts;
  for (const ObjectTruth& o : episode.objects) {
    ++counts[o.state];
    EXPECT_EQ(o.in_a, o.state != ObjectState::kAdded);
    EXPECT_EQ(o.in_b, o.state != ObjectState::kRemoved);
    if (o.state == ObjectState::kUnchanged) {
      // An unchanged object's box in B is its box in A moved with the whole environment.
      const Box3 expected = episode.b_from_a.Apply(o.box_a);
      EXPECT_LT((expected.center - o.box_b.center).norm(), 1e-6);
      EXPECT_NEAR(WrapAngle(expected.yaw - o.box_b.yaw), 0.0, 1e-6);
    }
    EXPECT_EQ(o.observed_a, o.in_a && o.observed_voxels_a >= 5);
  }
  EXPECT_EQ(counts[ObjectState::kUnchanged], 10);
  EXPECT_EQ(counts[ObjectState::kMoved], 10);
  EXPECT_EQ(counts[ObjectState::kRemoved], 10);
  EXPECT_EQ(counts[ObjectState::kAdded], 10);
  EXPECT_EQ(episode.a.agent.size(), episode.a.world_from_camera.size());
  EXPECT_GT(episode.a.cloud.size(), 10000u);
  EXPECT_GT(episode.b.cloud.size(), 10000u);
  int observed = 0;
  for (const ObjectTruth& o : episode.objects) observed += o.observed_a + o.observed_b;
  EXPECT_GT(observed, 0);
}

TEST(Episode, PlaceSeenFlagsMatchTheOtherToursViewsWhateverTheThreads) {
  const EpisodeOptions options = TestOptions();
  const Episode episode = GenerateEpisode(options, Assets(), Split::kTest, 11, "test-00000");
  // Counts per flag, as the report of this check: {seen, not seen} of A's places by tour B and of B's by tour A.
  int in_b[2] = {0, 0}, in_a[2] = {0, 0};
  int unchanged_observed = 0, unchanged_observed_seen = 0;
  for (const ObjectTruth& o : episode.objects) {
    EXPECT_TRUE(o.has_place_seen);
    if (o.in_a) ++in_b[o.place_seen_in_b ? 0 : 1];
    if (o.in_b) ++in_a[o.place_seen_in_a ? 0 : 1];
    EXPECT_TRUE(o.in_a || !o.place_seen_in_b);
    EXPECT_TRUE(o.in_b || !o.place_seen_in_a);
    if (o.state == ObjectState::kUnchanged && o.observed_b) {
      // Tour B saw this object's voxels where it stands, which is its place in A.
      ++unchanged_observed;
      unchanged_observed_seen += o.place_seen_in_b;
    }
  }
  std::printf("place_seen_in_b: %d true, %d false; place_seen_in_a: %d true, %d false; unchanged and observed in B: "
              "%d of %d seen\n",
              in_b[0], in_b[1], in_a[0], in_a[1], unchanged_observed_seen, unchanged_observed);
  EXPECT_EQ(in_b[0] + in_b[1], 30);
  EXPECT_EQ(in_a[0] + in_a[1], 30);
  // A short tour sees some places of the other layout and misses others.
  EXPECT_GT(in_b[0], 0);
  EXPECT_GT(in_b[1], 0);
  EXPECT_GT(in_a[0], 0);
  EXPECT_GT(in_a[1], 0);
  EXPECT_GE(unchanged_observed_seen, (3 * unchanged_observed) / 4);

  // The same flags from one thread, straight from the scene B and tour B.
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  const EpisodeWorld world = BuildEpisodeWorld(options, Assets(), Split::kTest, 11);
  const EmbreeRenderer renderer(world.scene_b);
  const PlaceVisibility visibility(renderer, options.camera, episode.b.world_from_camera);
  for (const ObjectTruth& o : episode.objects) {
    if (!o.in_a) continue;
    EXPECT_EQ(visibility.PlaceSeen(episode.b_from_a.Apply(o.box_a), options.min_seen_place_samples), o.place_seen_in_b)
        << "uid " << o.uid;
  }
}

TEST(Episode, CloudsAreVoxelisedAndBelowTheHeightLimit) {
  const EpisodeOptions options = TestOptions();
  const Episode episode = GenerateEpisode(options, Assets(), Split::kVal, 12, "val-00000");
  for (const TourRecord* tour : {&episode.a, &episode.b}) {
    double max_camera_z = -1e9;
    for (const Rigid3d& pose : tour->world_from_camera) max_camera_z = std::max(max_camera_z, pose.translation.z());
    EXPECT_LE(tour->cloud.MaxBound().z(), max_camera_z + options.max_height_above_camera + 1e-3);
    // Downsampling a voxelised cloud again changes nothing.
    EXPECT_EQ(VoxelDownsample(tour->cloud, options.voxel_grid).size(), tour->cloud.size());
  }
}

TEST(Episode, GroundTruthBoxesContainTheirObjectsRenderedPoints) {
  const EpisodeOptions options = TestOptions();
  const EpisodeWorld world = BuildEpisodeWorld(options, Assets(), Split::kTest, 13);
  for (const bool in_b : {false, true}) {
    const Scene* scene = in_b ? &world.scene_b : &world.scene_a;
    const Layout* layout = in_b ? &world.layouts.modified : &world.layouts.initial;
    std::map<int64_t, Box3> boxes;
    for (const PlacedObject& o : layout->objects) boxes[o.uid] = o.box;
    const NavigationMap nav(*scene, world.environment, options.navigation,
                            in_b ? world.layouts.b_from_a : Yaw3d());
    TourOptions tour_options = options.tour;
    tour_options.max_steps = 60;
    std::mt19937_64 rng(world.tour_seed_a);
    const Tour tour = PlanTour(nav, tour_options, &rng);
    const EmbreeRenderer renderer(*scene);
    size_t checked = 0;
    for (const AgentPose& pose : tour.poses) {
      const Rigid3d camera_pose = AgentCameraPose(pose.xy.x(), pose.xy.y(), pose.heading, world.environment.floor_z,
                                                  options.camera_height, options.tilt_down_degrees);
      const RgbdFrame frame = renderer.Render(options.camera, camera_pose);
      std::vector<int32_t> instances;
      const PointCloud points = UnprojectFrame(frame, options.camera, camera_pose, 10.0, &instances);
      for (size_t i = 0; i < points.size(); ++i) {
        const int64_t uid = scene->instances[instances[i]].object_uid;
        if (uid < 0) continue;
        ASSERT_TRUE(boxes.count(uid)) << "a rendered object is not in its layout";
        EXPECT_TRUE(boxes[uid].Contains(points.positions[i].cast<double>(), 0.01)) << "uid " << uid;
        ++checked;
      }
    }
    EXPECT_GT(checked, 100u);
  }
}

TEST(EpisodeIo, SameSeedGivesTheSameBytesAndFilesRoundTrip) {
  const EpisodeOptions options = TestOptions();
  const std::string dir1 = TempDir("one"), dir2 = TempDir("two");
  const Episode episode = GenerateEpisode(options, Assets(), Split::kTrain, 21, "train-00000");
  WriteEpisode(episode, dir1);
  WriteEpisode(GenerateEpisode(options, Assets(), Split::kTrain, 21, "train-00000"), dir2);
  for (const char* file : {"episode.json", "a.drc", "b.drc"}) {
    EXPECT_EQ(ReadFileToString(dir1 + "/" + file), ReadFileToString(dir2 + "/" + file)) << file;
  }
  const Episode other = GenerateEpisode(options, Assets(), Split::kTrain, 22, "train-00001");
  EXPECT_NE(other.a.cloud.size(), episode.a.cloud.size());

  const Episode back = ReadEpisode(dir1);
  ASSERT_EQ(back.objects.size(), episode.objects.size());
  for (size_t i = 0; i < back.objects.size(); ++i) {
    EXPECT_EQ(back.objects[i].uid, episode.objects[i].uid);
    EXPECT_EQ(back.objects[i].state, episode.objects[i].state);
    EXPECT_EQ(back.objects[i].label, episode.objects[i].label);
    EXPECT_EQ(back.objects[i].box_a.center, episode.objects[i].box_a.center);
  }
  EXPECT_EQ(back.a.cloud.size(), episode.a.cloud.size());
  EXPECT_EQ(back.b.agent.size(), episode.b.agent.size());
  EXPECT_DOUBLE_EQ(back.b_from_a.yaw, episode.b_from_a.yaw);
  EXPECT_EQ(back.camera.width, options.camera.width);

  WriteTopdownPng(back, dir1 + "/changes.png");
  EXPECT_GT(fs::file_size(dir1 + "/changes.png"), 1000u);
  fs::remove_all(dir1);
  fs::remove_all(dir2);
}

// A generated-free episode: an unchanged, a removed and an added object, tours of one pose, no points.
Episode HandBuiltEpisode() {
  Episode episode;
  episode.id = "test-00042";
  episode.split = Split::kTest;
  episode.seed = 42;
  episode.preset = "small";
  episode.b_from_a = Yaw3d(0.5, Eigen::Vector3d(1.0, 2.0, 0.0));
  for (const ObjectState state : {ObjectState::kUnchanged, ObjectState::kRemoved, ObjectState::kAdded}) {
    ObjectTruth o;
    o.uid = static_cast<int64_t>(episode.objects.size());
    o.label = "chair";
    o.state = state;
    o.in_a = state != ObjectState::kAdded;
    o.in_b = state != ObjectState::kRemoved;
    o.has_place_seen = true;
    o.place_seen_in_b = o.in_a && state == ObjectState::kUnchanged;
    o.place_seen_in_a = o.in_b && state == ObjectState::kUnchanged;
    episode.objects.push_back(o);
  }
  for (TourRecord* tour : {&episode.a, &episode.b}) {
    tour->agent.push_back(AgentPose());
    tour->world_from_camera.push_back(Rigid3d());
  }
  return episode;
}

TEST(EpisodeIo, PlaceSeenFlagsRoundTrip) {
  const Episode episode = HandBuiltEpisode();
  const std::string dir = TempDir("place_seen");
  WriteEpisode(episode, dir);
  const std::string text = ReadFileToString(dir + "/episode.json");
  EXPECT_NE(text.find("\"place_seen_in_b\": true"), std::string::npos);
  EXPECT_NE(text.find("\"place_seen_in_a\": false"), std::string::npos);
  const Episode back = ReadEpisode(dir);
  ASSERT_EQ(back.objects.size(), episode.objects.size());
  for (size_t i = 0; i < back.objects.size(); ++i) {
    EXPECT_TRUE(back.objects[i].has_place_seen);
    EXPECT_EQ(back.objects[i].place_seen_in_b, episode.objects[i].place_seen_in_b) << i;
    EXPECT_EQ(back.objects[i].place_seen_in_a, episode.objects[i].place_seen_in_a) << i;
  }
  fs::remove_all(dir);
}

TEST(EpisodeIo, EpisodesWithoutPlaceSeenFlagsStillLoad) {
  const std::string dir = TempDir("old");
  WriteEpisode(HandBuiltEpisode(), dir);
  const std::string text = ReadFileToString(dir + "/episode.json");
  // The file as written before the flags existed.
  const std::regex flag(R"(,\s*"place_seen_in_[ab]": (true|false))");
  WriteFileAtomically(dir + "/episode.json", std::regex_replace(text, flag, ""));
  const Episode back = ReadEpisode(dir);
  ASSERT_EQ(back.objects.size(), 3u);
  for (const ObjectTruth& o : back.objects) {
    EXPECT_FALSE(o.has_place_seen);
    EXPECT_FALSE(o.place_seen_in_b);
    EXPECT_FALSE(o.place_seen_in_a);
  }
  // An object with the flag in one layout only is malformed.
  const std::regex flag_in_a(R"(,\s*"place_seen_in_a": (true|false))");
  WriteFileAtomically(dir + "/episode.json", std::regex_replace(text, flag_in_a, ""));
  EXPECT_THAT([&] { ReadEpisode(dir); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("$.objects[0]: place_seen_in_b")));
  fs::remove_all(dir);
}

TEST(EpisodeIo, FramesRoundTripAsPngs) {
  EpisodeOptions options = TestOptions();
  options.keep_frames = true;
  options.tour.max_steps = 20;
  const Episode episode = GenerateEpisode(options, Assets(), Split::kTest, 31, "test-00001");
  ASSERT_EQ(episode.a.frames.size(), episode.a.agent.size());
  const std::string dir = TempDir("frames");
  WriteEpisode(episode, dir);
  const Episode back = ReadEpisode(dir, true, true);
  ASSERT_EQ(back.a.frames.size(), episode.a.frames.size());
  const RgbdFrame& f = episode.a.frames[3];
  const RgbdFrame& g = back.a.frames[3];
  ASSERT_EQ(g.depth.size(), f.depth.size());
  for (size_t p = 0; p < f.depth.size(); ++p) {
    EXPECT_NEAR(g.depth[p], f.depth[p], 0.0006);  // millimetre PNG
    EXPECT_EQ(g.color[p], f.color[p]);
  }
  fs::remove_all(dir);
}

TEST(EpisodeIo, MalformedFilesAreRejectedWithTheFieldNamed) {
  const std::string dir = TempDir("bad");
  fs::create_directories(dir);
  WriteFileAtomically(dir + "/episode.json", std::string(R"({"schema":"smnet.episode","version":1,"id":3})"));
  EXPECT_THAT([&] { ReadEpisode(dir); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("$.id: expected a string")));
  WriteFileAtomically(dir + "/episode.json", std::string("{"));
  EXPECT_THAT([&] { ReadEpisode(dir); }, ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("not valid JSON")));
  WriteFileAtomically(dir + "/manifest.json",
                      std::string(R"({"schema":"smnet.dataset","version":1,"preset":"small","seed":1,)"
                                  R"("episodes":[{"id":"../x","split":"test","seed":1}]})"));
  EXPECT_THAT([&] { Dataset d(dir); }, ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("not a plain directory")));
  fs::remove_all(dir);
}

TEST(EpisodeIo, UnobservedIsRejectedAsATruthState) {
  // The truth says what happened in the layouts; only the server reports unobserved.
  Episode episode;
  episode.id = "test-00009";
  episode.split = Split::kTest;
  episode.preset = "small";
  episode.camera = PinholeCamera::FromFov(96, 72, 90.0);
  ObjectTruth lamp;
  lamp.label = "lamp";
  lamp.state = ObjectState::kUnchanged;
  lamp.in_a = lamp.in_b = true;
  episode.objects.push_back(lamp);
  for (TourRecord* tour : {&episode.a, &episode.b}) tour->cloud.Add(Eigen::Vector3f(0.0f, 0.0f, 0.0f), Rgb(9, 9, 9));
  const std::string dir = TempDir("unobserved");
  WriteEpisode(episode, dir);
  EXPECT_EQ(ReadEpisode(dir, false).objects.at(0).state, ObjectState::kUnchanged);
  std::string text = ReadFileToString(dir + "/episode.json");
  const std::string unchanged = "\"unchanged\"";
  text.replace(text.find(unchanged), unchanged.size(), "\"unobserved\"");
  WriteFileAtomically(dir + "/episode.json", text);
  EXPECT_THAT([&] { ReadEpisode(dir, false); },
              ::testing::ThrowsMessage<InputError>(::testing::AllOf(::testing::HasSubstr("$.objects[0].state"),
                                                                   ::testing::HasSubstr("not a truth state"))));
  fs::remove_all(dir);
}

TEST(EpisodeOptions, PresetsLoadAndUnknownOnesAreNamed) {
  for (const char* preset : {"small", "medium", "paper"}) {
    EXPECT_NO_THROW(LoadEpisodeOptions("configs/sim.yaml", preset)) << preset;
  }
  EXPECT_THAT([] { LoadEpisodeOptions("configs/sim.yaml", "huge"); },
              ::testing::ThrowsMessage<OptionsError>(::testing::HasSubstr("environment_huge")));
}

}  // namespace
}  // namespace smnet::sim
