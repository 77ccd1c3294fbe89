// The matcher interface of the re-identification layer (paper section 4.2): two object maps in, a score
// matrix and a one-to-one assignment out. Torch-free; the learned matchers implement the same interface.
//
// Objects are detect::Detection, the detector's own output, rather than a separate matcher type: the maps
// the server matches are made of detections, and the fields a matcher may use (descriptor, label, score,
// class probabilities) are all there, so nothing is copied or converted on the way in.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "server/detect/detection.h"

namespace smnet::match {

using detect::Detection;

// The outcome of matching the nA objects of map A against the nB objects of map B.
struct MatchResult {
  // [nA, nB]: how alike object i of A and object j of B are, higher = more alike, finite; the scale is the
  // matcher's own (the Hungarian matchers give -distance). The re-ID metrics rank A's objects by it.
  Eigen::MatrixXd scores;
  // Matched (index in A, index in B), ascending by index in A; no index appears twice.
  std::vector<std::pair<int, int>> pairs;
  // Indices of A and of B in no pair, ascending.
  std::vector<int> unmatched_a;
  std::vector<int> unmatched_b;

  // Throws InputError naming the first violation of the rules above for maps of `num_a` and `num_b`
  // objects: scores of another shape or not finite, a pair index out of range or repeated, pairs out of
  // order, or unmatched lists that are not exactly the ascending indices left out of the pairs.
  void Check(int num_a, int num_b) const;
};

// A valid MatchResult from `scores` ([nA, nB]) and pairs in any order: sorts the pairs and fills the
// unmatched lists. Throws InputError as MatchResult::Check for bad scores or pairs.
MatchResult MakeMatchResult(Eigen::MatrixXd scores, std::vector<std::pair<int, int>> pairs);

// Matches the objects of one tour (map A, frame A) against those of a later tour of the same place (map
// B, frame B). The two frames differ by an unknown rigid motion, so a matcher must not compare positions
// across maps; the descriptors are what it matches on.
class Matcher {
 public:
  virtual ~Matcher() = default;
  // The scores and assignment; throws InputError for objects it cannot match (for example descriptors of
  // inconsistent or unexpected lengths).
  virtual MatchResult Match(const std::vector<Detection>& a, const std::vector<Detection>& b) const = 0;
  // Short name as in the paper's tables ("H-L2", "H-M", ...).
  virtual std::string name() const = 0;
};

}  // namespace smnet::match
