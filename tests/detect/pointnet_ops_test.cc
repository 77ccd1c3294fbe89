#include "server/detect/pointnet_ops.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace smnet::detect {
namespace {

using Xyz = std::vector<float>;

const float* Point(const Xyz& xyz, int i) { return xyz.data() + 3 * static_cast<size_t>(i); }
int Size(const Xyz& xyz) { return static_cast<int>(xyz.size() / 3); }

// Squared distance summed x, y, z, as the reference kernels compute it.
float D2(const float* a, const float* b) {
  const float dx = a[0] - b[0];
  const float dy = a[1] - b[1];
  const float dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

Xyz UniformBox(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Xyz xyz;
  for (int i = 0; i < n; ++i) {
    xyz.push_back(4.0f * u(rng));
    xyz.push_back(4.0f * u(rng));
    xyz.push_back(3.0f * u(rng));
  }
  return xyz;
}

// Five tight Gaussian blobs (2 cm sigma) in a 2 m box: dense cells next to empty space.
Xyz Clustered(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  std::vector<float> blobs;
  for (int i = 0; i < 15; ++i) blobs.push_back(u(rng));
  std::uniform_int_distribution<int> pick(0, 4);
  Xyz xyz;
  for (int i = 0; i < n; ++i) {
    const int b = pick(rng);
    for (int a = 0; a < 3; ++a) xyz.push_back(blobs[3 * b + a] + noise(rng));
  }
  return xyz;
}

// Every point is one of six positions, so most distances tie at 0.
Xyz Duplicates(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Xyz sites = UniformBox(6, seed + 1000);
  std::uniform_int_distribution<int> pick(0, 5);
  Xyz xyz;
  for (int i = 0; i < n; ++i) {
    const float* p = Point(sites, pick(rng));
    xyz.insert(xyz.end(), p, p + 3);
  }
  return xyz;
}

// All points on the plane z = 0.75: a grid with one cell along z.
Xyz Plane(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  Xyz xyz;
  for (int i = 0; i < n; ++i) {
    xyz.push_back(u(rng));
    xyz.push_back(u(rng));
    xyz.push_back(0.75f);
  }
  return xyz;
}

// All points on the line y = -0.5, z = 1.25.
Xyz Line(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 3.0f);
  Xyz xyz;
  for (int i = 0; i < n; ++i) {
    xyz.push_back(u(rng));
    xyz.push_back(-0.5f);
    xyz.push_back(1.25f);
  }
  return xyz;
}

// Coordinates are multiples of 0.25 in [0, 1.5]: squared distances are exact, so many tie exactly and
// many fall exactly on radii 0.25 and 0.5.
Xyz Lattice(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> step(0, 6);
  Xyz xyz;
  for (int i = 0; i < 3 * n; ++i) xyz.push_back(0.25f * step(rng));
  return xyz;
}

struct Distribution {
  const char* name;
  Xyz (*make)(int, uint64_t);
};

const std::vector<Distribution>& Distributions() {
  static const std::vector<Distribution> distributions = {{"uniform", UniformBox}, {"clustered", Clustered},
                                                          {"duplicates", Duplicates}, {"plane", Plane},
                                                          {"line", Line}, {"lattice", Lattice}};
  return distributions;
}

// Queries for a cloud: some of its own points (every 7th), points in a box 1 m wider than the cloud's
// box on each side, and a few far away (which have nothing in range of any radius here).
Xyz Queries(const Xyz& xyz, int num_random, uint64_t seed) {
  Xyz queries;
  for (int i = 0; i < Size(xyz); i += 7) queries.insert(queries.end(), Point(xyz, i), Point(xyz, i) + 3);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 5.0f);
  for (int i = 0; i < 3 * num_random; ++i) queries.push_back(u(rng));
  for (const float far : {40.0f, -25.0f}) queries.insert(queries.end(), {far, 0.5f * far, 1.0f});
  return queries;
}

// Brute-force FPS, the textbook loop: every point's distance to the nearest pick, lowered after each
// pick, and the first point at the largest one.
std::vector<int32_t> ReferenceFps(const Xyz& xyz, int num_samples, int start) {
  std::vector<float> nearest(Size(xyz), std::numeric_limits<float>::infinity());
  std::vector<int32_t> picks = {start};
  while (static_cast<int>(picks.size()) < num_samples) {
    int32_t best_index = 0;
    float best = -1.0f;
    for (int i = 0; i < Size(xyz); ++i) {
      nearest[i] = std::min(nearest[i], D2(Point(xyz, i), Point(xyz, picks.back())));
      if (nearest[i] > best) {
        best = nearest[i];
        best_index = i;
      }
    }
    picks.push_back(best_index);
  }
  return picks;
}

// Brute-force ball query as the reference kernel: the first k in index order with d2 < r^2, padded with
// the first; with none in range, the nearest point (lowest index on ties) repeated.
std::vector<int32_t> ReferenceBallQuery(const Xyz& xyz, const Xyz& centres, float radius, int k) {
  std::vector<int32_t> out;
  for (int j = 0; j < Size(centres); ++j) {
    std::vector<int32_t> row;
    int32_t nearest = 0;
    for (int i = 0; i < Size(xyz); ++i) {
      const float d2 = D2(Point(centres, j), Point(xyz, i));
      if (d2 < radius * radius && static_cast<int>(row.size()) < k) row.push_back(i);
      if (d2 < D2(Point(centres, j), Point(xyz, nearest))) nearest = i;
    }
    if (row.empty()) row.push_back(nearest);
    row.resize(k, row[0]);
    out.insert(out.end(), row.begin(), row.end());
  }
  return out;
}

// Brute-force three nearest as the reference kernel: strict comparisons in index order.
void ReferenceThreeNearest(const Xyz& unknown, const Xyz& known, std::vector<int32_t>* idx,
                           std::vector<float>* dist2) {
  for (int j = 0; j < Size(unknown); ++j) {
    float best[3] = {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                     std::numeric_limits<float>::infinity()};
    int32_t best_index[3] = {0, 0, 0};
    for (int i = 0; i < Size(known); ++i) {
      const float d = D2(Point(unknown, j), Point(known, i));
      int slot = 3;
      while (slot > 0 && d < best[slot - 1]) --slot;
      if (slot == 3) continue;
      for (int s = 2; s > slot; --s) {
        best[s] = best[s - 1];
        best_index[s] = best_index[s - 1];
      }
      best[slot] = d;
      best_index[slot] = i;
    }
    idx->insert(idx->end(), best_index, best_index + 3);
    dist2->insert(dist2->end(), best, best + 3);
  }
}

std::vector<int32_t> RunBallQuery(const Xyz& xyz, const Xyz& centres, float radius, int k) {
  std::vector<int32_t> out(static_cast<size_t>(Size(centres)) * k, -1);
  BallQuery(xyz.data(), Size(xyz), centres.data(), Size(centres), radius, k, out.data());
  return out;
}

TEST(PointnetOpsFps, MatchesBruteForceOnVariedClouds) {
  for (const Distribution& distribution : Distributions()) {
    for (const int n : {1, 2, 3, 17, 257, 1200}) {
      const Xyz xyz = distribution.make(n, 11 + n);
      for (const int num_samples : {1, std::min(n, 2), std::min(n, 300), n <= 17 ? n : 1}) {
        for (const int start : {0, n / 2, n - 1}) {
          SCOPED_TRACE(std::string(distribution.name) + " n=" + std::to_string(n) + " samples=" +
                       std::to_string(num_samples) + " start=" + std::to_string(start));
          EXPECT_EQ(FurthestPointSample(xyz.data(), n, num_samples, start), ReferenceFps(xyz, num_samples, start));
        }
      }
    }
  }
}

// Many picks on large clouds, where most leaves of the implementation are skipped at each step.
TEST(PointnetOpsFps, MatchesBruteForceOnLargeClouds) {
  for (const Distribution& distribution : Distributions()) {
    const Xyz xyz = distribution.make(20000, 13);
    SCOPED_TRACE(distribution.name);
    EXPECT_EQ(FurthestPointSample(xyz.data(), 20000, 2048, 123), ReferenceFps(xyz, 2048, 123));
  }
}

TEST(PointnetOpsFps, TiesGoToTheLowestIndex) {
  // All at the origin except 10, 300 and 550.
  Xyz xyz(3 * 600, 0.0f);
  xyz[3 * 10 + 1] = 2.0f;
  xyz[3 * 300] = 2.0f;
  xyz[3 * 550] = -2.0f;
  // From 0, the three are equally far (4); then 300 and 550 tie (4 < 8); then 550; then every point
  // is at distance 0 from the picks and the lowest index, 0, comes back.
  EXPECT_EQ(FurthestPointSample(xyz.data(), 600, 6, 0), (std::vector<int32_t>{0, 10, 300, 550, 0, 0}));
}

TEST(PointnetOpsFps, IdenticalPointsRepeatTheLowestIndexAfterTheStart) {
  const Xyz xyz = {1, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 3};
  EXPECT_EQ(FurthestPointSample(xyz.data(), 5, 4, 3), (std::vector<int32_t>{3, 0, 0, 0}));
}

TEST(PointnetOpsFps, PointsAtTheOriginAreCandidates) {
  // The CUDA kernel never picks points within 3 cm of the origin; here the origin is the farthest.
  const Xyz xyz = {5, 5, 5, 0, 0, 0, 4.5f, 5, 5, 0.01f, 0, 0};
  EXPECT_EQ(FurthestPointSample(xyz.data(), 4, 3, 0), (std::vector<int32_t>{0, 1, 2}));
}

TEST(PointnetOpsFps, PickDistancesNeverGrowAndBoundTheCoverage) {
  const Xyz xyz = UniformBox(1500, 5);
  const int num_samples = 120;
  const std::vector<int32_t> picks = FurthestPointSample(xyz.data(), 1500, num_samples, 7);
  ASSERT_EQ(static_cast<int>(picks.size()), num_samples);
  float previous = std::numeric_limits<float>::infinity();
  float min_pairwise = std::numeric_limits<float>::infinity();
  for (int s = 1; s < num_samples; ++s) {
    // The distance of pick s to the earlier picks is the covering radius of those picks.
    float pick_distance = std::numeric_limits<float>::infinity();
    for (int t = 0; t < s; ++t) pick_distance = std::min(pick_distance, D2(Point(xyz, picks[s]), Point(xyz, picks[t])));
    float coverage = 0.0f;
    for (int i = 0; i < Size(xyz); ++i) {
      float nearest = std::numeric_limits<float>::infinity();
      for (int t = 0; t < s; ++t) nearest = std::min(nearest, D2(Point(xyz, i), Point(xyz, picks[t])));
      coverage = std::max(coverage, nearest);
    }
    EXPECT_EQ(pick_distance, coverage) << "pick " << s;
    EXPECT_LE(pick_distance, previous) << "pick " << s;
    EXPECT_GT(pick_distance, 0.0f) << "pick " << s << " repeats a point";
    // So the minimum pairwise distance of the first s + 1 picks is exactly the last pick's distance.
    min_pairwise = std::min(min_pairwise, pick_distance);
    EXPECT_EQ(min_pairwise, pick_distance) << "pick " << s;
    previous = pick_distance;
  }
}

TEST(PointnetOpsFps, NonFinitePointsGiveIndicesInRange) {
  Xyz xyz = UniformBox(300, 3);
  xyz[3 * 5] = std::numeric_limits<float>::quiet_NaN();
  xyz[3 * 9 + 2] = std::numeric_limits<float>::infinity();
  for (const int32_t i : FurthestPointSample(xyz.data(), 300, 40, 0)) {
    EXPECT_GE(i, 0);
    EXPECT_LT(i, 300);
  }
}

TEST(PointnetOpsBallQuery, MatchesBruteForceOnVariedClouds) {
  for (const Distribution& distribution : Distributions()) {
    for (const int n : {1, 2, 3, 60, 1500}) {
      const Xyz xyz = distribution.make(n, 100 + n);
      const Xyz centres = Queries(xyz, 60, 200 + n);
      for (const float radius : {0.07f, 0.25f, 0.5f, 1.5f}) {
        for (const int k : {1, 5, 64}) {
          SCOPED_TRACE(std::string(distribution.name) + " n=" + std::to_string(n) + " radius=" +
                       std::to_string(radius) + " k=" + std::to_string(k));
          EXPECT_EQ(RunBallQuery(xyz, centres, radius, k), ReferenceBallQuery(xyz, centres, radius, k));
        }
      }
    }
  }
}

TEST(PointnetOpsBallQuery, ManyCentresInParallelMatchBruteForce) {
  const Xyz xyz = UniformBox(3000, 17);
  const Xyz centres = UniformBox(4000, 18);
  EXPECT_EQ(RunBallQuery(xyz, centres, 0.3f, 16), ReferenceBallQuery(xyz, centres, 0.3f, 16));
}

TEST(PointnetOpsBallQuery, TinyRadiusOnAWideCloudMatchesBruteForce) {
  // A far outlier stretches the box so that cells of the radius would be far too many.
  Xyz xyz = Duplicates(2000, 23);
  xyz.insert(xyz.end(), {1e6f, -3e5f, 2e4f});
  const Xyz centres = Queries(xyz, 50, 24);
  for (const float radius : {1e-3f, 0.2f}) {
    EXPECT_EQ(RunBallQuery(xyz, centres, radius, 8), ReferenceBallQuery(xyz, centres, radius, 8));
  }
}

TEST(PointnetOpsBallQuery, PointsExactlyOnTheRadiusAreOutside) {
  // d2 = 0.25 = radius^2 exactly for points 0 and 1: out, as the reference's d2 < r^2 has it.
  const Xyz xyz = {0.5f, 0, 0, 0, 0, -0.5f, 0.25f, 0, 0, 0, 0.4999f, 0};
  const Xyz centre = {0, 0, 0};
  EXPECT_EQ(RunBallQuery(xyz, centre, 0.5f, 4), (std::vector<int32_t>{2, 3, 2, 2}));
}

TEST(PointnetOpsBallQuery, EmptyNeighbourhoodRepeatsTheNearestPoint) {
  const Xyz xyz = {0, 0, 0, 1, 0, 0, 3, 0, 0};
  // (2, 0, 0) is 1 m from points 1 and 2: the lower index wins; the far centre is nearest to point 2.
  const Xyz centres = {2, 0, 0, 100, 50, -20};
  EXPECT_EQ(RunBallQuery(xyz, centres, 0.5f, 3), (std::vector<int32_t>{1, 1, 1, 2, 2, 2}));
}

TEST(PointnetOpsBallQuery, NonFiniteInputsGiveIndicesInRange) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  Xyz xyz = UniformBox(500, 31);
  xyz[3 * 4] = nan;
  xyz[3 * 8 + 1] = inf;
  xyz[3 * 12 + 2] = -inf;
  const Xyz centres = {nan, 0, 0, inf, inf, inf, -inf, 1, 1, 1, 1, 1};
  for (const int32_t i : RunBallQuery(xyz, centres, 0.3f, 8)) {
    EXPECT_GE(i, 0);
    EXPECT_LT(i, 500);
  }
  const Xyz all_nan(9, nan);
  for (const int32_t i : RunBallQuery(all_nan, centres, 0.3f, 2)) {
    EXPECT_GE(i, 0);
    EXPECT_LT(i, 3);
  }
}

TEST(PointnetOpsGroupPoints, GathersEveryChannelAtTheIndices) {
  const std::vector<float> features = {10, 11, 12, 13, 20, 21, 22, 23};
  const std::vector<int32_t> idx = {3, 0, 0, 1, 2, 3};
  std::vector<float> out(12);
  GroupPoints(features.data(), 2, 4, idx.data(), 2, 3, out.data());
  EXPECT_EQ(out, (std::vector<float>{13, 10, 10, 11, 12, 13, 23, 20, 20, 21, 22, 23}));
}

TEST(PointnetOpsGroupPoints, ManyChannelsInParallelGatherTheRightValues) {
  const int c = 40, n = 700, m = 300, k = 16;
  std::vector<float> features(static_cast<size_t>(c) * n);
  for (size_t i = 0; i < features.size(); ++i) features[i] = static_cast<float>(i);
  std::mt19937_64 rng(41);
  std::uniform_int_distribution<int32_t> pick(0, n - 1);
  std::vector<int32_t> idx(static_cast<size_t>(m) * k);
  for (int32_t& i : idx) i = pick(rng);
  std::vector<float> out(static_cast<size_t>(c) * m * k);
  GroupPoints(features.data(), c, n, idx.data(), m, k, out.data());
  for (int ch = 0; ch < c; ++ch) {
    for (size_t i = 0; i < idx.size(); ++i) {
      ASSERT_EQ(out[ch * idx.size() + i], static_cast<float>(ch * n + idx[i])) << ch << " " << i;
    }
  }
}

TEST(PointnetOpsThreeNearest, MatchesBruteForceOnVariedClouds) {
  for (const Distribution& distribution : Distributions()) {
    for (const int m : {3, 4, 50, 2000}) {
      const Xyz known = distribution.make(m, 300 + m);
      const Xyz unknown = Queries(known, 400, 400 + m);
      SCOPED_TRACE(std::string(distribution.name) + " m=" + std::to_string(m));
      std::vector<int32_t> idx(unknown.size());
      std::vector<float> dist2(unknown.size());
      ThreeNearest(unknown.data(), Size(unknown), known.data(), m, idx.data(), dist2.data());
      std::vector<int32_t> expected_idx;
      std::vector<float> expected_dist2;
      ReferenceThreeNearest(unknown, known, &expected_idx, &expected_dist2);
      EXPECT_EQ(idx, expected_idx);
      EXPECT_EQ(dist2, expected_dist2);
    }
  }
}

TEST(PointnetOpsThreeNearest, LargeKnownSetMatchesBruteForce) {
  const Xyz known = UniformBox(20000, 51);
  const Xyz unknown = UniformBox(1200, 52);
  std::vector<int32_t> idx(unknown.size());
  std::vector<float> dist2(unknown.size());
  ThreeNearest(unknown.data(), Size(unknown), known.data(), Size(known), idx.data(), dist2.data());
  std::vector<int32_t> expected_idx;
  std::vector<float> expected_dist2;
  ReferenceThreeNearest(unknown, known, &expected_idx, &expected_dist2);
  EXPECT_EQ(idx, expected_idx);
  EXPECT_EQ(dist2, expected_dist2);
}

TEST(PointnetOpsThreeNearest, TiesGoToTheLowerIndex) {
  const Xyz known = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, 0};
  const Xyz unknown = {0, 0, 0.001f};
  std::vector<int32_t> idx(3);
  std::vector<float> dist2(3);
  // Point 5 (the origin) is nearest; 4 (+z) is next; 0..3 tie and 0 wins.
  ThreeNearest(unknown.data(), 1, known.data(), 6, idx.data(), dist2.data());
  EXPECT_EQ(idx, (std::vector<int32_t>{5, 4, 0}));
  const Xyz same = {2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2};
  ThreeNearest(unknown.data(), 1, same.data(), 4, idx.data(), dist2.data());
  EXPECT_EQ(idx, (std::vector<int32_t>{0, 1, 2}));
}

TEST(PointnetOpsThreeNearest, NonFiniteInputsGiveIndicesInRange) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Xyz known = UniformBox(200, 61);
  known[3 * 2] = nan;
  known[3 * 7 + 1] = std::numeric_limits<float>::infinity();
  const Xyz unknown = {nan, nan, nan, 1, 1, 1, std::numeric_limits<float>::infinity(), 0, 0};
  std::vector<int32_t> idx(unknown.size());
  std::vector<float> dist2(unknown.size());
  ThreeNearest(unknown.data(), 3, known.data(), 200, idx.data(), dist2.data());
  for (const int32_t i : idx) {
    EXPECT_GE(i, 0);
    EXPECT_LT(i, 200);
  }
}

TEST(PointnetOpsThreeInterpolation, WeightsAreNormalisedInverseDistances) {
  const std::vector<float> dist2 = {1, 4, 16, 0, 0.25f, 9};
  std::vector<float> weight(6);
  ThreeInterpolationWeights(dist2.data(), 2, weight.data());
  // Distances 1, 2, 4: weights 4/7, 2/7, 1/7.
  EXPECT_NEAR(weight[0], 4.0f / 7, 1e-6f);
  EXPECT_NEAR(weight[1], 2.0f / 7, 1e-6f);
  EXPECT_NEAR(weight[2], 1.0f / 7, 1e-6f);
  // A coincident point (distance 0) takes all but ~1e-7 of the weight.
  EXPECT_NEAR(weight[3], 1.0f, 1e-6f);
}

TEST(PointnetOpsThreeInterpolation, WeightsSumToOneAndFavourTheNearest) {
  const Xyz known = Clustered(500, 71);
  const Xyz unknown = Queries(known, 300, 72);
  const int n = Size(unknown);
  std::vector<int32_t> idx(3 * n);
  std::vector<float> dist2(3 * n), weight(3 * n);
  ThreeNearest(unknown.data(), n, known.data(), 500, idx.data(), dist2.data());
  ThreeInterpolationWeights(dist2.data(), n, weight.data());
  for (int j = 0; j < n; ++j) {
    const float* w = weight.data() + 3 * j;
    EXPECT_NEAR(w[0] + w[1] + w[2], 1.0f, 1e-6f) << j;
    EXPECT_GE(w[0], w[1]) << j;
    EXPECT_GE(w[1], w[2]) << j;
    EXPECT_GT(w[2], 0.0f) << j;
  }
}

TEST(PointnetOpsThreeInterpolation, InterpolateIsTheWeightedSumOfTheIndexedFeatures) {
  const std::vector<float> features = {1, 2, 4, 8, -1, -2, -4, -8};
  const std::vector<int32_t> idx = {0, 1, 2, 3, 3, 0};
  const std::vector<float> weight = {0.5f, 0.25f, 0.25f, 0.5f, 0.25f, 0.25f};
  std::vector<float> out(4);
  ThreeInterpolate(features.data(), 2, 4, idx.data(), weight.data(), 2, out.data());
  EXPECT_EQ(out, (std::vector<float>{2.0f, 6.25f, -2.0f, -6.25f}));
}

// A linear field sampled at the known points is reproduced at every unknown point that coincides
// with a known one (up to the ~1e-7 weight that the 1e-8 distance offset leaves to the others), and
// elsewhere stays between the values at the three neighbours.
TEST(PointnetOpsThreeInterpolation, ReproducesALinearFieldAtKnownPoints) {
  const Xyz known = UniformBox(800, 81);
  const int m = 800;
  const auto field = [](int ch, const float* p) {
    return ch == 0 ? 2.0f * p[0] - p[1] + 0.5f * p[2] + 1.0f : -p[0] + 3.0f * p[2];
  };
  std::vector<float> features(2 * m);
  for (int ch = 0; ch < 2; ++ch) {
    for (int i = 0; i < m; ++i) features[ch * m + i] = field(ch, Point(known, i));
  }
  for (const bool coincident : {true, false}) {
    const Xyz unknown = coincident ? Queries(known, 0, 0) : UniformBox(500, 82);
    // Queries() ends with two far points; only the known points among them are checked as coincident.
    const int n = Size(unknown);
    const int num_coincident = coincident ? n - 2 : 0;
    std::vector<int32_t> idx(3 * n);
    std::vector<float> dist2(3 * n), weight(3 * n), out(2 * n);
    ThreeNearest(unknown.data(), n, known.data(), m, idx.data(), dist2.data());
    ThreeInterpolationWeights(dist2.data(), n, weight.data());
    ThreeInterpolate(features.data(), 2, m, idx.data(), weight.data(), n, out.data());
    for (int ch = 0; ch < 2; ++ch) {
      for (int j = 0; j < n; ++j) {
        const float value = out[ch * n + j];
        if (j < num_coincident) {
          EXPECT_NEAR(value, field(ch, Point(unknown, j)), 1e-5f) << ch << " " << j;
          continue;
        }
        float lo = std::numeric_limits<float>::infinity(), hi = -lo;
        for (int s = 0; s < 3; ++s) {
          lo = std::min(lo, features[ch * m + idx[3 * j + s]]);
          hi = std::max(hi, features[ch * m + idx[3 * j + s]]);
        }
        EXPECT_GE(value, lo - 1e-5f) << ch << " " << j;
        EXPECT_LE(value, hi + 1e-5f) << ch << " " << j;
      }
    }
  }
}

TEST(PointnetOpsDeathTest, RejectsProgrammerErrors) {
  const Xyz xyz = UniformBox(4, 1);
  std::vector<int32_t> out(16);
  std::vector<float> values(16);
  EXPECT_DEATH(FurthestPointSample(xyz.data(), 4, 5), "num_samples");
  EXPECT_DEATH(FurthestPointSample(xyz.data(), 4, -1), "num_samples");
  EXPECT_DEATH(FurthestPointSample(xyz.data(), 4, 2, 4), "start");
  EXPECT_DEATH(FurthestPointSample(xyz.data(), 4, 2, -1), "start");
  EXPECT_DEATH(FurthestPointSample(nullptr, 4, 2), "xyz");
  EXPECT_DEATH(BallQuery(xyz.data(), 4, xyz.data(), 1, 0.2f, 0, out.data()), "k >= 1");
  EXPECT_DEATH(BallQuery(xyz.data(), 0, xyz.data(), 1, 0.2f, 2, out.data()), "n >= 1");
  EXPECT_DEATH(BallQuery(xyz.data(), 4, xyz.data(), 1, 0.0f, 2, out.data()), "radius");
  EXPECT_DEATH(BallQuery(xyz.data(), 4, xyz.data(), 1, std::numeric_limits<float>::quiet_NaN(), 2, out.data()),
               "radius");
  EXPECT_DEATH(BallQuery(xyz.data(), 4, nullptr, 1, 0.2f, 2, out.data()), "centres");
  const std::vector<int32_t> bad_idx = {0, 4, 1};
  EXPECT_DEATH(GroupPoints(values.data(), 1, 4, bad_idx.data(), 1, 3, values.data()), "index");
  const std::vector<int32_t> negative_idx = {0, -1, 1};
  EXPECT_DEATH(GroupPoints(values.data(), 1, 4, negative_idx.data(), 1, 3, values.data()), "index");
  EXPECT_DEATH(ThreeNearest(xyz.data(), 1, xyz.data(), 2, out.data(), values.data()), "m >= 3");
  EXPECT_DEATH(ThreeInterpolate(values.data(), 1, 4, bad_idx.data(), values.data(), 1, values.data()), "index");
}

}  // namespace
}  // namespace smnet::detect
