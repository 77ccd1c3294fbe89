#include "server/match/hungarian_matchers.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "common/error.h"

namespace smnet::match {
namespace {

using ::testing::HasSubstr;

Detection WithDescriptor(std::vector<float> descriptor) {
  Detection d;
  d.descriptor = std::move(descriptor);
  return d;
}

std::vector<Detection> RandomObjects(int n, int dim, std::mt19937* rng) {
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<Detection> objects;
  for (int i = 0; i < n; ++i) {
    std::vector<float> descriptor(dim);
    for (float& v : descriptor) v = normal(*rng);
    objects.push_back(WithDescriptor(std::move(descriptor)));
  }
  return objects;
}

double L2(const std::vector<float>& x, const std::vector<float>& y) {
  double sum = 0.0;
  for (size_t k = 0; k < x.size(); ++k) sum += (static_cast<double>(x[k]) - y[k]) * (static_cast<double>(x[k]) - y[k]);
  return std::sqrt(sum);
}

// The least total of `cost` over all assignments of min(rows, cols) rows to distinct columns, by trying
// every permutation of the larger side.
double BruteForceMinimum(const Eigen::MatrixXd& cost) {
  const bool transpose = cost.rows() > cost.cols();
  const Eigen::MatrixXd c = transpose ? Eigen::MatrixXd(cost.transpose()) : cost;
  std::vector<int> columns(c.cols());
  std::iota(columns.begin(), columns.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    double total = 0.0;
    for (Eigen::Index r = 0; r < c.rows(); ++r) total += c(r, columns[r]);
    best = std::min(best, total);
  } while (std::next_permutation(columns.begin(), columns.end()));
  return best;
}

TEST(HungarianL2MatcherTest, FindsTheLeastTotalDistanceAgainstBruteForce) {
  std::mt19937 rng(5);
  const HungarianL2Matcher matcher;
  EXPECT_EQ(matcher.name(), "H-L2");
  for (int trial = 0; trial < 40; ++trial) {
    const int num_a = 1 + trial % 5, num_b = 1 + (trial / 5) % 6;
    const std::vector<Detection> a = RandomObjects(num_a, 4, &rng), b = RandomObjects(num_b, 4, &rng);
    const MatchResult result = matcher.Match(a, b);
    EXPECT_NO_THROW(result.Check(num_a, num_b));
    Eigen::MatrixXd distances(num_a, num_b);
    for (int i = 0; i < num_a; ++i) {
      for (int j = 0; j < num_b; ++j) {
        distances(i, j) = L2(a[i].descriptor, b[j].descriptor);
        EXPECT_NEAR(result.scores(i, j), -distances(i, j), 1e-12);
      }
    }
    ASSERT_EQ(result.pairs.size(), static_cast<size_t>(std::min(num_a, num_b)));
    double total = 0.0;
    for (const auto& [i, j] : result.pairs) total += distances(i, j);
    EXPECT_NEAR(total, BruteForceMinimum(distances), 1e-9) << "trial " << trial;
  }
}

TEST(HungarianL2MatcherTest, RecoversAPermutationOfNoisyCopies) {
  std::mt19937 rng(11);
  const std::vector<Detection> a = RandomObjects(12, 32, &rng);
  std::vector<int> permutation(12);
  std::iota(permutation.begin(), permutation.end(), 0);
  std::shuffle(permutation.begin(), permutation.end(), rng);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  std::vector<Detection> b(12);
  for (int j = 0; j < 12; ++j) {
    b[j] = a[permutation[j]];
    for (float& v : b[j].descriptor) v += noise(rng);
  }
  const MatchResult result = HungarianL2Matcher().Match(a, b);
  ASSERT_EQ(result.pairs.size(), 12u);
  for (const auto& [i, j] : result.pairs) EXPECT_EQ(permutation[j], i);
}

TEST(HungarianL2MatcherTest, HandlesEmptyMapsAndRejectsBadDescriptors) {
  std::mt19937 rng(3);
  const std::vector<Detection> three = RandomObjects(3, 8, &rng);
  const MatchResult none_in_a = HungarianL2Matcher().Match({}, three);
  EXPECT_EQ(none_in_a.scores.rows(), 0);
  EXPECT_EQ(none_in_a.scores.cols(), 3);
  EXPECT_EQ(none_in_a.unmatched_b, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(HungarianL2Matcher().Match(three, {}).unmatched_a, (std::vector<int>{0, 1, 2}));

  std::vector<Detection> bad = RandomObjects(2, 8, &rng);
  bad[1].descriptor.resize(6);
  try {
    HungarianL2Matcher().Match(three, bad);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("HungarianL2Matcher: B object 1: descriptor has 6 values, expected 8"));
  }
  bad[1].descriptor.clear();
  EXPECT_THROW(HungarianL2Matcher().Match(three, bad), InputError);
  bad[1] = three[0];
  bad[1].descriptor[2] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(HungarianL2Matcher().Match(three, bad), InputError);
}

std::vector<std::vector<float>> GaussianSamples(int n, const std::vector<double>& sigmas, std::mt19937* rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<std::vector<float>> samples(n);
  for (auto& sample : samples) {
    for (const double sigma : sigmas) sample.push_back(static_cast<float>(1.0 + sigma * normal(*rng)));
  }
  return samples;
}

TEST(MahalanobisMetricTest, FitsTheShrunkCovarianceOfItsFormula) {
  std::mt19937 rng(7);
  const std::vector<std::vector<float>> samples = GaussianSamples(50, {2.0, 0.5, 1.0}, &rng);
  MahalanobisOptions options;
  options.shrinkage = 0.2;
  const MahalanobisMetric metric = MahalanobisMetric::Fit(samples, options);
  ASSERT_EQ(metric.dim(), 3);
  EXPECT_EQ(metric.num_samples(), 50);
  // The reference: the mean and the (n - 1)-normalised sample covariance by plain loops, then the shrinkage.
  const int n = 50, d = 3;
  std::vector<double> mean(d, 0.0);
  for (const auto& s : samples) {
    for (int k = 0; k < d; ++k) mean[k] += s[k] / static_cast<double>(n);
  }
  Eigen::Matrix3d sample = Eigen::Matrix3d::Zero();
  for (const auto& s : samples) {
    for (int r = 0; r < d; ++r) {
      for (int c = 0; c < d; ++c) sample(r, c) += (s[r] - mean[r]) * (s[c] - mean[c]) / (n - 1);
    }
  }
  const Eigen::Matrix3d expected = 0.8 * sample + 0.2 * sample.trace() / 3.0 * Eigen::Matrix3d::Identity();
  for (int k = 0; k < d; ++k) EXPECT_NEAR(metric.mean()[k], mean[k], 1e-12);
  EXPECT_LT((metric.covariance() - expected).cwiseAbs().maxCoeff(), 1e-12);

  // Distances against the explicit inverse, and the whitened L2 distance is the same.
  const Eigen::Matrix3d inverse = expected.inverse();
  const Eigen::Vector3d x(0.3, -1.0, 2.0), y(1.1, 0.4, -0.5);
  EXPECT_NEAR(metric.Distance(x, y), std::sqrt((x - y).dot(inverse * (x - y))), 1e-12);
  Eigen::MatrixXd rows(2, 3);
  rows.row(0) = x.transpose();
  rows.row(1) = y.transpose();
  const Eigen::MatrixXd white = metric.Whiten(rows);
  EXPECT_NEAR((white.row(0) - white.row(1)).norm(), metric.Distance(x, y), 1e-12);
}

TEST(MahalanobisMetricTest, IsInvertibleFor256DimensionsFromFewerSamples) {
  std::mt19937 rng(9);
  std::vector<double> sigmas(256);
  for (int k = 0; k < 256; ++k) sigmas[k] = k < 8 ? 5.0 : 0.01;  // a few strong directions, as in real features
  const std::vector<std::vector<float>> samples = GaussianSamples(100, sigmas, &rng);
  const MahalanobisMetric metric = MahalanobisMetric::Fit(samples, MahalanobisOptions());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(metric.covariance());
  const double average_variance = metric.covariance().trace() / 256.0;
  // Every eigenvalue is at least lambda trace(S) / dim, and shrinking keeps the trace of S.
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.09 * average_variance);
  Eigen::VectorXd x(256), y(256);
  for (int k = 0; k < 256; ++k) {
    x[k] = samples[0][k];
    y[k] = samples[1][k];
  }
  EXPECT_TRUE(std::isfinite(metric.Distance(x, y)));
  EXPECT_GT(metric.Distance(x, y), 0.0);
}

TEST(MahalanobisMetricTest, RejectsTooFewOrInconsistentDescriptors) {
  const MahalanobisOptions options;
  EXPECT_THROW(MahalanobisMetric::Fit({{1.0f, 2.0f}}, options), InputError);
  try {
    MahalanobisMetric::Fit({{1.0f, 2.0f}, {1.0f, 2.0f, 3.0f}}, options);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("object 1: descriptor has 3 values, expected 2"));
  }
  EXPECT_THROW(MahalanobisMetric::Fit({{}, {}}, options), InputError);
  EXPECT_THROW(MahalanobisMetric::Fit({{1.0f, NAN}, {1.0f, 2.0f}}, options), InputError);
  try {
    MahalanobisMetric::Fit({{1.0f, 2.0f}, {1.0f, 2.0f}}, options);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no variance"));
  }
  MahalanobisOptions bad;
  bad.shrinkage = 0.0;
  try {
    bad.Check();
    ADD_FAILURE() << "expected an OptionsError";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("MahalanobisOptions.shrinkage"));
  }
}

TEST(MahalanobisMetricTest, FileRoundTripsExactly) {
  std::mt19937 rng(13);
  const MahalanobisMetric metric = MahalanobisMetric::Fit(GaussianSamples(40, {1.0, 3.0, 0.2, 0.7}, &rng), {});
  const std::string path = ::testing::TempDir() + "/smnet_match_metric.json";
  metric.Write(path);
  const MahalanobisMetric read = MahalanobisMetric::Read(path);
  std::filesystem::remove(path);
  EXPECT_EQ(read.dim(), 4);
  EXPECT_EQ(read.num_samples(), 40);
  EXPECT_EQ(read.shrinkage(), metric.shrinkage());
  EXPECT_EQ(read.mean(), metric.mean());
  EXPECT_EQ(read.covariance(), metric.covariance());
}

void ExpectJsonFails(const std::string& json, const std::string& message) {
  try {
    MahalanobisMetric::FromJson(json, "m.json");
    ADD_FAILURE() << "expected an InputError with '" << message << "'";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(message));
  }
}

TEST(MahalanobisMetricTest, RejectsBadFilesNamingThePath) {
  const std::string head = R"({"schema": "smnet.mahalanobis", "version": 1, "dim": 2, "num_samples": 10, )";
  EXPECT_NO_THROW(MahalanobisMetric::FromJson(
      head + R"("shrinkage": 0.1, "mean": [0, 1], "covariance": [[2, 0.5], [0.5, 1]]})", "m.json"));
  ExpectJsonFails(R"({"schema": "smnet.detections", "version": 1})", "m.json: $.schema");
  ExpectJsonFails(head + R"("shrinkage": 0.1, "mean": [0], "covariance": [[2, 0.5], [0.5, 1]]})",
                  "m.json: $.mean: expected an array of 2 items");
  ExpectJsonFails(head + R"("shrinkage": 0.1, "mean": [0, 1], "covariance": [[2, 0.5], [0.4, 1]]})",
                  "m.json: $.covariance[1][0]: differs from $.covariance[0][1]");
  ExpectJsonFails(head + R"("shrinkage": 0.1, "mean": [0, 1], "covariance": [[1, 2], [2, 1]]})",
                  "m.json: $.covariance: not positive definite");
  ExpectJsonFails(head + R"("shrinkage": 0, "mean": [0, 1], "covariance": [[2, 0.5], [0.5, 1]]})",
                  "m.json: $.shrinkage: must be in (0, 1]");
}

TEST(HungarianMahalanobisMatcherTest, WeighsDimensionsByTheirSpread) {
  // Dimension 0 varies widely across objects and dimension 1 hardly at all, so a difference of 3 along
  // dimension 0 says less than a difference of 1 along dimension 1: L2 swaps the true pairs, H-M does not.
  std::mt19937 rng(17);
  MahalanobisOptions options;
  options.shrinkage = 0.01;
  const HungarianMahalanobisMatcher matcher(MahalanobisMetric::Fit(GaussianSamples(2000, {10.0, 0.1}, &rng), options));
  EXPECT_EQ(matcher.name(), "H-M");
  const std::vector<Detection> a = {WithDescriptor({0.0f, 0.0f}), WithDescriptor({3.0f, 1.0f})};
  const std::vector<Detection> b = {WithDescriptor({3.0f, 0.05f}), WithDescriptor({0.0f, 1.05f})};
  EXPECT_EQ(HungarianL2Matcher().Match(a, b).pairs, (std::vector<std::pair<int, int>>{{0, 1}, {1, 0}}));
  const MatchResult result = matcher.Match(a, b);
  EXPECT_EQ(result.pairs, (std::vector<std::pair<int, int>>{{0, 0}, {1, 1}}));
  EXPECT_NEAR(result.scores(0, 1), -matcher.metric().Distance(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.0, 1.05)),
              1e-6);

  try {
    matcher.Match(a, {WithDescriptor({1.0f, 2.0f, 3.0f})});
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("HungarianMahalanobisMatcher: B object 0: descriptor has 3 values, expected 2"));
  }
}

}  // namespace
}  // namespace smnet::match
