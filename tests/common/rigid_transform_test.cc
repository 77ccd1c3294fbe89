#include "common/rigid_transform.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace smnet {
namespace {

Rigid3d RandomRigid(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Rigid3d(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)), Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

TEST(Rigid3d, InverseAndCompositionRoundTrip) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 3.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Rigid3d b_from_a = RandomRigid(rng);
    const Rigid3d c_from_b = RandomRigid(rng);
    const Eigen::Vector3d p_a(n(rng), n(rng), n(rng));
    EXPECT_LT((b_from_a.Inverse() * (b_from_a * p_a) - p_a).norm(), 1e-9);
    EXPECT_LT(((c_from_b * b_from_a) * p_a - c_from_b * (b_from_a * p_a)).norm(), 1e-9);
    EXPECT_LT((Rigid3d::FromMatrix(b_from_a.ToMatrix()).ToMatrix() - b_from_a.ToMatrix()).norm(), 1e-9);
  }
}

TEST(Yaw3d, MatchesTheGeneralTransformAndRoundTrips) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Yaw3d b_from_a(u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const Yaw3d c_from_b(u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    EXPECT_LT((b_from_a * p - b_from_a.ToRigid() * p).norm(), 1e-9);
    EXPECT_LT((b_from_a.Inverse() * (b_from_a * p) - p).norm(), 1e-9);
    EXPECT_LT(((c_from_b * b_from_a) * p - c_from_b * (b_from_a * p)).norm(), 1e-9);
    EXPECT_LT((b_from_a.Inverse().ToRigid().ToMatrix() - b_from_a.ToRigid().Inverse().ToMatrix()).norm(), 1e-9);
  }
}

TEST(Yaw3d, MovesBoxCornersWithTheBox) {
  Box3 box;
  box.center = Eigen::Vector3d(1.0, 2.0, 0.4);
  box.size = Eigen::Vector3d(0.5, 1.2, 0.8);
  box.yaw = 2.8;
  const Yaw3d b_from_a(1.9, Eigen::Vector3d(-3.0, 0.5, 0.2));
  const Box3 moved = b_from_a.Apply(box);
  const auto before = box.Corners();
  const auto after = moved.Corners();
  for (int i = 0; i < 8; ++i) EXPECT_LT((b_from_a * before[i] - after[i]).norm(), 1e-9) << i;
  EXPECT_GE(moved.yaw, -M_PI);
  EXPECT_LT(moved.yaw, M_PI);
  const Box3 back = b_from_a.Inverse().Apply(moved);
  EXPECT_LT((back.center - box.center).norm(), 1e-9);
  EXPECT_NEAR(WrapAngle(back.yaw - box.yaw), 0.0, 1e-9);
}

TEST(Rigid3d, TransformsCloudsAndKeepsColours) {
  PointCloud cloud;
  cloud.Add(Eigen::Vector3f(1.0f, 0.0f, 0.0f), Rgb(1, 2, 3));
  cloud.Add(Eigen::Vector3f(0.0f, 2.0f, 1.0f), Rgb(4, 5, 6));
  const Yaw3d quarter(M_PI / 2.0, Eigen::Vector3d(0.0, 0.0, 1.0));
  const PointCloud out = quarter.Apply(cloud);
  EXPECT_LT((out.positions[0] - Eigen::Vector3f(0.0f, 1.0f, 1.0f)).norm(), 1e-6f);
  EXPECT_LT((out.positions[1] - Eigen::Vector3f(-2.0f, 0.0f, 2.0f)).norm(), 1e-6f);
  EXPECT_EQ(out.colors, cloud.colors);
  const PointCloud back = quarter.ToRigid().Inverse().Apply(out);
  for (size_t i = 0; i < cloud.size(); ++i) EXPECT_LT((back.positions[i] - cloud.positions[i]).norm(), 1e-6f);
}

}  // namespace
}  // namespace smnet
