#include "server/match/change_states.h"

#include <algorithm>
#include <set>

#include "common/box_iou.h"
#include "common/error.h"
#include "common/options.h"

namespace smnet::match {

void ChangeOptions::Check() const {
  CheckOptionPositive("ChangeOptions", "moved_threshold_m", moved_threshold_m);
  CheckOptionRange("ChangeOptions", "static_pair_iou", static_pair_iou, 0.0, 1.0);
}

void ReadOptions(const OptionsNode& node, ChangeOptions* options) {
  node.Get("moved_threshold_m", &options->moved_threshold_m);
  node.Get("static_pair_iou", &options->static_pair_iou);
}

MatchResult AddStaticPairs(const std::vector<Box3>& boxes_a, const std::vector<Box3>& boxes_b, const MatchResult& match,
                           const Yaw3d& b_from_a, const ChangeOptions& options) {
  options.Check();
  match.Check(static_cast<int>(boxes_a.size()), static_cast<int>(boxes_b.size()));
  if (options.static_pair_iou <= 0.0) return match;
  struct Overlap {
    double iou;
    int i, j;
  };
  std::vector<Overlap> overlaps;
  for (const int i : match.unmatched_a) {
    const Box3 moved = b_from_a.Apply(boxes_a[static_cast<size_t>(i)]);
    for (const int j : match.unmatched_b) {
      const double iou = BoxIoU3D(moved, boxes_b[static_cast<size_t>(j)]);
      if (iou >= options.static_pair_iou) overlaps.push_back({iou, i, j});
    }
  }
  std::stable_sort(overlaps.begin(), overlaps.end(), [](const Overlap& x, const Overlap& y) { return x.iou > y.iou; });
  std::vector<std::pair<int, int>> pairs = match.pairs;
  std::set<int> used_a, used_b;
  for (const Overlap& o : overlaps) {
    if (used_a.count(o.i) || used_b.count(o.j)) continue;
    used_a.insert(o.i);
    used_b.insert(o.j);
    pairs.emplace_back(o.i, o.j);
  }
  return MakeMatchResult(match.scores, std::move(pairs));
}

std::vector<ObjectChange> ClassifyChanges(const std::vector<Box3>& boxes_a, const std::vector<Box3>& boxes_b,
                                          const MatchResult& match, const Yaw3d& b_from_a,
                                          const ChangeOptions& options) {
  options.Check();
  match.Check(static_cast<int>(boxes_a.size()), static_cast<int>(boxes_b.size()));
  std::vector<ObjectChange> changes;
  changes.reserve(match.pairs.size() + match.unmatched_a.size() + match.unmatched_b.size());
  for (const auto& [i, j] : match.pairs) {
    ObjectChange change;
    change.index_a = i;
    change.index_b = j;
    change.displacement = boxes_b[j].center - b_from_a * boxes_a[i].center;
    change.state =
        change.displacement.norm() > options.moved_threshold_m ? ObjectState::kMoved : ObjectState::kUnchanged;
    changes.push_back(change);
  }
  for (const int i : match.unmatched_a) {
    ObjectChange change;
    change.index_a = i;
    change.state = ObjectState::kRemoved;
    changes.push_back(change);
  }
  for (const int j : match.unmatched_b) {
    ObjectChange change;
    change.index_b = j;
    change.state = ObjectState::kAdded;
    changes.push_back(change);
  }
  return changes;
}

TourChanges DetectChanges(const std::vector<Detection>& a, const std::vector<Detection>& b, const MatchResult& match,
                          const AlignmentOptions& alignment, const ChangeOptions& options,
                          const StructureAligner& align_structure) {
  std::vector<Box3> boxes_a, boxes_b;
  for (const Detection& d : a) boxes_a.push_back(d.box);
  for (const Detection& d : b) boxes_b.push_back(d.box);
  TourChanges out;
  out.alignment = AlignMatchedObjects(a, b, match, alignment);
  if (align_structure) {
    std::optional<Yaw3d> objects;
    if (out.alignment.ok) objects = out.alignment.b_from_a;
    if (const std::optional<Yaw3d> b_from_a = align_structure(objects)) {
      out.alignment.ok = true;
      out.alignment.b_from_a = *b_from_a;
      out.aligned_by_structure = true;
    }
  }
  out.match = out.alignment.ok ? AddStaticPairs(boxes_a, boxes_b, match, out.alignment.b_from_a, options) : match;
  out.changes = ClassifyChanges(boxes_a, boxes_b, out.match, out.alignment.b_from_a, options);
  return out;
}

}  // namespace smnet::match
