#include "common/box3.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace smnet {
namespace {

TEST(Box3, CornersAreCounterClockwiseAndSpanTheSize) {
  Box3 box;
  box.center = Eigen::Vector3d(1.0, 2.0, 0.5);
  box.size = Eigen::Vector3d(2.0, 1.0, 1.0);
  box.yaw = 0.3;
  const auto bev = box.BevCorners();
  double twice_area = 0.0;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d& p = bev[i];
    const Eigen::Vector2d& q = bev[(i + 1) % 4];
    twice_area += p.x() * q.y() - q.x() * p.y();
  }
  EXPECT_NEAR(0.5 * twice_area, 2.0, 1e-12);  // positive: counter-clockwise
  EXPECT_NEAR((bev[0] - bev[1]).norm(), 2.0, 1e-12);
  EXPECT_NEAR((bev[1] - bev[2]).norm(), 1.0, 1e-12);
  const auto corners = box.Corners();
  EXPECT_DOUBLE_EQ(corners[0].z(), 0.0);
  EXPECT_DOUBLE_EQ(corners[7].z(), 1.0);
}

TEST(Box3, ContainsMatchesBoxFrameBoundsOnRandomPoints) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  Box3 box;
  box.center = Eigen::Vector3d(0.2, -0.1, 0.3);
  box.size = Eigen::Vector3d(2.0, 1.0, 0.6);
  box.yaw = 2.0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const Eigen::Vector3d local = box.ToBoxFrame(p);
    const Eigen::Vector3d back(box.center.x() + std::cos(box.yaw) * local.x() - std::sin(box.yaw) * local.y(),
                               box.center.y() + std::sin(box.yaw) * local.x() + std::cos(box.yaw) * local.y(),
                               box.center.z() + local.z());
    EXPECT_LT((back - p).norm(), 1e-12);
    EXPECT_EQ(box.Contains(p), std::abs(local.x()) <= 1.0 && std::abs(local.y()) <= 0.5 && std::abs(local.z()) <= 0.3);
  }
  for (const auto& corner : box.Corners()) EXPECT_TRUE(box.Contains(corner, 1e-9));
}

TEST(Box3, ValidityRejectsNonFiniteAndNonPositiveSizes) {
  Box3 box;
  EXPECT_TRUE(box.IsValid());
  box.size.y() = 0.0;
  EXPECT_FALSE(box.IsValid());
  box.size.y() = 1.0;
  box.yaw = std::nan("");
  EXPECT_FALSE(box.IsValid());
}

TEST(Box3, WrapAngleStaysInHalfOpenRange) {
  for (double a = -20.0; a < 20.0; a += 0.37) {
    const double w = WrapAngle(a);
    EXPECT_GE(w, -M_PI);
    EXPECT_LT(w, M_PI);
    EXPECT_NEAR(std::remainder(w - a, 2.0 * M_PI), 0.0, 1e-9);
  }
  EXPECT_DOUBLE_EQ(WrapAngle(M_PI), -M_PI);
}

}  // namespace
}  // namespace smnet
