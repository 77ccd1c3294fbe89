// Geometric evidence about one object's place in the other tour (beyond the paper): after the tours are
// aligned, the other tour's points inside the object's box say whether its surface is still there, and the
// other tour's points around and under the box say whether that tour saw the place at all. Geometry tells
// "it is still there" far better than re-identification does, also when the detector missed the object.
#pragma once

#include <string>

#include "common/box3.h"
#include "common/options.h"
#include "server/match/tour_geometry.h"

namespace smnet::match {

struct EvidenceOptions {
  // Boxes are grown by this on every face before their points are counted, metres: a detected box is off
  // by about 0.1 m at its centre.
  double box_margin_m = 0.05;
  // ... except at the bottom, which is raised by this, metres: the surface the object rests on (floor,
  // table) shows through where the object is gone and must not count as the object.
  double support_clearance_m = 0.08;
  // The object is still there when the other tour's occupied voxels in its box reach this share of its own
  // tour's (both counted in 5 cm voxels, so that densities compare).
  double present_ratio = 0.5;
  // ... and the mean colours of those points differ by at most this (Euclidean, 0-255 RGB).
  double max_color_distance = 60.0;
  // The own tour's voxels count as at least this many: an object its own tour barely saw (or one carried
  // from an earlier tour) is still there when the other tour holds this share of that many at its place.
  int min_voxels = 8;
  // The other tour saw the place when, over the box's footprint grown by seen_margin_m, at least
  // min_seen_fraction of the cells of seen_cell_m hold a point between seen_below_m under the box's bottom
  // (its support: the floor, a table) and its top. The cells are coarser than a scan's point spacing.
  double seen_cell_m = 0.1;
  double seen_margin_m = 0.2;
  double seen_below_m = 0.15;
  double min_seen_fraction = 0.1;
  // When the other tour came with its camera poses, its sight lines (TourGeometry::SawPlace) decide instead
  // whether it saw the place; the point coverage above is then only the fallback of a plain cloud.
  bool use_sight_lines = true;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
// Reads the fields above under their names.
void ReadOptions(const OptionsNode& node, EvidenceOptions* options);

enum class PlaceVerdict : uint8_t {
  // The other tour holds the object's surface at its place.
  kStillThere,
  // The other tour saw the place and the object is not there.
  kSeenEmpty,
  // The other tour never saw the place.
  kNotSeen,
};
const char* PlaceVerdictName(PlaceVerdict verdict);

struct PlaceEvidence {
  PlaceVerdict verdict = PlaceVerdict::kNotSeen;
  // Occupied 5 cm voxels in the box in the object's own tour and in the other tour.
  int64_t own_voxels = 0;
  int64_t other_voxels = 0;
  // other_voxels / max(own_voxels, EvidenceOptions::min_voxels).
  double ratio = 0.0;
  // Distance of the two mean colours, 0-255 RGB; 0 when a tour has no colours or no points there.
  double color_distance = 0.0;
  // Share of the footprint's columns where the other tour has points (EvidenceOptions).
  double seen_fraction = 0.0;
  // Whether the other tour's sight lines, not its point coverage, decided that it saw the place or not.
  bool by_sight_lines = false;
};

// `box` with its bottom raised by `lift_m` metres (its height at least 1 cm): the part above the surface
// it rests on, which shows through where the object is gone.
Box3 RaisedBottom(const Box3& box, double lift_m);

// The evidence for an object whose box is `own_box` in its own tour and `other_box` in the other tour's
// frame (the same box carried by the alignment). Throws OptionsError for bad options.
PlaceEvidence LookAtPlace(const Box3& own_box, const TourGeometry& own, const Box3& other_box,
                          const TourGeometry& other, const EvidenceOptions& options);

}  // namespace smnet::match
