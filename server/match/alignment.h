// Alignment of two tours of one place from their matched objects (beyond the paper): the gravity-aligned
// transform b_from_a (yaw about +z, then a translation) that maps tour A's frame onto tour B's, estimated
// robustly, since objects that moved between the tours (and wrong matches) are outliers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/options.h"
#include "common/rigid_transform.h"
#include "server/match/matching.h"

namespace smnet::match {

struct AlignmentOptions {
  // A pair is an inlier when |centroid_b - b_from_a * centroid_a| <= this, metres (3D). Well above the
  // centre error of a detection, well below the generator's least move of 1 m.
  double inlier_threshold_m = 0.3;
  // RANSAC samples drawn at random; when the n (n - 1) / 2 distinct samples of n pairs are no more than
  // this, each is tried once instead (exhaustive, so small inputs get the best consensus for certain).
  int iterations = 5000;
  // Least number of inliers (>= 2) of an accepted transform.
  int min_inliers = 3;
  // A minimal sample whose two centroids are closer than this in xy, in A or in B, gives no usable yaw and
  // is skipped, metres.
  double min_sample_separation_m = 0.5;
  // Seed of the sampling; the result is deterministic in (inputs, options).
  uint64_t seed = 0;
  // AlignMatchedObjects also offers RANSAC each A object's best-scored B objects, this many, besides the
  // matched pairs: the one-to-one matching leaves many true pairs in its dustbins, and RANSAC rejects the
  // wrong candidates as it rejects moved objects. 0: the matched pairs only.
  int candidates_per_object = 3;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
// Reads inlier_threshold_m, iterations, min_inliers, min_sample_separation_m, seed and candidates_per_object.
void ReadOptions(const OptionsNode& node, AlignmentOptions* options);

struct AlignmentResult {
  // The estimated transform, points in A's frame to B's; identity when !ok.
  Yaw3d b_from_a;
  // Per input pair, whether b_from_a was fitted on it: when the refinement converged (the usual case),
  // exactly the pairs within inlier_threshold_m of b_from_a. All 0 when !ok.
  std::vector<char> inliers;
  int num_inliers = 0;
  int num_pairs = 0;
  // True when at least min_inliers pairs agree on one transform.
  bool ok = false;
  // Root mean square of the inliers' residuals |b - b_from_a * a|, metres; NaN when !ok.
  double rms_m = 0.0;

  // One line: the transform (yaw in degrees, translation in metres), inliers and rms, or why it failed.
  std::string BriefReport() const;
};

// Estimates b_from_a from matched centroids: centroids_a[k] (frame A) and centroids_b[k] (frame B) are the
// box centres of the k-th matched pair, metres.
//
// RANSAC on minimal samples of two pairs: the yaw turns the xy direction from the first A centroid to the
// second into that of the B centroids; the translation is then the mean of b - R a over the two. A
// hypothesis scores by its number of inliers, ties broken by the smaller sum of squared inlier residuals
// (then by the earlier sample). The best one is refined by least squares on its inliers: the closed-form
// 2D Procrustes solution for the yaw and the xy translation, the mean of b_z - a_z for the z translation;
// the inliers of the refined transform are taken and the fit repeated until they no longer change (at most
// 10 times). With fewer than min_inliers pairs, or no hypothesis with min_inliers inliers, the result is
// !ok with the identity transform. Throws InputError when the lists differ in length or hold a value that
// is not finite, OptionsError for bad options.
AlignmentResult EstimateBFromA(const std::vector<Eigen::Vector3d>& centroids_a,
                               const std::vector<Eigen::Vector3d>& centroids_b, const AlignmentOptions& options);

// b_from_a for two object maps from their match: EstimateBFromA over the box centres of the candidate
// pairs of AlignmentOptions (higher MatchResult::scores = more alike); `inliers` is then per candidate.
// `match` must be valid for the maps (MatchResult::Check).
AlignmentResult AlignMatchedObjects(const std::vector<Detection>& a, const std::vector<Detection>& b,
                                    const MatchResult& match, const AlignmentOptions& options);

// The error of an estimated transform against the true one.
struct TransformError {
  // |wrap(estimated.yaw - truth.yaw)|, radians in [0, pi].
  double yaw_rad = 0.0;
  // |estimated.translation - truth.translation|: how far apart the two put A's origin, metres.
  double translation_m = 0.0;
};
TransformError CompareTransforms(const Yaw3d& estimated, const Yaw3d& truth);

}  // namespace smnet::match
