// Alignment of two tours from their static structure (beyond the paper), for when too few objects agree on
// a transform: the gravity-aligned b_from_a (yaw about +z, then a translation) that registers tour A's point
// cloud onto tour B's. PCL stays inside the .cc: FPFH features on voxel-downsampled clouds, a prerejective
// RANSAC over feature correspondences, then ICP, the result projected onto yaw + translation.
#pragma once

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

// Registers cloud `a` (tour A's frame, z up, metres) onto cloud `b` (tour B's frame). Fails (!ok) when a
// cloud has too few points after downsampling, RANSAC finds no hypothesis, or the refined one leaves fewer
// than min_inlier_fraction of A's points on B's structure. Throws OptionsError for bad options.
StructureRegistrationResult RegisterStructure(const PointCloud& a, const PointCloud& b,
                                              const StructureRegistrationOptions& options);

}  // namespace smnet::match
