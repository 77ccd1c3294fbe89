// Alignment of two tours from their static structure (beyond the paper): the gravity-aligned b_from_a (yaw
// about +z, then a translation) that registers tour A's point cloud onto tour B's. It refines the objects'
// alignment by ICP, and registers the tours from scratch when too few objects agree on a transform or the
// refinement fails. PCL stays inside the .cc: FPFH features on voxel-downsampled clouds, a prerejective
// RANSAC over feature correspondences, then ICP, the result projected onto yaw + translation.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "common/options.h"
#include "common/point_cloud.h"
#include "common/rigid_transform.h"

namespace smnet::match {

struct StructureRegistrationOptions {
  // Both clouds are reduced to their points this high above their lowest point (walls and furniture, not
  // the floor), one per voxel of this edge, metres.
  double min_height_m = 0.3;
  double max_height_m = 2.0;
  double voxel_size_m = 0.15;
  // Radii of the normal estimation and of the FPFH features, metres.
  double normal_radius_m = 0.4;
  double feature_radius_m = 0.75;
  // RANSAC iterations over feature correspondences, and the distance within which a point of A, moved by a
  // hypothesis, counts as on B's structure, metres (the ICP refinement uses the same distance).
  int ransac_iterations = 20000;
  double inlier_distance_m = 0.2;
  // Least fraction of A's points on B's structure for an accepted registration (walls and floor that both
  // tours saw; objects that moved and parts seen by one tour only are the rest).
  double min_inlier_fraction = 0.3;
  int icp_iterations = 30;
  // Refine the objects' alignment on the structure when the objects agree on one (object centres are
  // detections, off by about 0.1 m each; walls are not); false: use the structure only when they do not.
  // Off by default: on 20 test episodes it halves the alignment error but moves the change states by less
  // than a standard error, and it reads both tours' clouds at every commit (models/matchers.md).
  bool refine_object_alignment = false;
  // A refinement that leaves fewer of A's points than this on B's structure is checked against a
  // registration from scratch, and the better supported is kept (a wrong object alignment, such as a room
  // turned by a quarter, refines to about half; a right one to 0.8-0.9).
  double confident_inlier_fraction = 0.7;
  // Seed of the RANSAC sampling.
  unsigned seed = 0;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
// Reads the fields above under their names.
void ReadOptions(const OptionsNode& node, StructureRegistrationOptions* options);

struct StructureRegistrationResult {
  bool ok = false;
  // Points in A's frame to B's; identity when !ok.
  Yaw3d b_from_a;
  // Of A's downsampled points, the fraction within inlier_distance_m of B's after b_from_a, and their
  // root mean square distance, metres.
  double inlier_fraction = 0.0;
  double rms_m = 0.0;
  // One line: the transform and its support, or why it failed.
  std::string BriefReport() const;
};

// Both tours' structure, downsampled once, registered from scratch or from an estimate. Thread-compatible.
class StructureRegistration {
 public:
  // `a` in tour A's frame, `b` in tour B's (z up, metres). Throws OptionsError for bad options.
  StructureRegistration(const PointCloud& a, const PointCloud& b, const StructureRegistrationOptions& options);
  ~StructureRegistration();
  StructureRegistration(StructureRegistration&&) noexcept;
  StructureRegistration& operator=(StructureRegistration&&) noexcept;

  // From scratch: FPFH correspondences, RANSAC, then ICP from each quarter turn of its result. Fails (!ok)
  // when a cloud has too few points after downsampling, RANSAC finds no hypothesis, or the best refined one
  // leaves fewer than min_inlier_fraction of A's points on B's structure. Computed once, then remembered.
  StructureRegistrationResult Register() const;
  // ICP from `initial`, coarse to fine; fails as Register does.
  StructureRegistrationResult Refine(const Yaw3d& initial) const;
  // Refine(*initial) when an initial estimate is given and it reaches confident_inlier_fraction; otherwise
  // the better supported of that refinement and Register().
  StructureRegistrationResult Align(const std::optional<Yaw3d>& initial) const;

 private:
  StructureRegistrationResult RegisterFromScratch() const;

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::match
