// The top-down change picture: state colours on the box outlines, the moved object's arrow, grey points,
// the scale and its cap.
#include "client/change_picture.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "tests/client/client_testing.h"

namespace smnet::client {
namespace {

using testing::MakeChange;

proto::ChangeReport FourStatesReport() {
  proto::ChangeReport report;
  report.environment = "flat";
  report.tour_a = "a";
  report.tour_b = "b";
  report.objects.push_back(MakeChange(1, "chair", ObjectState::kUnchanged, {1, 1, 0.5}, {1, 1, 0.5}));
  report.objects.push_back(MakeChange(2, "bed", ObjectState::kAdded, {}, {4, 1, 0.5}));
  report.objects.push_back(MakeChange(3, "shoe", ObjectState::kRemoved, {1, 4, 0.5}, {}));
  report.objects.push_back(MakeChange(4, "lamp", ObjectState::kMoved, {4, 4, 0.5}, {7, 4, 0.5}));
  return report;
}

// The pixel on the middle of the left edge (x = center - 0.5) of a unit box.
Eigen::Vector2i LeftEdge(const ChangePicture& picture, const Eigen::Vector3d& center) {
  return picture.Pixel(Eigen::Vector2d(center.x() - 0.5 + 1e-6, center.y()));
}

TEST(ChangePictureTest, BoxesHaveTheirStateColours) {
  const ChangePicture picture = DrawChangePicture(FourStatesReport(), PointCloud());
  EXPECT_EQ(picture.pixels_per_metre, 30.0);
  // Boxes span x in [0.5, 7.5], y in [0.5, 4.5], plus the 1 m margin.
  EXPECT_EQ(picture.image.width, 9 * 30 + 1);
  EXPECT_EQ(picture.image.height, 6 * 30 + 1);
  const auto color_at = [&](const Eigen::Vector2i& p) { return picture.image.At(p.x(), p.y()); };
  EXPECT_EQ(color_at(LeftEdge(picture, {1, 1, 0})), StateColor(ObjectState::kUnchanged));
  EXPECT_EQ(color_at(LeftEdge(picture, {4, 1, 0})), StateColor(ObjectState::kAdded));
  EXPECT_EQ(color_at(LeftEdge(picture, {1, 4, 0})), StateColor(ObjectState::kRemoved));
  EXPECT_EQ(color_at(LeftEdge(picture, {7, 4, 0})), StateColor(ObjectState::kMoved));
  // The moved object's old box and the arrow from its old centre to its new one are green too.
  EXPECT_EQ(color_at(LeftEdge(picture, {4, 4, 0})), StateColor(ObjectState::kMoved));
  EXPECT_EQ(color_at(picture.Pixel(Eigen::Vector2d(5.5, 4.0))), StateColor(ObjectState::kMoved));
  // Inside a box, off its outline, is background.
  EXPECT_EQ(color_at(picture.Pixel(Eigen::Vector2d(1.0, 1.2))), Rgb(255, 255, 255));
  EXPECT_NE(StateColor(ObjectState::kAdded), StateColor(ObjectState::kRemoved));
}

TEST(ChangePictureTest, UnobservedObjectsAreMidGrey) {
  EXPECT_EQ(StateColor(ObjectState::kUnobserved), Rgb(128, 128, 128));
  for (int s = 0; s < kNumObjectStates; ++s) {
    const ObjectState state = static_cast<ObjectState>(s);
    if (state != ObjectState::kUnobserved) {
      EXPECT_NE(StateColor(state), StateColor(ObjectState::kUnobserved)) << ObjectStateName(state);
    }
  }
  proto::ChangeReport report = FourStatesReport();
  // One only tour_a saw (its box carried into tour_b's frame) and one only tour_b saw.
  proto::ObjectChange seen_by_a = MakeChange(5, "plant", ObjectState::kUnobserved, {7, 1, 0.5}, {});
  seen_by_a.has_after = false;
  proto::ObjectChange seen_by_b = MakeChange(6, "plant", ObjectState::kUnobserved, {}, {10, 1, 0.5});
  seen_by_b.has_before = false;
  report.objects.push_back(seen_by_a);
  report.objects.push_back(seen_by_b);
  const ChangePicture picture = DrawChangePicture(report, PointCloud());
  const auto color_at = [&](const Eigen::Vector2i& p) { return picture.image.At(p.x(), p.y()); };
  EXPECT_EQ(color_at(LeftEdge(picture, {7, 1, 0})), Rgb(128, 128, 128));
  EXPECT_EQ(color_at(LeftEdge(picture, {10, 1, 0})), Rgb(128, 128, 128));
  EXPECT_EQ(color_at(LeftEdge(picture, {1, 1, 0})), StateColor(ObjectState::kUnchanged));
}

TEST(ChangePictureTest, PointsAreGreyAndDarkerHigher) {
  PointCloud points;
  points.Add(Eigen::Vector3f(2.0f, 2.5f, 0.0f), Rgb(255, 0, 0));
  points.Add(Eigen::Vector3f(2.5f, 2.5f, 2.0f), Rgb(0, 255, 0));
  const ChangePicture picture = DrawChangePicture(FourStatesReport(), points);
  const Eigen::Vector2i low = picture.Pixel(Eigen::Vector2d(2.0, 2.5));
  const Eigen::Vector2i high = picture.Pixel(Eigen::Vector2d(2.5, 2.5));
  const Rgb low_color = picture.image.At(low.x(), low.y());
  const Rgb high_color = picture.image.At(high.x(), high.y());
  EXPECT_EQ(low_color, Rgb(215, 215, 215));
  EXPECT_EQ(high_color, Rgb(100, 100, 100));
}

TEST(ChangePictureTest, CapsTheSideAndWritesAPng) {
  const testing::ScratchDir dir("picture");
  ChangePictureOptions options;
  options.pixels_per_metre = 500.0;
  options.max_side_px = 901;
  const ChangePicture picture = DrawChangePicture(FourStatesReport(), PointCloud(), options);
  EXPECT_EQ(picture.image.width, 901);
  EXPECT_DOUBLE_EQ(picture.pixels_per_metre, 100.0);
  WriteChangePicture(dir / "changes.png", FourStatesReport(), PointCloud(), options);
  EXPECT_EQ(ReadRgbPng(dir / "changes.png").rgb, picture.image.rgb);
  options.line_width_px = 0;
  EXPECT_THAT([&] { options.Check(); },
              ::testing::ThrowsMessage<OptionsError>(::testing::HasSubstr("ChangePictureOptions.line_width_px")));
}

}  // namespace
}  // namespace smnet::client
