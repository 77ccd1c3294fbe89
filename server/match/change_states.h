// What changed between two tours, per object (beyond the paper): from the matches and the estimated
// alignment, each matched pair is unchanged or moved, each unmatched object of A removed and each unmatched
// object of B added.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "common/object_state.h"
#include "common/options.h"
#include "common/rigid_transform.h"
#include "server/match/alignment.h"
#include "server/match/matching.h"

namespace smnet::match {

struct ChangeOptions {
  // A matched pair is moved when its displacement after alignment is longer than this, metres (3D), else
  // unchanged. Half the generator's least move of 1 m (LayoutOptions::min_move_distance), and several
  // times the centre error of a detection plus the residual of the alignment (about 0.1 m together).
  double moved_threshold_m = 0.5;
  // AddStaticPairs pairs an A and a B object that the match left unmatched when A's box, moved into B's
  // frame by the alignment, overlaps B's by at least this 3D IoU: the one-to-one matchers leave many
  // objects that stayed in place in their dustbins. 0 turns it off.
  double static_pair_iou = 0.25;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
// Reads moved_threshold_m and static_pair_iou.
void ReadOptions(const OptionsNode& node, ChangeOptions* options);

struct ObjectChange {
  // The object's index in map A and in map B; -1 when it is not in that map (added: no A; removed: no B).
  int index_a = -1;
  int index_b = -1;
  ObjectState state = ObjectState::kUnchanged;
  // For a matched pair, box_b.center - b_from_a * box_a.center: how far it went, in B's frame after the
  // alignment, metres; zero for added and removed objects.
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
};

// `match` completed by geometry after a successful alignment `b_from_a`: among the objects it left
// unmatched, pairs of ChangeOptions::static_pair_iou or more, taken greedily by IoU, highest first. Scores
// are kept. `match` must be valid for the boxes (MatchResult::Check).
MatchResult AddStaticPairs(const std::vector<Box3>& boxes_a, const std::vector<Box3>& boxes_b, const MatchResult& match,
                           const Yaw3d& b_from_a, const ChangeOptions& options);

// One change per object: the pairs of `match` in its order (unchanged or moved), then the unmatched objects
// of A (removed), then those of B (added). `boxes_a` are in A's frame and `boxes_b` in B's; `b_from_a` is
// the alignment (EstimateBFromA). Throws InputError when `match` is not a valid MatchResult for those
// boxes (MatchResult::Check), OptionsError for bad options.
std::vector<ObjectChange> ClassifyChanges(const std::vector<Box3>& boxes_a, const std::vector<Box3>& boxes_b,
                                          const MatchResult& match, const Yaw3d& b_from_a,
                                          const ChangeOptions& options);

// The change step of a tour against the previous one, as the server runs it: the alignment
// (AlignMatchedObjects; then, when `align_structure` is given, the transform it returns from the two tour
// clouds, given the objects' transform when they agreed on one: StructureRegistration::Align), the match
// completed by geometry when aligned (AddStaticPairs), and the change of every object (ClassifyChanges
// with the completed match).
struct TourChanges {
  // When aligned_by_structure, b_from_a is the structure's and the other fields the objects' estimate.
  AlignmentResult alignment;
  bool aligned_by_structure = false;
  MatchResult match;
  std::vector<ObjectChange> changes;
};
// The tours' b_from_a from their structure, given the objects' when they agreed on one; nullopt keeps the
// objects' alignment (or none).
using StructureAligner = std::function<std::optional<Yaw3d>(const std::optional<Yaw3d>& objects_b_from_a)>;
TourChanges DetectChanges(const std::vector<Detection>& a, const std::vector<Detection>& b, const MatchResult& match,
                          const AlignmentOptions& alignment, const ChangeOptions& options,
                          const StructureAligner& align_structure = {});

}  // namespace smnet::match
