#include "server/detect/tools/scan_variants.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"

namespace smnet::detect {
namespace {

using ::testing::HasSubstr;

TEST(ScanVariant, ParsesNamesAndRejectsBadText) {
  const ScanVariant v = ParseScanVariant("spacing=0.05,tilt=3,outliers=0.01,seed=4");
  EXPECT_DOUBLE_EQ(v.spacing, 0.05);
  EXPECT_DOUBLE_EQ(v.tilt_degrees, 3.0);
  EXPECT_DOUBLE_EQ(v.outliers, 0.01);
  EXPECT_EQ(v.seed, 4u);
  EXPECT_EQ(v.Name(), "spacing=0.05,tilt=3,outliers=0.01");
  EXPECT_EQ(ParseScanVariant("none").Name(), "none");
  for (const char* bad : {"spacing", "tilt=abc", "noise=-1", "colour=2", "tilt=3,"}) {
    EXPECT_THROW(ParseScanVariant(bad), InputError) << bad;
  }
  try {
    ParseScanVariant("warp=1");
    FAIL() << "an unknown key was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'warp'"));
  }
}

TEST(ScanVariant, BoxesMoveWithTheCloud) {
  LabeledScene scene;
  // A box's top face at 0.8 m: after any variant its points stay on the moved box's top.
  Box3 box;
  box.center = Eigen::Vector3d(3.0, 1.0, 0.4);
  box.size = Eigen::Vector3d(1.0, 0.5, 0.8);
  box.yaw = 0.3;
  scene.boxes.push_back({box, 2});
  for (int i = -4; i <= 4; ++i) {
    for (int j = -2; j <= 2; ++j) {
      const Eigen::Vector2d local(0.1 * i, 0.1 * j);
      const Eigen::Vector2d p = box.center.head<2>() + Eigen::Rotation2Dd(box.yaw) * local;
      scene.cloud.Add(Eigen::Vector3f(p.x(), p.y(), 0.8f), Rgb(1, 2, 3));
    }
  }
  scene.cloud.Add(Eigen::Vector3f(0, 0, 0), Rgb(0, 0, 0));
  scene.cloud.Add(Eigen::Vector3f(6, 4, 0), Rgb(0, 0, 0));
  ApplyScanVariant(ParseScanVariant("tilt=4,yaw=30,floor=-0.5"), &scene);
  const Box3& moved = scene.boxes[0].box;
  EXPECT_DOUBLE_EQ(scene.floor_z, -0.5);
  EXPECT_NEAR(moved.yaw, 0.3 + M_PI / 6.0, 0.01);
  for (size_t i = 0; i + 2 < scene.cloud.size(); ++i) {
    const Eigen::Vector3d q = scene.cloud.positions[i].cast<double>() - moved.center;
    EXPECT_NEAR(q.z(), 0.4, 0.1);  // within the top's tilt across the box
    EXPECT_LT(q.head<2>().norm(), 0.6);
  }
}

}  // namespace
}  // namespace smnet::detect
