#include "common/point_cloud_ops.h"

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <tuple>

#include <gtest/gtest.h>

#include "common/error.h"

namespace smnet {
namespace {

PointCloud RandomCloud(size_t n, uint32_t seed, float extent) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent, extent);
  std::uniform_int_distribution<int> c(0, 255);
  PointCloud cloud;
  for (size_t i = 0; i < n; ++i) {
    cloud.Add(Eigen::Vector3f(u(rng), u(rng), 0.5f * u(rng)),
              Rgb(static_cast<uint8_t>(c(rng)), static_cast<uint8_t>(c(rng)), static_cast<uint8_t>(c(rng))));
  }
  return cloud;
}

using VoxelKey = std::tuple<int64_t, int64_t, int64_t>;

VoxelKey KeyOf(const Eigen::Vector3f& p, double size) {
  return {static_cast<int64_t>(std::floor(p.x() / size)), static_cast<int64_t>(std::floor(p.y() / size)),
          static_cast<int64_t>(std::floor(p.z() / size))};
}

TEST(VoxelGrid, OnePointPerOccupiedVoxelAtTheMeanAgainstAMapReference) {
  const PointCloud cloud = RandomCloud(20000, 1, 0.6f);
  VoxelGridOptions options;
  options.voxel_size = 0.1;
  // Slow reference: a std::map from voxel to the sums of its points.
  std::map<VoxelKey, std::pair<Eigen::Vector3d, int>> reference;
  for (const auto& p : cloud.positions) {
    auto& entry = reference[KeyOf(p, options.voxel_size)];
    if (entry.second == 0) entry.first.setZero();
    entry.first += p.cast<double>();
    ++entry.second;
  }
  const PointCloud down = VoxelDownsample(cloud, options);
  ASSERT_EQ(down.size(), reference.size());
  ASSERT_EQ(down.colors.size(), down.size());
  std::set<VoxelKey> seen;
  for (const auto& p : down.positions) {
    const VoxelKey key = KeyOf(p, options.voxel_size);
    ASSERT_TRUE(reference.count(key));
    EXPECT_TRUE(seen.insert(key).second) << "two output points in one voxel";
    const auto& [sum, count] = reference.at(key);
    EXPECT_LT((p.cast<double>() - sum / count).norm(), 1e-5);
  }
}

TEST(VoxelGrid, ColoursAreRoundedMeans) {
  PointCloud cloud;
  cloud.Add(Eigen::Vector3f(0.01f, 0.01f, 0.01f), Rgb(0, 100, 255));
  cloud.Add(Eigen::Vector3f(0.02f, 0.02f, 0.02f), Rgb(1, 101, 255));
  cloud.Add(Eigen::Vector3f(0.05f, 0.01f, 0.01f), Rgb(9, 9, 9));
  const PointCloud down = VoxelDownsample(cloud);
  ASSERT_EQ(down.size(), 2u);
  EXPECT_EQ(down.colors[0], Rgb(1, 101, 255));  // 0.5 and 100.5 round away from zero
  EXPECT_EQ(down.colors[1], Rgb(9, 9, 9));
}

TEST(VoxelGrid, IsExactlyIdempotentAndIndependentOfInputOrder) {
  PointCloud cloud = RandomCloud(50000, 2, 2.0f);
  const PointCloud once = VoxelDownsample(cloud);
  const PointCloud twice = VoxelDownsample(once);
  ASSERT_EQ(once.size(), twice.size());
  EXPECT_EQ(once.positions, twice.positions);
  EXPECT_EQ(once.colors, twice.colors);

  // Reversing the input only changes the summation order inside a voxel.
  std::reverse(cloud.positions.begin(), cloud.positions.end());
  std::reverse(cloud.colors.begin(), cloud.colors.end());
  const PointCloud reversed = VoxelDownsample(cloud);
  ASSERT_EQ(reversed.size(), once.size());
  for (size_t i = 0; i < once.size(); ++i) EXPECT_LT((reversed.positions[i] - once.positions[i]).norm(), 1e-6f);
}

TEST(VoxelGrid, KeepsPointsOnVoxelBoundariesAndNegativeCoordinates) {
  PointCloud cloud;
  for (int i = -3; i <= 3; ++i) cloud.Add(Eigen::Vector3f(0.25f * i, 0.0f, 0.0f), Rgb(1, 2, 3));
  VoxelGridOptions options;
  options.voxel_size = 0.25;
  const PointCloud down = VoxelDownsample(cloud, options);
  ASSERT_EQ(down.size(), 7u);
  for (int i = 0; i < 7; ++i) EXPECT_FLOAT_EQ(down.positions[i].x(), 0.25f * (i - 3));
}

TEST(VoxelGrid, HandlesEmptyAndUncolouredClouds) {
  EXPECT_TRUE(VoxelDownsample(PointCloud()).empty());
  PointCloud cloud = RandomCloud(100, 3, 1.0f);
  cloud.colors.clear();
  const PointCloud down = VoxelDownsample(cloud);
  EXPECT_FALSE(down.HasColors());
  EXPECT_GT(down.size(), 0u);
}

TEST(VoxelGrid, RejectsBadInput) {
  PointCloud cloud = RandomCloud(10, 4, 1.0f);
  cloud.positions[7].y() = std::nanf("");
  EXPECT_THROW(VoxelDownsample(cloud), InputError);
  cloud.positions[7].y() = 1e9f;
  EXPECT_THROW(VoxelDownsample(cloud), InputError);  // 2^21 voxels of 3 cm is 63 km
  cloud.positions[7].y() = 0.0f;
  cloud.colors.pop_back();
  EXPECT_THROW(VoxelDownsample(cloud), InputError);
  VoxelGridOptions options;
  options.voxel_size = 0.0;
  EXPECT_THROW(VoxelDownsample(RandomCloud(10, 4, 1.0f), options), OptionsError);
}

TEST(Crop, KeepsExactlyThePointsInsideARotatedBoxInOrder) {
  const PointCloud cloud = RandomCloud(20000, 5, 2.0f);
  Box3 box;
  box.center = Eigen::Vector3d(0.3, -0.2, 0.1);
  box.size = Eigen::Vector3d(1.5, 0.7, 0.8);
  box.yaw = 0.7;
  const std::vector<size_t> inside = PointsInBox(cloud, box);
  size_t expected = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d local = box.ToBoxFrame(cloud.positions[i].cast<double>());
    const bool in = std::abs(local.x()) <= 0.75 && std::abs(local.y()) <= 0.35 && std::abs(local.z()) <= 0.4;
    expected += in;
  }
  EXPECT_EQ(inside.size(), expected);
  EXPECT_TRUE(std::is_sorted(inside.begin(), inside.end()));
  const PointCloud cropped = CropToBox(cloud, box);
  ASSERT_EQ(cropped.size(), inside.size());
  for (size_t k = 0; k < inside.size(); ++k) {
    EXPECT_EQ(cropped.positions[k], cloud.positions[inside[k]]);
    EXPECT_EQ(cropped.colors[k], cloud.colors[inside[k]]);
  }
  // Cropping again by the same box changes nothing; a box holding everything keeps everything.
  EXPECT_EQ(CropToBox(cropped, box).size(), cropped.size());
  Box3 all;
  all.size = Eigen::Vector3d(4.0, 4.0, 2.0);
  EXPECT_EQ(CropToBox(cloud, all).size(), cloud.size());
}

TEST(Crop, IncludesPointsExactlyOnFaces) {
  PointCloud cloud;
  cloud.Add(Eigen::Vector3f(0.5f, 0.0f, 0.0f), Rgb(0, 0, 0));
  cloud.Add(Eigen::Vector3f(0.5001f, 0.0f, 0.0f), Rgb(0, 0, 0));
  Box3 box;
  EXPECT_EQ(PointsInBox(cloud, box), (std::vector<size_t>{0}));
}

}  // namespace
}  // namespace smnet

namespace smnet {
namespace {

TEST(VoxelGridAccumulator, StreamingEqualsDownsamplingEverything) {
  PointCloud all;
  VoxelGridAccumulator accumulator;
  for (uint32_t part = 0; part < 5; ++part) {
    const PointCloud cloud = RandomCloud(8000, 20 + part, 1.5f);
    accumulator.Add(cloud);
    all.Append(cloud);
  }
  const PointCloud streamed = accumulator.Result();
  const PointCloud batch = VoxelDownsample(all);
  ASSERT_EQ(streamed.size(), batch.size());
  EXPECT_EQ(accumulator.num_voxels(), batch.size());
  for (size_t i = 0; i < batch.size(); ++i) {
    EXPECT_LT((streamed.positions[i] - batch.positions[i]).norm(), 1e-5f);
    EXPECT_LE((streamed.colors[i].cast<int>() - batch.colors[i].cast<int>()).cwiseAbs().maxCoeff(), 1);
  }
}

TEST(VoxelGridAccumulator, RejectedCloudsLeaveTheGridUntouched) {
  VoxelGridAccumulator accumulator;
  accumulator.Add(RandomCloud(100, 30, 1.0f));
  const size_t before = accumulator.num_voxels();
  PointCloud bad = RandomCloud(100, 31, 1.0f);
  bad.positions[50].x() = 1e9f;
  EXPECT_THROW(accumulator.Add(bad), InputError);
  bad.positions[50].x() = std::nanf("");
  EXPECT_THROW(accumulator.Add(bad), InputError);
  PointCloud uncoloured = RandomCloud(10, 32, 1.0f);
  uncoloured.colors.clear();
  EXPECT_THROW(accumulator.Add(uncoloured), InputError);
  EXPECT_EQ(accumulator.num_voxels(), before);
}

}  // namespace
}  // namespace smnet
