#include "server/match/alignment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>
#include <set>

#include "common/angles.h"
#include "common/error.h"
#include "common/options.h"

namespace smnet::match {
namespace {

constexpr int kMaxRefinements = 10;

struct Consensus {
  std::vector<char> inliers;
  int count = 0;
  double squared_error = 0.0;
};

// The pairs within `threshold` metres of `b_from_a` and the sum of their squared residuals.
Consensus Score(const Yaw3d& b_from_a, const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                double threshold) {
  Consensus consensus;
  consensus.inliers.assign(a.size(), 0);
  for (size_t k = 0; k < a.size(); ++k) {
    const double squared = (b[k] - b_from_a * a[k]).squaredNorm();
    if (squared <= threshold * threshold) {
      consensus.inliers[k] = 1;
      ++consensus.count;
      consensus.squared_error += squared;
    }
  }
  return consensus;
}

// The transform of the minimal sample of pairs i and j, or false when its centroids are too close in xy.
bool SampleTransform(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b, int i, int j,
                     double min_separation, Yaw3d* b_from_a) {
  const Eigen::Vector2d da = (a[j] - a[i]).head<2>();
  const Eigen::Vector2d db = (b[j] - b[i]).head<2>();
  if (da.norm() < min_separation || db.norm() < min_separation) return false;
  const Yaw3d rotation(WrapAngle(std::atan2(db.y(), db.x()) - std::atan2(da.y(), da.x())), Eigen::Vector3d::Zero());
  *b_from_a = Yaw3d(rotation.yaw, 0.5 * ((b[i] - rotation * a[i]) + (b[j] - rotation * a[j])));
  return true;
}

// The least-squares transform of the marked pairs (at least two): the yaw maximising the sum of
// (R p_a) . p_b over the centred xy centroids is atan2(sum of p_a x p_b, sum of p_a . p_b); the
// translation then maps the mean of A onto the mean of B (in z: the mean of b_z - a_z).
Yaw3d FitLeastSquares(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                      const std::vector<char>& use) {
  Eigen::Vector3d mean_a = Eigen::Vector3d::Zero(), mean_b = Eigen::Vector3d::Zero();
  int count = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    if (!use[k]) continue;
    mean_a += a[k];
    mean_b += b[k];
    ++count;
  }
  mean_a /= count;
  mean_b /= count;
  double dot = 0.0, cross = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    if (!use[k]) continue;
    const Eigen::Vector3d pa = a[k] - mean_a, pb = b[k] - mean_b;
    dot += pa.x() * pb.x() + pa.y() * pb.y();
    cross += pa.x() * pb.y() - pa.y() * pb.x();
  }
  const Yaw3d rotation(std::atan2(cross, dot), Eigen::Vector3d::Zero());
  return Yaw3d(rotation.yaw, mean_b - rotation * mean_a);
}

void CheckFinite(const std::vector<Eigen::Vector3d>& points, const char* name) {
  for (size_t k = 0; k < points.size(); ++k) {
    if (!points[k].allFinite()) {
      throw InputError(std::string("EstimateBFromA: ") + name + "[" + std::to_string(k) + "] is not finite");
    }
  }
}

}  // namespace

void AlignmentOptions::Check() const {
  CheckOptionPositive("AlignmentOptions", "inlier_threshold_m", inlier_threshold_m);
  CheckOptionPositive("AlignmentOptions", "iterations", iterations);
  CheckOptionRange("AlignmentOptions", "min_inliers", min_inliers, 2, std::numeric_limits<int>::max());
  CheckOptionRange("AlignmentOptions", "candidates_per_object", candidates_per_object, 0, 1000);
  CheckOptionRange("AlignmentOptions", "min_sample_separation_m", min_sample_separation_m, 0.0,
                   std::numeric_limits<double>::max());
}

void ReadOptions(const OptionsNode& node, AlignmentOptions* options) {
  node.Get("inlier_threshold_m", &options->inlier_threshold_m);
  node.Get("iterations", &options->iterations);
  node.Get("min_inliers", &options->min_inliers);
  node.Get("candidates_per_object", &options->candidates_per_object);
  node.Get("min_sample_separation_m", &options->min_sample_separation_m);
  int64_t seed = static_cast<int64_t>(options->seed);
  node.Get("seed", &seed);
  if (seed < 0) throw OptionsError(node.Where("seed") + "must be >= 0");
  options->seed = static_cast<uint64_t>(seed);
}

AlignmentResult EstimateBFromA(const std::vector<Eigen::Vector3d>& centroids_a,
                               const std::vector<Eigen::Vector3d>& centroids_b, const AlignmentOptions& options) {
  options.Check();
  if (centroids_a.size() != centroids_b.size()) {
    throw InputError("EstimateBFromA: " + std::to_string(centroids_a.size()) + " centroids in A but " +
                     std::to_string(centroids_b.size()) + " in B (one per matched pair in each)");
  }
  CheckFinite(centroids_a, "centroids_a");
  CheckFinite(centroids_b, "centroids_b");
  const int n = static_cast<int>(centroids_a.size());
  AlignmentResult result;
  result.num_pairs = n;
  result.inliers.assign(n, 0);
  result.rms_m = std::numeric_limits<double>::quiet_NaN();
  if (n < options.min_inliers) return result;

  Consensus best;
  const auto consider = [&](int i, int j) {
    Yaw3d b_from_a;
    if (!SampleTransform(centroids_a, centroids_b, i, j, options.min_sample_separation_m, &b_from_a)) return;
    Consensus consensus = Score(b_from_a, centroids_a, centroids_b, options.inlier_threshold_m);
    if (consensus.count > best.count ||
        (consensus.count == best.count && consensus.squared_error < best.squared_error)) {
      best = std::move(consensus);
    }
  };
  const int64_t num_samples = static_cast<int64_t>(n) * (n - 1) / 2;
  if (num_samples <= options.iterations) {
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) consider(i, j);
    }
  } else {
    std::mt19937_64 rng(options.seed);
    std::uniform_int_distribution<int> first(0, n - 1), second(0, n - 2);
    for (int iteration = 0; iteration < options.iterations; ++iteration) {
      const int i = first(rng);
      int j = second(rng);
      if (j >= i) ++j;
      consider(i, j);
    }
  }
  if (best.count < options.min_inliers) return result;

  std::vector<char> inliers = std::move(best.inliers);
  Yaw3d b_from_a = FitLeastSquares(centroids_a, centroids_b, inliers);
  for (int round = 1; round < kMaxRefinements; ++round) {
    Consensus refined = Score(b_from_a, centroids_a, centroids_b, options.inlier_threshold_m);
    if (refined.inliers == inliers || refined.count < options.min_inliers) break;
    inliers = std::move(refined.inliers);
    b_from_a = FitLeastSquares(centroids_a, centroids_b, inliers);
  }

  result.ok = true;
  result.b_from_a = b_from_a;
  result.inliers = std::move(inliers);
  double squared_error = 0.0;
  for (int k = 0; k < n; ++k) {
    if (!result.inliers[k]) continue;
    ++result.num_inliers;
    squared_error += (centroids_b[k] - b_from_a * centroids_a[k]).squaredNorm();
  }
  result.rms_m = std::sqrt(squared_error / result.num_inliers);
  return result;
}

std::string AlignmentResult::BriefReport() const {
  char text[256];
  if (!ok) {
    std::snprintf(text, sizeof(text), "alignment failed: too few of %d matched pairs agree on one transform",
                  num_pairs);
  } else {
    const Eigen::Vector3d& t = b_from_a.translation;
    std::snprintf(text, sizeof(text),
                  "b_from_a: yaw %.3f deg, translation (%.3f, %.3f, %.3f) m; %d of %d pairs inliers, rms %.3f m",
                  b_from_a.yaw * kRadiansToDegrees, t.x(), t.y(), t.z(), num_inliers, num_pairs, rms_m);
  }
  return text;
}

TransformError CompareTransforms(const Yaw3d& estimated, const Yaw3d& truth) {
  TransformError error;
  error.yaw_rad = std::abs(WrapAngle(estimated.yaw - truth.yaw));
  error.translation_m = (estimated.translation - truth.translation).norm();
  return error;
}

AlignmentResult AlignMatchedObjects(const std::vector<Detection>& a, const std::vector<Detection>& b,
                                    const MatchResult& match, const AlignmentOptions& options) {
  match.Check(static_cast<int>(a.size()), static_cast<int>(b.size()));
  std::set<std::pair<int, int>> candidates(match.pairs.begin(), match.pairs.end());
  const int per_object = std::min(options.candidates_per_object, static_cast<int>(b.size()));
  std::vector<int> order(b.size());
  for (int i = 0; i < static_cast<int>(a.size()); ++i) {
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + per_object, order.end(),
                      [&](int x, int y) { return match.scores(i, x) > match.scores(i, y); });
    for (int k = 0; k < per_object; ++k) candidates.emplace(i, order[static_cast<size_t>(k)]);
  }
  std::vector<Eigen::Vector3d> centroids_a, centroids_b;
  for (const auto& [i, j] : candidates) {
    centroids_a.push_back(a[static_cast<size_t>(i)].box.center);
    centroids_b.push_back(b[static_cast<size_t>(j)].box.center);
  }
  return EstimateBFromA(centroids_a, centroids_b, options);
}

}  // namespace smnet::match
