// The SOURCE forms: PLY and Draco files, episode tours with and without frames, frames.json folders, and
// the errors for missing files, malformed descriptions and paths of no known form.
#include "client/tour_source.h"

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/draco_codec.h"
#include "common/error.h"
#include "common/ply_io.h"
#include "tests/client/client_testing.h"

namespace smnet::client {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// Columns 0.5 m and rows 0.125 m apart at 1.5 m, every row within 0.5 m of the camera's height.
const PinholeCamera kCamera{6, 4, 3.0, 12.0, 2.5, 1.5};

PointCloud SmallCloud() {
  PointCloud cloud;
  cloud.Add(Eigen::Vector3f(1.0f, 2.0f, 0.5f), Rgb(1, 2, 3));
  cloud.Add(Eigen::Vector3f(-1.0f, 0.0f, 1.5f), Rgb(4, 5, 6));
  return cloud;
}

TEST(TourSourceTest, ReadsPlyAndDracoFiles) {
  const testing::ScratchDir dir("source_files");
  WritePly(dir / "cloud.ply", SmallCloud());
  WriteDrc(dir / "cloud.drc", SmallCloud(), DracoEncodeOptions());
  const TourSource ply = ResolveTourSource(dir / "cloud.ply");
  EXPECT_EQ(ply.kind, TourSource::Kind::kPly);
  EXPECT_EQ(ReadSourceCloud(ply).size(), 2u);
  const TourSource drc = ResolveTourSource(dir / "cloud.drc");
  EXPECT_EQ(drc.kind, TourSource::Kind::kDrc);
  EXPECT_FALSE(drc.HasFrames());
  EXPECT_EQ(ReadSourceCloud(drc).colors[1], Rgb(4, 5, 6));
}

TEST(TourSourceTest, ReadsAFramesFolderAsAnUploadWouldSendIt) {
  const testing::ScratchDir dir("source_frames");
  const std::vector<Rigid3d> poses = {testing::LookingAlongX(Eigen::Vector3d(0, 0, 1)),
                                      testing::LookingAlongX(Eigen::Vector3d(0.5, 0, 1))};
  testing::WriteFramesFolder(dir / "walk", kCamera, {testing::FlatFrame(kCamera, 1500), testing::FlatFrame(kCamera, 1500)},
                             poses);
  for (const std::string& form : {dir / "walk", dir / "walk/", dir / "walk/frames.json"}) {
    const TourSource source = ResolveTourSource(form);
    EXPECT_EQ(source.kind, TourSource::Kind::kFrames) << form;
    ASSERT_EQ(source.frames.size(), 2u);
    EXPECT_EQ(source.camera.width, 6);
    EXPECT_EQ(source.camera.cy, 1.5);
    EXPECT_TRUE(source.frames[1].world_from_camera.translation.isApprox(Eigen::Vector3d(0.5, 0, 1)));
    EXPECT_TRUE(source.frames[1].world_from_camera.rotation.isApprox(poses[1].rotation));
  }
  const TourSource source = ResolveTourSource(dir / "walk");
  const RgbdFrame frame = ReadFrame(source, source.frames[0]);
  EXPECT_EQ(frame.depth_mm, testing::FlatFrame(kCamera, 1500).depth_mm);
  EXPECT_EQ(frame.color, testing::FlatFrame(kCamera, 1500).color);
  // 24 pixels per frame in voxels of their own, the second frame half a metre further: 48 voxels.
  const PointCloud points = LoadSourcePoints(source, VoxelGridOptions(), 0.5);
  EXPECT_EQ(points.size(), 48u);
}

TEST(TourSourceTest, ReadsEpisodeToursFromFramesOrTheirCloud) {
  const testing::ScratchDir dir("source_episode");
  const std::string episode = dir / "test-00000";
  testing::WriteFramesFolder(episode + "/frames_a", kCamera, {testing::FlatFrame(kCamera, 2000)},
                             {testing::LookingAlongX(Eigen::Vector3d(1, 2, 1.2))});
  WriteDrc(episode + "/b.drc", SmallCloud(), DracoEncodeOptions());
  std::ofstream(episode + "/episode.json")
      << R"({"schema": "smnet.episode", "version": 1, "frames": true,
            "camera": {"width": 6, "height": 4, "fx": 3.0, "fy": 12.0, "cx": 2.5, "cy": 1.5},
            "tours": {"a": {"world_from_camera": [[1, 2, 1.2, 0.5, -0.5, 0.5, -0.5]]},
                      "b": {"world_from_camera": [[0, 0, 1.5, 1, 0, 0, 0], [0, 0, 1.5, 1, 0, 0, 0]],
                            "device_world_from_camera": [[0, 0, 1.5, 1, 0, 0, 0], [0.1, 0, 1.5, 1, 0, 0, 0]]}}})";
  const TourSource a = ResolveTourSource(episode + "/a");
  EXPECT_EQ(a.kind, TourSource::Kind::kEpisodeFrames);
  ASSERT_EQ(a.frames.size(), 1u);
  EXPECT_EQ(a.frames[0].depth_png, episode + "/frames_a/000000_depth.png");
  EXPECT_TRUE(a.frames[0].world_from_camera.rotation.toRotationMatrix().isApprox(
      testing::LookingAlongX(Eigen::Vector3d::Zero()).rotation.toRotationMatrix()));
  EXPECT_EQ(LoadSourcePoints(a, VoxelGridOptions(), 0.5).size(), 24u);
  // No frames_b/: the tour's cloud.
  const TourSource b = ResolveTourSource(episode + "/b");
  EXPECT_EQ(b.kind, TourSource::Kind::kEpisodeCloud);
  EXPECT_EQ(ReadSourceCloud(b).size(), 2u);
  // Each tour's views go with its upload: the frames' poses, and for a cloud the poses the device fused it with.
  EXPECT_EQ(a.Views().world_from_camera.size(), 1u);
  const TourViews b_views = b.Views();
  ASSERT_EQ(b_views.world_from_camera.size(), 2u);
  EXPECT_EQ(b_views.world_from_camera[1].translation.x(), 0.1);
  EXPECT_EQ(b_views.camera.fy, 12.0);
  EXPECT_TRUE(ResolveTourSource(episode + "/b.drc").Views().empty());
  EXPECT_THAT([&] { ResolveTourSource(episode); }, ThrowsMessage<InputError>(HasSubstr("is an episode: name one of its tours")));
  fs::remove(episode + "/frames_a/000000_color.png");
  EXPECT_THAT([&] { ResolveTourSource(episode + "/a"); },
              ThrowsMessage<InputError>(HasSubstr("frames_a/000000_color.png: no such file (frame 0)")));
}

TEST(TourSourceTest, NamesWhatIsWrong) {
  const testing::ScratchDir dir("source_errors");
  EXPECT_THAT([&] { ResolveTourSource(dir / "missing.ply"); }, ThrowsMessage<InputError>(HasSubstr("missing.ply: no such file")));
  std::ofstream(dir / "notes.txt") << "hello";
  EXPECT_THAT([&] { ResolveTourSource(dir / "notes.txt"); },
              ThrowsMessage<InputError>(HasSubstr("notes.txt': not a .ply, .pcd or .drc file, an episode tour")));
  EXPECT_THAT([&] { ResolveTourSource(dir / "nothing"); }, ThrowsMessage<InputError>(HasSubstr("no such file or folder")));
  fs::create_directories(dir / "empty");
  EXPECT_THAT([&] { ResolveTourSource(dir / "empty"); }, ThrowsMessage<InputError>(HasSubstr("a folder without frames.json")));

  testing::WriteFramesFolder(dir / "walk", kCamera, {testing::FlatFrame(kCamera, 1000)}, {Rigid3d()});
  const auto write = [&](const std::string& text) { std::ofstream(dir / "walk/frames.json") << text; };
  const std::string camera = R"("camera": {"width": 6, "height": 4, "fx": 3, "fy": 3, "cx": 2.5, "cy": 1.5})";
  write("{" + camera + R"(, "frames": [{"depth": "000000_depth.png", "color": "000000_color.png", "world_from_camera": [0, 0, 0, 1, 0, 0]}]})");
  EXPECT_THAT([&] { ResolveTourSource(dir / "walk"); },
              ThrowsMessage<InputError>(HasSubstr("frames.json: $.frames[0].world_from_camera: expected an array of 7 items")));
  write("{" + camera + R"(, "frames": [{"depth": "gone.png", "color": "000000_color.png", "world_from_camera": [0, 0, 0, 1, 0, 0, 0]}]})");
  EXPECT_THAT([&] { ResolveTourSource(dir / "walk"); },
              ThrowsMessage<InputError>(HasSubstr("$.frames[0].depth: no such file")));
  write("{" + camera + R"(, "frame": []})");
  EXPECT_THAT([&] { ResolveTourSource(dir / "walk"); },
              ThrowsMessage<InputError>(HasSubstr("$: unknown field 'frame' (expected camera, frames)")));
  write(R"({"camera": {"width": 6, "height": 4, "fx": 0, "fy": 3, "cx": 2.5, "cy": 1.5}, "frames": []})");
  EXPECT_THAT([&] { ResolveTourSource(dir / "walk"); }, ThrowsMessage<InputError>(HasSubstr("$.camera.fx: must be > 0")));
  // A frame of another size than the camera.
  write(R"({"camera": {"width": 7, "height": 4, "fx": 3, "fy": 3, "cx": 2.5, "cy": 1.5}, "frames": [{"depth": "000000_depth.png", "color": "000000_color.png", "world_from_camera": [0, 0, 0, 1, 0, 0, 0]}]})");
  const TourSource wrong = ResolveTourSource(dir / "walk");
  EXPECT_THAT([&] { ReadFrame(wrong, wrong.frames[0]); },
              ThrowsMessage<InputError>(HasSubstr("000000_depth.png: 6x4 pixels, the camera has 7x4")));
}

}  // namespace
}  // namespace smnet::client
