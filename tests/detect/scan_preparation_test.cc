#include "server/detect/scan_preparation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/point_cloud_ops.h"
#include "common/rigid_transform.h"
#include "tests/testing/synthetic.h"

namespace smnet::detect {
namespace {

// A 6 x 5 m room every `spacing` metres: floor at z = 0, four 2.6 m walls and a 2 x 1 m table top at 0.75 m.
PointCloud MakeRoom(double spacing) {
  PointCloud cloud = testing::MakeWalledCloud({{{0, 0}, {6, 0}}, {{6, 0}, {6, 5}}, {{6, 5}, {0, 5}}, {{0, 5}, {0, 0}}},
                                              {0, 0}, {6, 5}, [](double, double) { return true; }, spacing);
  Box3 table;
  table.center = Eigen::Vector3d(3.0, 2.5, 0.375);
  table.size = Eigen::Vector3d(2.0, 1.0, 0.75);
  testing::AddBoxSurface(table, spacing, Rgb(90, 60, 30), &cloud);
  return cloud;
}

Rigid3d Tilt(double degrees, const Eigen::Vector3d& axis) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized())), Eigen::Vector3d(0.3, -0.2, 0.45));
}

// Brute force: the median over every point of the distance to its nearest other distinct point.
double BruteMedianSpacing(const PointCloud& cloud) {
  std::vector<double> nearest;
  for (size_t i = 0; i < cloud.size(); ++i) {
    double best = 1e9;
    for (size_t j = 0; j < cloud.size(); ++j) {
      const double d = (cloud.positions[i] - cloud.positions[j]).norm();
      if (j != i && d > 0.0) best = std::min(best, d);
    }
    nearest.push_back(best);
  }
  std::nth_element(nearest.begin(), nearest.begin() + static_cast<std::ptrdiff_t>(nearest.size() / 2), nearest.end());
  return nearest[nearest.size() / 2];
}

// The points of `cloud` (position and colour) in lexicographic order, to compare clouds as sets.
std::vector<std::array<float, 6>> SortedPoints(const PointCloud& cloud) {
  std::vector<std::array<float, 6>> points;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.positions[i];
    const Rgb c = cloud.HasColors() ? cloud.colors[i] : Rgb(0, 0, 0);
    points.push_back({p.x(), p.y(), p.z(), static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2])});
  }
  std::sort(points.begin(), points.end());
  return points;
}

// The points of `cloud` keyed by their `voxel` (one point each after VoxelDownsample), to compare clouds
// whose voxel means were summed in another order.
std::map<std::array<int, 3>, std::pair<Eigen::Vector3f, Rgb>> ByVoxel(const PointCloud& cloud, double voxel) {
  std::map<std::array<int, 3>, std::pair<Eigen::Vector3f, Rgb>> points;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.positions[i];
    const auto cell = [voxel](float v) { return static_cast<int>(std::floor(v / voxel)); };
    const std::array<int, 3> key = {cell(p.x()), cell(p.y()), cell(p.z())};
    EXPECT_TRUE(points.emplace(key, std::make_pair(p, cloud.colors[i])).second) << "two points in one voxel";
  }
  return points;
}

// Brute force: every point, then every segment of points at most `reach` apart cut into pieces of at most
// `step`, with blended colours.
PointCloud BruteFill(const PointCloud& cloud, double reach, double step) {
  PointCloud filled = cloud;
  for (size_t i = 0; i < cloud.size(); ++i) {
    for (size_t j = i + 1; j < cloud.size(); ++j) {
      const Eigen::Vector3f d = cloud.positions[j] - cloud.positions[i];
      if (d.squaredNorm() > static_cast<float>(reach * reach) || d.squaredNorm() == 0.0f) continue;
      const int pieces = static_cast<int>(std::ceil(d.norm() / step));
      for (int k = 1; k < pieces; ++k) {
        const float t = static_cast<float>(k) / static_cast<float>(pieces);
        const Eigen::Vector3f c = (1.0f - t) * cloud.colors[i].cast<float>() + t * cloud.colors[j].cast<float>();
        filled.Add(cloud.positions[i] + t * d, (c.array() + 0.5f).cast<uint8_t>().matrix());
      }
    }
  }
  return filled;
}

TEST(ScanPreparation, FillBetweenNeighboursMatchesBruteForce) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 300; ++i) {
    cloud.Add(Eigen::Vector3f(u(rng), u(rng), 0.3f * u(rng)), Rgb(static_cast<uint8_t>(255 * u(rng)), 0, 90));
  }
  cloud.Add(cloud.positions[7], cloud.colors[7]);  // a duplicate adds no segment to its twin
  const PointCloud fast = FillBetweenNeighbours(cloud, 0.12, 0.03);
  const PointCloud slow = BruteFill(cloud, 0.12, 0.03);
  ASSERT_GT(slow.size(), 3 * cloud.size());
  EXPECT_EQ(SortedPoints(fast), SortedPoints(slow));
  // The cloud's own points come first, and a cloud without colours stays without.
  for (size_t i = 0; i < cloud.size(); ++i) EXPECT_EQ(fast.positions[i], cloud.positions[i]);
  cloud.colors.clear();
  const PointCloud plain = FillBetweenNeighbours(cloud, 0.12, 0.03);
  EXPECT_FALSE(plain.HasColors());
  EXPECT_EQ(plain.size(), fast.size());
}

TEST(ScanPreparation, MedianSpacingMatchesBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 300; ++i) cloud.Add(Eigen::Vector3f(u(rng), u(rng), 0.2f * u(rng)), Rgb(1, 2, 3));
  EXPECT_NEAR(MedianSpacing(cloud, 1000, 0.5), BruteMedianSpacing(cloud), 1e-6);
}

TEST(ScanPreparation, MedianSpacingMatchesBruteForceAtEveryDensityAndCapsAtMaxDistance) {
  // From clouds much denser than the finest search cells (max_distance / 8) to sparser than max_distance,
  // with a dense cluster in a sparse cloud and duplicated points.
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (const float extent : {0.05f, 0.3f, 1.0f, 3.0f, 20.0f}) {
    PointCloud cloud;
    for (int i = 0; i < 400; ++i) cloud.Add(extent * Eigen::Vector3f(u(rng), u(rng), 0.5f * u(rng)), Rgb(1, 2, 3));
    for (int i = 0; i < 150; ++i) cloud.Add(Eigen::Vector3f(0.01f * u(rng), 0.01f * u(rng), 0.0f), Rgb(1, 2, 3));
    for (int i = 0; i < 50; ++i) cloud.Add(cloud.positions[static_cast<size_t>(i)], Rgb(1, 2, 3));
    const double max_distance = 0.25;
    EXPECT_NEAR(MedianSpacing(cloud, 1000, max_distance), std::min(BruteMedianSpacing(cloud), max_distance), 1e-6)
        << "extent " << extent;
  }
}

// Brute force: the whole cloud at once, as the preparation is defined: keep the points between the floor
// and the ceiling, average voxels, then keep the points with min_neighbours others within `radius`.
PointCloud ReferencePreparation(const PointCloud& cloud, double floor_z, const ScanPreparationOptions& options,
                                double radius) {
  PointCloud band;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const float z = cloud.positions[i].z();
    if (z >= static_cast<float>(floor_z - options.max_below_floor) && z <= static_cast<float>(floor_z + options.max_height)) {
      band.Add(cloud.positions[i], cloud.colors[i]);
    }
  }
  VoxelGridOptions grid;
  grid.voxel_size = options.voxel_size;
  const PointCloud voxels = VoxelDownsample(band, grid);
  const float r2 = static_cast<float>(radius * radius);
  std::vector<size_t> keep;
  for (size_t i = 0; i < voxels.size(); ++i) {
    int found = 0;
    for (size_t j = 0; j < voxels.size(); ++j) {
      if (j != i && (voxels.positions[j] - voxels.positions[i]).squaredNorm() <= r2) ++found;
    }
    if (found >= options.min_neighbours) keep.push_back(i);
  }
  return voxels.Select(keep);
}

// A flat floor at z = 0, a dense clump straddling a cell border (several points per voxel), sparse points
// in the air (some isolated), and points below the floor and above the ceiling.
PointCloud MakeClutter() {
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 2500; ++i) cloud.Add(Eigen::Vector3f(4.5f * u(rng), 3.5f * u(rng), 0.0f), Rgb(100, 100, 100));
  for (int i = 0; i < 1200; ++i) {
    cloud.Add(Eigen::Vector3f(1.85f + 0.3f * u(rng), 0.9f + 0.3f * u(rng), 0.4f + 0.3f * u(rng)),
              Rgb(static_cast<uint8_t>(255 * u(rng)), 20, 30));
  }
  for (int i = 0; i < 60; ++i) cloud.Add(Eigen::Vector3f(4.5f * u(rng), 3.5f * u(rng), 2.5f * u(rng)), Rgb(0, 0, 200));
  for (int i = 0; i < 10; ++i) cloud.Add(Eigen::Vector3f(4.5f * u(rng), 3.5f * u(rng), -0.5f), Rgb(0, 200, 0));
  for (int i = 0; i < 10; ++i) cloud.Add(Eigen::Vector3f(4.5f * u(rng), 3.5f * u(rng), 3.5f), Rgb(0, 200, 0));
  return cloud;
}

TEST(ScanPreparation, CellByCellEqualsTheWholeCloudAtOnceWhateverTheCellsAndPartOrder) {
  const PointCloud cloud = MakeClutter();
  ScanPreparationOptions options;
  // An isolation radius above twice the largest spacing, so that it is one radius for every cell.
  options.outlier_radius = 0.25;
  options.fill_above_spacing = 0.0;  // the reference does not fill; filled cells have the test below
  const ScanFrame frame = EstimateScanFrame(cloud, options, 1);
  ASSERT_FALSE(frame.levelled);
  const auto want = SortedPoints(ReferencePreparation(cloud, frame.floor_z, options, 0.25));
  ASSERT_GT(want.size(), 2000u);
  for (double cell : {0.5, 1.0, 2.0, 10.0}) {
    SCOPED_TRACE(cell);
    options.cell_size = cell;
    const PreparedScan scan = PrepareScan(cloud, frame, options);
    EXPECT_EQ(SortedPoints(scan.cloud), want);
    EXPECT_EQ(scan.dropped_below_floor, 10);
    EXPECT_EQ(scan.dropped_above_ceiling, 10);
    EXPECT_GT(scan.dropped_isolated, 0);
  }
  // Parts added in any order: each cell's points follow the parts' order, so the cells come out the same.
  options.cell_size = 1.0;
  ScanCells whole(frame, options), shuffled(frame, options);
  whole.Add(0, cloud);
  std::vector<std::vector<size_t>> parts(5);
  for (size_t i = 0; i < cloud.size(); ++i) parts[i * parts.size() / cloud.size()].push_back(i);
  for (uint32_t k : {3u, 0u, 4u, 1u, 2u}) shuffled.Add(k, cloud.Select(parts[k]));
  ASSERT_EQ(shuffled.Keys().size(), whole.Keys().size());
  for (const CellKey& key : whole.Keys()) {
    const PreparedCell a = PrepareCell(whole.Region(key), key, frame, options);
    const PreparedCell b = PrepareCell(shuffled.Region(key), key, frame, options);
    ASSERT_EQ(a.cloud.size(), b.cloud.size());
    for (size_t i = 0; i < a.cloud.size(); ++i) {
      EXPECT_EQ(a.cloud.positions[i], b.cloud.positions[i]);
      EXPECT_EQ(a.cloud.colors[i], b.cloud.colors[i]);
    }
  }
  // Replacing a part by an empty one takes its points out of every cell.
  const std::vector<CellKey> changed = shuffled.Add(4, PointCloud());
  EXPECT_FALSE(changed.empty());
}

TEST(ScanPreparation, AFilledScanCellByCellEqualsItInOneCell) {
  // A room 10 cm apart is filled; its 6 x 5 m fit one 10 m cell, which is the whole cloud at once.
  const PointCloud cloud = MakeRoom(0.1);
  ScanPreparationOptions options;
  options.outlier_radius = 0.25;  // one isolation radius for every cell, as above
  const ScanFrame frame = EstimateScanFrame(cloud, options, 1);
  options.cell_size = 10.0;
  const PreparedScan whole = PrepareScan(cloud, frame, options);
  ASSERT_GT(whole.cloud.size(), 3 * cloud.size());
  const auto want = ByVoxel(whole.cloud, options.voxel_size);
  for (double cell : {0.5, 1.0, 2.0}) {
    SCOPED_TRACE(cell);
    options.cell_size = cell;
    const auto got = ByVoxel(PrepareScan(cloud, frame, options).cloud, options.voxel_size);
    ASSERT_EQ(got.size(), want.size());
    for (const auto& [key, point] : want) {
      const auto it = got.find(key);
      ASSERT_NE(it, got.end());
      EXPECT_LT((it->second.first - point.first).norm(), 1e-4f);
      EXPECT_LE((it->second.second.cast<int>() - point.second.cast<int>()).cwiseAbs().maxCoeff(), 1);
    }
  }
}

TEST(ScanPreparation, FloorGapComparesFloorsOverAnExtent) {
  ScanFrame a, b;
  a.floor_z = 0.0;
  b.floor_z = 0.015;
  EXPECT_NEAR(a.FloorGap(b, {0.0, 0.0}, {10.0, 10.0}), 0.015, 1e-12);
  // Two tilted floors that cross: equal in the middle, apart at the corners.
  a.levelled = b.levelled = true;
  a.floor_normal = Eigen::Vector3d(0.05, 0.0, 1.0).normalized();
  a.floor_offset = a.floor_normal.dot(Eigen::Vector3d(5.0, 0.0, 0.0));
  b.floor_normal = Eigen::Vector3d(0.04, 0.0, 1.0).normalized();
  b.floor_offset = b.floor_normal.dot(Eigen::Vector3d(5.0, 0.0, 0.0));
  EXPECT_NEAR(a.FloorGap(b, {0.0, 0.0}, {10.0, 10.0}), 0.05, 1e-3);
  b.levelled = false;
  EXPECT_TRUE(std::isinf(a.FloorGap(b, {0.0, 0.0}, {10.0, 10.0})));
}

TEST(ScanPreparation, FindsTheFloorAndKeepsATourAsItIs) {
  VoxelGridOptions grid;
  const PointCloud tour = VoxelDownsample(MakeRoom(0.02), grid);
  const PreparedScan scan = PrepareScan(tour, {}, 1);
  EXPECT_FALSE(scan.frame.levelled);
  EXPECT_NEAR(scan.frame.floor_z, 0.0, 0.015);
  EXPECT_EQ(scan.dropped_isolated, 0);
  // The same points, cell by cell.
  EXPECT_EQ(SortedPoints(scan.cloud), SortedPoints(tour));
}

TEST(ScanPreparation, TheFloorIsTheLowestLargePlaneNotTheLargest) {
  // A floor seen only in a strip under a large, fully seen platform: the platform holds more points.
  PointCloud cloud;
  for (double x = 0; x < 6; x += 0.03) {
    for (double y = 0; y < 5; y += 0.03) {
      cloud.Add(Eigen::Vector3f(x, y, 0.9f), Rgb(50, 50, 50));
      if (y < 1.5) cloud.Add(Eigen::Vector3f(x, y, 0.0f), Rgb(90, 90, 90));
    }
  }
  const PreparedScan scan = PrepareScan(cloud, {}, 1);
  EXPECT_NEAR(scan.frame.floor_z, 0.0, 0.01);
}

TEST(ScanPreparation, LevelsATiltedScanAndMapsBoxesBack) {
  VoxelGridOptions grid;
  const PointCloud room = VoxelDownsample(MakeRoom(0.02), grid);
  const Rigid3d tilted_from_room = Tilt(4.0, Eigen::Vector3d(1.0, 0.5, 0.0));
  const PreparedScan scan = PrepareScan(tilted_from_room.Apply(room), {}, 1);
  ASSERT_TRUE(scan.frame.levelled);
  EXPECT_NEAR(scan.frame.tilt_degrees, 4.0, 0.2);
  // Levelled, the floor is flat: the table top (0.75 m above it) is level too.
  const Eigen::Vector3d table = scan.frame.levelled_from_scan * (tilted_from_room * Eigen::Vector3d(3.0, 2.5, 0.75));
  int top = 0;
  for (const Eigen::Vector3f& p : scan.cloud.positions) {
    if (std::abs(p.x() - table.x()) < 0.8 && std::abs(p.y() - table.y()) < 0.3 && p.z() > scan.frame.floor_z + 0.5) {
      EXPECT_NEAR(p.z() - scan.frame.floor_z, 0.75, 0.04);
      ++top;
    }
  }
  EXPECT_GT(top, 500);
  // A box round-trips through the levelled frame, its heading within the projection's error; its centre
  // keeps its height above the floor.
  Box3 box;
  box.center = tilted_from_room * Eigen::Vector3d(2.0, 1.0, 0.4);
  box.size = Eigen::Vector3d(0.5, 0.6, 0.8);
  box.yaw = 0.7;
  const Box3 levelled = ToLevelledFrame(scan.frame, box);
  EXPECT_NEAR(levelled.center.z() - scan.frame.floor_z, 0.4, 0.03);
  const Box3 back = ToScanFrame(scan.frame, levelled);
  EXPECT_LT((back.center - box.center).norm(), 1e-6);
  EXPECT_NEAR(back.yaw, box.yaw, 0.005);
}

TEST(ScanPreparation, DropsIsolatedPointsAndPointsBelowTheFloorOrAboveTheCeiling) {
  VoxelGridOptions grid;
  PointCloud cloud = VoxelDownsample(MakeRoom(0.02), grid);
  const size_t room = cloud.size();
  cloud.Add(Eigen::Vector3f(3.0f, 2.0f, 1.8f), Rgb(255, 0, 0));    // a stray point in the air
  cloud.Add(Eigen::Vector3f(1.0f, 1.0f, -0.8f), Rgb(255, 0, 0));   // a reflection below the floor
  for (int i = 0; i < 50; ++i) cloud.Add(Eigen::Vector3f(2.0f + 0.03f * i, 2.0f, 3.6f), Rgb(0, 0, 255));  // above 3 m
  const PreparedScan scan = PrepareScan(cloud, {}, 1);
  EXPECT_EQ(scan.dropped_below_floor, 1);
  EXPECT_EQ(scan.dropped_above_ceiling, 50);
  EXPECT_EQ(scan.dropped_isolated, 1);
  EXPECT_EQ(scan.cloud.size(), room);
}

TEST(ScanPreparation, AveragesDenseScansInTheTrainingVoxelsAndFillsSparseOnes) {
  VoxelGridOptions grid;
  const size_t reference = VoxelDownsample(MakeRoom(0.01), grid).size();
  for (double spacing : {0.01, 0.05, 0.1}) {
    SCOPED_TRACE(spacing);
    const PointCloud cloud = MakeRoom(spacing);
    const PreparedScan scan = PrepareScan(cloud, {}, 1);
    EXPECT_NEAR(scan.input_spacing, spacing, 0.25 * spacing);
    EXPECT_EQ(scan.prepared_points, static_cast<int64_t>(scan.cloud.size()));
    if (spacing < 0.03) {
      EXPECT_EQ(scan.cloud.size(), reference);
    } else if (spacing > ScanPreparationOptions().fill_above_spacing) {
      // Filled to about the training voxels' density, and only between samples: no prepared point lies
      // farther from a raw point than half the longest filled segment plus a voxel's diagonal (its mean
      // joins points near different samples), checked on every 7th.
      EXPECT_NEAR(static_cast<double>(scan.cloud.size()), static_cast<double>(reference), 0.2 * reference);
      EXPECT_EQ(scan.dropped_isolated, 0);
      EXPECT_TRUE(scan.filled);
      EXPECT_NEAR(scan.frame.spacing, spacing, 0.25 * spacing);
      const ScanPreparationOptions defaults;
      const float bound =
          static_cast<float>(0.5 * defaults.fill_reach * spacing + std::sqrt(3.0) * defaults.voxel_size);
      for (size_t i = 0; i < scan.cloud.size(); i += 7) {
        float nearest = std::numeric_limits<float>::infinity();
        for (const Eigen::Vector3f& q : cloud.positions) {
          nearest = std::min(nearest, (q - scan.cloud.positions[i]).norm());
        }
        ASSERT_LE(nearest, bound) << scan.cloud.positions[i].transpose();
      }
    } else {
      // About one point per voxel already (only the walls' bottom rows share voxels with the floor's edge):
      // nearly nothing merges, nothing is isolated.
      EXPECT_NEAR(static_cast<double>(scan.cloud.size()), static_cast<double>(cloud.size()), 0.03 * cloud.size());
      EXPECT_FALSE(scan.filled);
      EXPECT_NEAR(scan.frame.spacing, spacing, 0.25 * spacing);
      EXPECT_EQ(scan.dropped_isolated, 0);
    }
  }
}

TEST(ScanPreparation, BoxesRestOnTheFloorOrOnASurface) {
  const PointCloud room = MakeRoom(0.03);
  Box3 chair;
  chair.center = Eigen::Vector3d(1.0, 1.0, 0.45);
  chair.size = Eigen::Vector3d(0.5, 0.5, 0.9);
  EXPECT_TRUE(RestsOnSupport(room, 0.0, chair, true, 0.3));
  chair.center.z() = 1.9;  // "a chair" 1.45 m above the floor
  EXPECT_FALSE(RestsOnSupport(room, 0.0, chair, true, 0.3));
  // A small object on the table top (0.75 m) rests on it; the same object beside the table, in the air, not.
  Box3 cup;
  cup.size = Eigen::Vector3d(0.2, 0.2, 0.3);
  cup.center = Eigen::Vector3d(3.2, 2.4, 0.75 + 0.15 + 0.05);
  EXPECT_TRUE(RestsOnSupport(room, 0.0, cup, false, 0.3));
  EXPECT_FALSE(RestsOnSupport(room, 0.0, cup, true, 0.3));
  cup.center.x() = 1.0;
  EXPECT_FALSE(RestsOnSupport(room, 0.0, cup, false, 0.3));
  cup.center.z() = 0.2;  // near the floor
  EXPECT_TRUE(RestsOnSupport(room, 0.0, cup, false, 0.3));
}

TEST(ScanPreparation, OptionsNameTheBadField) {
  ScanPreparationOptions options;
  options.voxel_size = 0.001;
  try {
    options.Check();
    FAIL() << "expected OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find("voxel_size"), std::string::npos) << e.what();
  }
  options = {};
  options.max_height = -1.0;
  EXPECT_THROW(options.Check(), OptionsError);
  options = {};
  options.fill_above_spacing = 0.02;  // below the voxels: every tour would be filled
  try {
    options.Check();
    FAIL() << "expected OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_NE(std::string(e.what()).find("fill_above_spacing"), std::string::npos) << e.what();
  }
  options = {};
  options.fill_reach = 5.0;
  EXPECT_THROW(options.Check(), OptionsError);
}

}  // namespace
}  // namespace smnet::detect
