#include "server/match/object_evidence.h"

#include <algorithm>

namespace smnet::match {

void EvidenceOptions::Check() const {
  CheckOptionRange("EvidenceOptions", "box_margin_m", box_margin_m, 0.0, 1.0);
  CheckOptionRange("EvidenceOptions", "support_clearance_m", support_clearance_m, 0.0, 1.0);
  CheckOptionPositive("EvidenceOptions", "present_ratio", present_ratio);
  CheckOptionPositive("EvidenceOptions", "max_color_distance", max_color_distance);
  CheckOptionRange("EvidenceOptions", "min_voxels", min_voxels, 1, 100000);
  CheckOptionRange("EvidenceOptions", "seen_cell_m", seen_cell_m, 0.01, 1.0);
  CheckOptionRange("EvidenceOptions", "seen_margin_m", seen_margin_m, 0.0, 5.0);
  CheckOptionRange("EvidenceOptions", "seen_below_m", seen_below_m, 0.0, 1.0);
  CheckOptionRange("EvidenceOptions", "min_seen_fraction", min_seen_fraction, 0.0, 1.0);
}

void ReadOptions(const OptionsNode& node, EvidenceOptions* options) {
  node.Get("box_margin_m", &options->box_margin_m);
  node.Get("support_clearance_m", &options->support_clearance_m);
  node.Get("present_ratio", &options->present_ratio);
  node.Get("max_color_distance", &options->max_color_distance);
  node.Get("min_voxels", &options->min_voxels);
  node.Get("seen_cell_m", &options->seen_cell_m);
  node.Get("seen_margin_m", &options->seen_margin_m);
  node.Get("seen_below_m", &options->seen_below_m);
  node.Get("min_seen_fraction", &options->min_seen_fraction);
  node.Get("use_sight_lines", &options->use_sight_lines);
}

const char* PlaceVerdictName(PlaceVerdict verdict) {
  switch (verdict) {
    case PlaceVerdict::kStillThere: return "still there";
    case PlaceVerdict::kSeenEmpty: return "seen empty";
    case PlaceVerdict::kNotSeen: return "not seen";
  }
  return "unknown";
}

Box3 RaisedBottom(const Box3& box, double lift_m) {
  Box3 raised = box;
  raised.size.z() = std::max(0.01, box.size.z() - lift_m);
  raised.center.z() += 0.5 * lift_m;
  return raised;
}

PlaceEvidence LookAtPlace(const Box3& own_box, const TourGeometry& own, const Box3& other_box,
                          const TourGeometry& other, const EvidenceOptions& options) {
  options.Check();
  PlaceEvidence evidence;
  // The box grown by the margin, its bottom raised above the support.
  const double lift = options.support_clearance_m + options.box_margin_m;
  const BoxContents mine = own.Contents(RaisedBottom(own_box, lift), options.box_margin_m);
  const BoxContents theirs = other.Contents(RaisedBottom(other_box, lift), options.box_margin_m);
  evidence.own_voxels = mine.voxels;
  evidence.other_voxels = theirs.voxels;
  evidence.ratio = static_cast<double>(theirs.voxels) / static_cast<double>(std::max<int64_t>(mine.voxels, options.min_voxels));
  if (own.has_colors() && other.has_colors() && mine.points > 0 && theirs.points > 0) {
    evidence.color_distance = (mine.mean_rgb - theirs.mean_rgb).norm();
  }
  evidence.seen_fraction = other.FootprintCoverage(other_box, options.seen_margin_m,
                                                   other_box.ZMin() - options.seen_below_m, other_box.ZMax(),
                                                   options.seen_cell_m);
  evidence.by_sight_lines = options.use_sight_lines && other.has_views();
  if (evidence.ratio >= options.present_ratio &&
      evidence.color_distance <= options.max_color_distance) {
    evidence.verdict = PlaceVerdict::kStillThere;
  } else if (evidence.by_sight_lines ? other.SawPlace(other_box)
                                     : evidence.seen_fraction >= options.min_seen_fraction) {
    evidence.verdict = PlaceVerdict::kSeenEmpty;
  } else {
    evidence.verdict = PlaceVerdict::kNotSeen;
  }
  return evidence;
}

}  // namespace smnet::match
