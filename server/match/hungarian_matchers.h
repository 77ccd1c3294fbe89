// The Hungarian baselines of the paper (section 5, H-L2 and H-M): the exact minimum-cost assignment of
// the L2 or the Mahalanobis distance between descriptors. Torch-free.
//
// Both assign min(nA, nB) pairs, whatever the distances: the Hungarian method has no notion of an object
// without a counterpart (the paper's explanation of their low accuracy on added objects). Scores are
// -distance. Every descriptor of both maps must have the same length (> 0) and finite values; otherwise
// Match throws InputError naming the map and the object.
//
// Mahalanobis metric file (smnet.mahalanobis, version 1), written by MahalanobisMetric::Write:
//   {"schema": "smnet.mahalanobis", "version": 1, "dim": 256, "num_samples": 4000, "shrinkage": 0.1,
//    "mean": [dim numbers], "covariance": [dim rows of dim numbers, the shrunk covariance, symmetric]}
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "server/match/matching.h"

namespace smnet::match {

class HungarianL2Matcher : public Matcher {
 public:
  MatchResult Match(const std::vector<Detection>& a, const std::vector<Detection>& b) const override;
  std::string name() const override { return "H-L2"; }
};

struct MahalanobisOptions {
  // Shrinkage lambda in (0, 1] of the covariance towards a scaled identity:
  //   covariance = (1 - lambda) S + lambda (trace(S) / dim) I,
  // where S is the sample covariance (divided by n - 1). Every eigenvalue is then at least
  // lambda trace(S) / dim > 0, so the matrix is invertible even from fewer samples than dimensions, and its
  // condition number is at most 1 + (1 - lambda) / lambda * dim * max_eigenvalue(S) / trace(S).
  double shrinkage = 0.1;

  // Throws OptionsError naming the field when it is out of range.
  void Check() const;
};

// The Mahalanobis distance sqrt((x - y)^T C^-1 (x - y)) of a covariance C fitted on descriptors (the paper
// fits it on the train split). Computed by whitening: with C = L L^T (Cholesky), the distance is the L2
// distance between L^-1 x and L^-1 y.
class MahalanobisMetric {
 public:
  // Fits the mean and the shrunk covariance of `descriptors`. Throws InputError for fewer than 2
  // descriptors, an empty one, lengths that differ, a value that is not finite, or no variance at all
  // (all descriptors equal); OptionsError for bad options.
  static MahalanobisMetric Fit(const std::vector<std::vector<float>>& descriptors, const MahalanobisOptions& options);

  // The JSON document of the file format above (pretty when `indent` >= 0).
  std::string ToJson(int indent = -1) const;
  // Parses and validates a document; errors are InputErrors "<source>: <JSON path>: what is wrong", also for
  // a covariance that is not symmetric or not positive definite.
  static MahalanobisMetric FromJson(const std::string& json, const std::string& source);
  // Writes atomically; throws InputError naming the path on failure.
  void Write(const std::string& path) const;
  static MahalanobisMetric Read(const std::string& path);

  int dim() const { return static_cast<int>(mean_.size()); }
  int num_samples() const { return num_samples_; }
  double shrinkage() const { return shrinkage_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::MatrixXd& covariance() const { return covariance_; }

  // Rows of `descriptors` ([n, dim]) mapped to L^-1 x, in which the metric is the L2 distance.
  Eigen::MatrixXd Whiten(const Eigen::MatrixXd& descriptors) const;
  // The distance between two descriptors of length dim().
  double Distance(const Eigen::VectorXd& x, const Eigen::VectorXd& y) const;

 private:
  MahalanobisMetric(Eigen::VectorXd mean, Eigen::MatrixXd covariance, int num_samples, double shrinkage,
                    const std::string& source);

  Eigen::VectorXd mean_;
  Eigen::MatrixXd covariance_;
  Eigen::LLT<Eigen::MatrixXd> cholesky_;
  int num_samples_ = 0;
  double shrinkage_ = 0.0;
};

class HungarianMahalanobisMatcher : public Matcher {
 public:
  explicit HungarianMahalanobisMatcher(MahalanobisMetric metric) : metric_(std::move(metric)) {}

  // As HungarianL2Matcher, on the Mahalanobis distance; descriptors must have metric().dim() values.
  MatchResult Match(const std::vector<Detection>& a, const std::vector<Detection>& b) const override;
  std::string name() const override { return "H-M"; }

  const MahalanobisMetric& metric() const { return metric_; }

 private:
  MahalanobisMetric metric_;
};

// Descriptors as rows of a matrix, [n, dim]. `dim` is the length every descriptor must have, or 0 to take
// it from the first object. Throws InputError "<what>: <map> object 3: ..." for an empty descriptor, one of
// another length, or a value that is not finite. `map` names the objects ("A", "B") in errors.
Eigen::MatrixXd DescriptorMatrix(const std::vector<Detection>& objects, int dim, const std::string& what,
                                 const std::string& map);

// Pairwise L2 distances between the rows of `a` ([nA, d]) and `b` ([nB, d]), [nA, nB].
Eigen::MatrixXd PairwiseDistances(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

// The Hungarian assignment of `distances` ([nA, nB], finite): min(nA, nB) pairs of least total distance,
// scores = -distances.
MatchResult AssignByDistance(const Eigen::MatrixXd& distances);

}  // namespace smnet::match
