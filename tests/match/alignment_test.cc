#include "server/match/alignment.h"

#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/SVD>

#include "common/error.h"

namespace smnet::match {
namespace {

using ::testing::HasSubstr;

constexpr double kDegrees = M_PI / 180.0;

struct Pairs {
  std::vector<Eigen::Vector3d> a, b;
  std::vector<char> moved;
  Yaw3d b_from_a;
};

// `n` object centroids in A over a 12 x 12 m area centred on the origin, the same in B after a random
// b_from_a with Gaussian noise of `noise` metres per axis, and `num_moved` of them (the first ones) moved
// in A by 1 to 4 m in a random horizontal direction before the transform.
Pairs MakePairs(int n, int num_moved, double noise, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, noise);
  Pairs pairs;
  pairs.b_from_a = Yaw3d((2.0 * unit(rng) - 1.0) * M_PI,
                         Eigen::Vector3d(20.0 * unit(rng) - 10.0, 20.0 * unit(rng) - 10.0, 0.4 * unit(rng) - 0.2));
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d a(12.0 * unit(rng) - 6.0, 12.0 * unit(rng) - 6.0, 1.5 * unit(rng));
    Eigen::Vector3d moved_a = a;
    if (k < num_moved) {
      const double angle = 2.0 * M_PI * unit(rng), distance = 1.0 + 3.0 * unit(rng);
      moved_a += distance * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0.0);
    }
    pairs.a.push_back(a);
    pairs.b.push_back(pairs.b_from_a * moved_a + Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
    pairs.moved.push_back(k < num_moved);
  }
  return pairs;
}

// The slow reference: every two-pair sample in turn (rotation as the argument of the quotient of the xy
// differences as complex numbers), the best by inlier count then squared error, then the refinement by a
// 2D Kabsch fit (SVD of the cross-covariance) repeated until the inliers stop changing, at most 10 times.
struct Reference {
  bool ok = false;
  Yaw3d b_from_a;
  std::vector<char> inliers;
};

Yaw3d ReferenceSample(const Pairs& p, int i, int j) {
  const std::complex<double> da(p.a[j].x() - p.a[i].x(), p.a[j].y() - p.a[i].y());
  const std::complex<double> db(p.b[j].x() - p.b[i].x(), p.b[j].y() - p.b[i].y());
  const double yaw = std::arg(db / da);
  const Yaw3d rotation(yaw, Eigen::Vector3d::Zero());
  return Yaw3d(yaw, ((p.b[i] - rotation * p.a[i]) + (p.b[j] - rotation * p.a[j])) / 2.0);
}

Yaw3d ReferenceFit(const Pairs& p, const std::vector<char>& use) {
  Eigen::Vector3d mean_a = Eigen::Vector3d::Zero(), mean_b = Eigen::Vector3d::Zero();
  double count = 0.0;
  for (size_t k = 0; k < p.a.size(); ++k) {
    if (use[k]) {
      mean_a += p.a[k];
      mean_b += p.b[k];
      count += 1.0;
    }
  }
  mean_a /= count;
  mean_b /= count;
  Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
  for (size_t k = 0; k < p.a.size(); ++k) {
    if (use[k]) h += (p.a[k] - mean_a).head<2>() * (p.b[k] - mean_b).head<2>().transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix2d d = Eigen::Matrix2d::Identity();
  d(1, 1) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Eigen::Matrix2d r = svd.matrixV() * d * svd.matrixU().transpose();
  const Yaw3d rotation(std::atan2(r(1, 0), r(0, 0)), Eigen::Vector3d::Zero());
  return Yaw3d(rotation.yaw, mean_b - rotation * mean_a);
}

std::vector<char> ReferenceInliers(const Pairs& p, const Yaw3d& t, double threshold, int* count, double* error) {
  std::vector<char> inliers(p.a.size(), 0);
  *count = 0;
  *error = 0.0;
  for (size_t k = 0; k < p.a.size(); ++k) {
    const double r = (p.b[k] - t * p.a[k]).norm();
    if (r <= threshold) {
      inliers[k] = 1;
      ++*count;
      *error += r * r;
    }
  }
  return inliers;
}

Reference ReferenceEstimate(const Pairs& p, const AlignmentOptions& options) {
  const int n = static_cast<int>(p.a.size());
  Reference reference;
  int best_count = 0;
  double best_error = 0.0;
  std::vector<char> best;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if ((p.a[j] - p.a[i]).head<2>().norm() < options.min_sample_separation_m ||
          (p.b[j] - p.b[i]).head<2>().norm() < options.min_sample_separation_m) {
        continue;
      }
      int count = 0;
      double error = 0.0;
      std::vector<char> inliers =
          ReferenceInliers(p, ReferenceSample(p, i, j), options.inlier_threshold_m, &count, &error);
      if (count > best_count || (count == best_count && error < best_error)) {
        best_count = count;
        best_error = error;
        best = inliers;
      }
    }
  }
  if (best_count < options.min_inliers) return reference;
  reference.ok = true;
  reference.inliers = best;
  reference.b_from_a = ReferenceFit(p, best);
  for (int round = 1; round < 10; ++round) {
    int count = 0;
    double error = 0.0;
    const std::vector<char> inliers =
        ReferenceInliers(p, reference.b_from_a, options.inlier_threshold_m, &count, &error);
    if (inliers == reference.inliers || count < options.min_inliers) break;
    reference.inliers = inliers;
    reference.b_from_a = ReferenceFit(p, inliers);
  }
  return reference;
}

TEST(EstimateBFromATest, AgreesWithExhaustiveReferenceOnTinyInputs) {
  for (uint32_t seed = 0; seed < 40; ++seed) {
    const int n = 4 + static_cast<int>(seed % 5);
    const Pairs p = MakePairs(n, static_cast<int>(seed % 3), 0.01, seed);
    AlignmentOptions options;
    options.seed = seed;
    const Reference reference = ReferenceEstimate(p, options);
    // Exhaustive (n (n - 1) / 2 <= iterations), then by random samples (fewer than the distinct ones).
    for (const int iterations : {500, 3 * n}) {
      options.iterations = iterations;
      const AlignmentResult result = EstimateBFromA(p.a, p.b, options);
      ASSERT_EQ(result.ok, reference.ok) << "seed " << seed;
      if (!reference.ok) continue;
      EXPECT_EQ(result.inliers, reference.inliers) << "seed " << seed << ", iterations " << iterations;
      EXPECT_NEAR(std::abs(WrapAngle(result.b_from_a.yaw - reference.b_from_a.yaw)), 0.0, 1e-9);
      EXPECT_LT((result.b_from_a.translation - reference.b_from_a.translation).norm(), 1e-9);
    }
  }
}

TEST(EstimateBFromATest, IgnoresMovedObjectsAndRecoversTheTransform) {
  for (uint32_t seed = 100; seed < 120; ++seed) {
    const Pairs p = MakePairs(30, 12, 0.02, seed);  // 40% moved by > 1 m, 2 cm noise
    AlignmentOptions options;
    options.seed = seed;
    const AlignmentResult result = EstimateBFromA(p.a, p.b, options);
    ASSERT_TRUE(result.ok) << "seed " << seed;
    const TransformError error = CompareTransforms(result.b_from_a, p.b_from_a);
    EXPECT_LT(error.yaw_rad, 0.5 * kDegrees) << "seed " << seed;
    EXPECT_LT(error.translation_m, 0.03) << "seed " << seed;
    EXPECT_EQ(result.num_inliers, 18);
    EXPECT_EQ(result.num_pairs, 30);
    for (int k = 0; k < 30; ++k) EXPECT_EQ(result.inliers[k], !p.moved[k]) << "seed " << seed << ", pair " << k;
    EXPECT_LT(result.rms_m, 0.06);
    EXPECT_THAT(result.BriefReport(), HasSubstr("18 of 30 pairs inliers"));
  }
}

TEST(EstimateBFromATest, IsDeterministicInTheSeed) {
  const Pairs p = MakePairs(40, 16, 0.02, 7);
  AlignmentOptions options;
  options.iterations = 50;  // fewer than the 780 distinct samples: random
  options.seed = 3;
  const AlignmentResult first = EstimateBFromA(p.a, p.b, options);
  const AlignmentResult second = EstimateBFromA(p.a, p.b, options);
  EXPECT_EQ(first.b_from_a.yaw, second.b_from_a.yaw);
  EXPECT_EQ(first.b_from_a.translation, second.b_from_a.translation);
  EXPECT_EQ(first.inliers, second.inliers);
  options.seed = 4;
  EXPECT_EQ(EstimateBFromA(p.a, p.b, options).inliers, first.inliers);
}

void ExpectFailed(const AlignmentResult& result, int num_pairs) {
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.b_from_a.yaw, 0.0);
  EXPECT_EQ(result.b_from_a.translation, Eigen::Vector3d::Zero());
  EXPECT_EQ(result.num_inliers, 0);
  EXPECT_EQ(result.inliers, std::vector<char>(num_pairs, 0));
  EXPECT_TRUE(std::isnan(result.rms_m));
  EXPECT_THAT(result.BriefReport(), HasSubstr("alignment failed"));
}

TEST(EstimateBFromATest, FailsWithTooFewPairsOrNoConsensus) {
  const Pairs two = MakePairs(2, 0, 0.0, 1);
  ExpectFailed(EstimateBFromA(two.a, two.b, AlignmentOptions()), 2);
  ExpectFailed(EstimateBFromA({}, {}, AlignmentOptions()), 0);

  // B is A scaled by 3: no rigid motion brings even two pairs within the threshold.
  Pairs scaled;
  scaled.a = {{0, 0, 0}, {4, 1, 0}, {1, 5, 0.5}, {6, 6, 1}, {-3, 2, 0}, {-5, -4, 0.3}};
  for (const Eigen::Vector3d& a : scaled.a) scaled.b.push_back(3.0 * a);
  EXPECT_FALSE(ReferenceEstimate(scaled, AlignmentOptions()).ok);
  ExpectFailed(EstimateBFromA(scaled.a, scaled.b, AlignmentOptions()), 6);

  // All centroids within the least sample separation: no sample gives a yaw.
  const std::vector<Eigen::Vector3d> clustered = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0.1, 0.1, 0}};
  ExpectFailed(EstimateBFromA(clustered, clustered, AlignmentOptions()), 4);
}

TEST(EstimateBFromATest, RejectsBadInputsAndOptions) {
  EXPECT_THROW(EstimateBFromA({{0, 0, 0}}, {}, AlignmentOptions()), InputError);
  try {
    EstimateBFromA({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {std::nan(""), 0, 0}}, AlignmentOptions());
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("centroids_b[1] is not finite"));
  }
  AlignmentOptions options;
  options.min_inliers = 1;
  try {
    options.Check();
    ADD_FAILURE() << "expected an OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("AlignmentOptions.min_inliers"));
  }
  options = AlignmentOptions();
  options.inlier_threshold_m = 0.0;
  EXPECT_THROW(options.Check(), OptionsError);
  options = AlignmentOptions();
  options.iterations = 0;
  EXPECT_THROW(options.Check(), OptionsError);
}

TEST(CompareTransformsTest, WrapsTheYawError) {
  const TransformError error =
      CompareTransforms(Yaw3d(179.0 * kDegrees, {1, 2, 0}), Yaw3d(-179.0 * kDegrees, {1, 2.5, 0}));
  EXPECT_NEAR(error.yaw_rad, 2.0 * kDegrees, 1e-12);
  EXPECT_NEAR(error.translation_m, 0.5, 1e-12);
}

}  // namespace
}  // namespace smnet::match
