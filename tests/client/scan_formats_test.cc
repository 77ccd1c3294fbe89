// The scan layouts users already have, as SOURCE: TUM RGB-D sequences and ScanNet-style exports (their
// images written by OpenCV, their text files as the datasets document them), JPEG colour, and PCD clouds.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "client/jpeg_io.h"
#include "client/tour_source.h"
#include "common/error.h"
#include "tests/client/client_testing.h"

namespace smnet::client {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

// A 16-bit depth PNG of one value and an 8-bit colour image (left half `left`, right half `right`, RGB) by OpenCV.
void WriteDepth(const fs::path& path, int width, int height, uint16_t value) {
  fs::create_directories(path.parent_path());
  ASSERT_TRUE(cv::imwrite(path.string(), cv::Mat(height, width, CV_16UC1, cv::Scalar(value))));
}
void WriteColor(const fs::path& path, int width, int height, const Rgb& left, const Rgb& right) {
  fs::create_directories(path.parent_path());
  cv::Mat bgr(height, width, CV_8UC3);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const Rgb& c = u < width / 2 ? left : right;
      bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(c[2], c[1], c[0]);
    }
  }
  ASSERT_TRUE(cv::imwrite(path.string(), bgr));
}

// TUM's file_formats page: lists of "timestamp filename", ground truth "timestamp tx ty tz qx qy qz qw" at
// 100 Hz, depth at 5000 per metre, the folder named after its Freiburg sensor.
TEST(ScanFormatsTest, ReadsATumSequenceAndAssociatesByTime) {
  const testing::ScratchDir scratch("tum");
  const fs::path dir = scratch.path() / "rgbd_dataset_freiburg3_long_office_household";
  const double depth_times[3] = {1.0, 1.1, 1.2};
  const double color_times[3] = {1.005, 1.09, 1.5};  // the third depth image has no colour within 0.02 s
  std::string depth_list = "# depth maps\n# file: 'rgbd_dataset_freiburg3_long_office_household.bag'\n# timestamp filename\n";
  std::string color_list = "# color images\n# file: 'rgbd_dataset_freiburg3_long_office_household.bag'\n# timestamp filename\n";
  for (int i = 0; i < 3; ++i) {
    char depth_name[64], color_name[64];
    std::snprintf(depth_name, sizeof(depth_name), "depth/%.6f.png", depth_times[i]);
    std::snprintf(color_name, sizeof(color_name), "rgb/%.6f.png", color_times[i]);
    WriteDepth(dir / depth_name, 640, 480, 10000);  // 2 m
    WriteColor(dir / color_name, 640, 480, Rgb(200, 10, 10), Rgb(10, 10, 200));
    depth_list += std::to_string(depth_times[i]) + " " + depth_name + "\n";
    color_list += std::to_string(color_times[i]) + " " + color_name + "\n";
  }
  WriteText(dir / "depth.txt", depth_list);
  WriteText(dir / "rgb.txt", color_list);
  // The camera moves along world x at 1 m/s, looking along world +y with z up (x right, y down, z forward).
  std::string truth = "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n";
  const Eigen::Quaterniond world_from_camera(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()));
  for (int k = 90; k <= 130; ++k) {
    char line[160];
    std::snprintf(line, sizeof(line), "%.4f %.4f 0.0 1.5 %.9f %.9f %.9f %.9f\n", k * 0.01, k * 0.01, world_from_camera.x(),
                  world_from_camera.y(), world_from_camera.z(), world_from_camera.w());
    truth += line;
  }
  WriteText(dir / "groundtruth.txt", truth);

  const TourSource source = ResolveTourSource(dir.string());
  EXPECT_EQ(source.kind, TourSource::Kind::kTum);
  EXPECT_THAT(source.description, HasSubstr("2 RGB-D frames (1 depth images without a colour image or pose within 0.02 s), freiburg3 camera"));
  ASSERT_EQ(source.frames.size(), 2u);
  EXPECT_DOUBLE_EQ(source.camera.fx, 535.4);
  EXPECT_NEAR(source.frames[1].world_from_camera.translation.x(), 1.1, 1e-9);
  const RgbdFrame frame = ReadFrame(source, source.frames[0]);
  EXPECT_EQ(frame.depth_mm[0], 2000);
  EXPECT_EQ(frame.color[0], Rgb(200, 10, 10));
  EXPECT_EQ(frame.color[639], Rgb(10, 10, 200));
  // The principal point's ray meets the wall 2 m ahead of the camera, along world +y.
  const PointCloud points = UnprojectFrame(frame, source.camera, source.frames[0].world_from_camera, 10.0);
  ASSERT_EQ(points.size(), 640u * 480u);
  const size_t centre = 248 * 640 + 320;
  EXPECT_NEAR(points.positions[centre].y(), 2.0, 1e-3);
  EXPECT_NEAR(points.positions[centre].z(), 1.5, 0.01);

  WriteText(dir / "groundtruth.txt", truth + "1.3100 1.31 0.0 1.5 0 0 0\n");
  EXPECT_THAT([&] { ResolveTourSource(dir.string()); },
              ThrowsMessage<InputError>(HasSubstr("groundtruth.txt:44: expected 'timestamp tx ty tz qx qy qz qw'")));
  WriteText(dir / "groundtruth.txt", "5.0 0 0 0 0 0 0 1\n");
  EXPECT_THAT([&] { ResolveTourSource(dir.string()); },
              ThrowsMessage<InputError>(HasSubstr("none of the 3 depth images has a colour image and a ground-truth pose within 0.02 s")));
  fs::remove(dir / "rgb" / "1.090000.png");
  EXPECT_THAT([&] { ResolveTourSource(dir.string()); }, ThrowsMessage<InputError>(HasSubstr("rgb.txt:5: no such file")));
}

// ScanNet's SensReader export: color/N.jpg, depth/N.png in millimetres, pose/N.txt (4 x 4, -inf when
// tracking was lost), intrinsic/intrinsic_{color,depth}.txt; colour at twice the depth's resolution.
TEST(ScanFormatsTest, ReadsAScanNetExportWithItsLargerColourCamera) {
  const testing::ScratchDir scratch("scannet");
  const fs::path dir = scratch.path() / "scene0000_00";
  WriteText(dir / "intrinsic" / "intrinsic_depth.txt", "100 0 79.5 0\n0 100 59.5 0\n0 0 1 0\n0 0 0 1\n");
  WriteText(dir / "intrinsic" / "intrinsic_color.txt", "200 0 159.5 0\n0 200 119.5 0\n0 0 1 0\n0 0 0 1\n");
  for (int i = 0; i < 3; ++i) {
    WriteColor(dir / "color" / (std::to_string(i) + ".jpg"), 320, 240, Rgb(220, 30, 30), Rgb(30, 30, 220));
    WriteDepth(dir / "depth" / (std::to_string(i) + ".png"), 160, 120, 1500);
    WriteText(dir / "pose" / (std::to_string(i) + ".txt"),
              i == 1 ? "-inf -inf -inf -inf\n-inf -inf -inf -inf\n-inf -inf -inf -inf\n-inf -inf -inf -inf\n"
                     : "1 0 0 " + std::to_string(i) + "\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  }
  WriteText(dir / "color" / "notes.txt", "not a frame");
  const TourSource source = ResolveTourSource(dir.string());
  EXPECT_EQ(source.kind, TourSource::Kind::kScanNet);
  EXPECT_THAT(source.description, HasSubstr("2 RGB-D frames (1 with a non-finite pose skipped)"));
  ASSERT_EQ(source.frames.size(), 2u);
  EXPECT_NEAR(source.frames[1].world_from_camera.translation.x(), 2.0, 1e-12);
  EXPECT_EQ(source.camera.width, 160);
  EXPECT_EQ(source.color_camera.width, 320);
  const RgbdFrame frame = ReadFrame(source, source.frames[0]);
  ASSERT_EQ(frame.width, 160);
  EXPECT_EQ(frame.depth_mm[60 * 160 + 10], 1500);
  // JPEG is lossy: the halves keep their colour within a few levels.
  const Rgb left = frame.color[60 * 160 + 10], right = frame.color[60 * 160 + 150];
  EXPECT_NEAR(left[0], 220, 8);
  EXPECT_NEAR(left[2], 30, 8);
  EXPECT_NEAR(right[0], 30, 8);
  EXPECT_NEAR(right[2], 220, 8);

  WriteText(dir / "pose" / "2.txt", "1 0 0 0\n0 2 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_THAT([&] { ResolveTourSource(dir.string()); },
              ThrowsMessage<InputError>(HasSubstr("pose/2.txt: the upper-left 3 x 3 block is not a rotation")));
  fs::remove(dir / "depth" / "2.png");
  EXPECT_THAT([&] { ResolveTourSource(dir.string()); }, ThrowsMessage<InputError>(HasSubstr("depth/2.png: no such file")));
}

TEST(ScanFormatsTest, JpegErrorsNameTheFile) {
  const testing::ScratchDir dir("jpeg");
  WriteColor(dir.path() / "ok.jpg", 16, 8, Rgb(0, 255, 0), Rgb(0, 255, 0));
  const RgbImage image = ReadRgbImage(dir / "ok.jpg");
  EXPECT_EQ(image.width, 16);
  EXPECT_NEAR(image.At(3, 3)[1], 255, 4);
  std::string bytes;
  {
    std::ifstream in(dir / "ok.jpg", std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(dir / "cut.jpg", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_THAT([&] { ReadRgbJpeg(dir / "cut.jpg"); }, ThrowsMessage<InputError>(HasSubstr("cut.jpg: ")));
  std::ofstream(dir / "text.jpg") << "hello";
  EXPECT_THAT([&] { ReadRgbJpeg(dir / "text.jpg"); }, ThrowsMessage<InputError>(HasSubstr("text.jpg: not a JPEG file")));
  EXPECT_THAT([&] { ReadRgbJpeg(dir / "missing.jpg"); }, ThrowsMessage<InputError>(HasSubstr("missing.jpg")));
}

TEST(ScanFormatsTest, ReadsAPcdCloud) {
  const testing::ScratchDir dir("pcd");
  WriteText(dir.path() / "room.pcd",
            "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
            "1 2 0.5 16711680\n-1 0 1.5 255\n");
  const TourSource source = ResolveTourSource(dir / "room.pcd");
  EXPECT_EQ(source.kind, TourSource::Kind::kPcd);
  EXPECT_FALSE(source.HasFrames());
  const PointCloud cloud = ReadSourceCloud(source);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.colors[0], Rgb(255, 0, 0));
  EXPECT_EQ(cloud.colors[1], Rgb(0, 0, 255));
}

}  // namespace
}  // namespace smnet::client
