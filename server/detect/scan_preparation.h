// Makes a cloud from any reconstruction tool look like the tours the detector was trained on: 3 cm voxels
// of a gravity-aligned scan whose floor is known. It finds the floor as a plane (not a height quantile),
// levels a scan tilted by a few degrees, drops isolated points and points far below the floor or above the
// ceiling, and averages denser clouds in the training tours' 3 cm voxels. Sparser clouds (up to 10 cm)
// keep their points: each window resamples to a fixed count, and filling them in tangent patches scored
// lower (models/detector-cpu-2024.md, "Clouds from other tools").
//
// Frames and units: the input is in the scan's frame (metres, z roughly up). The prepared cloud is in the
// levelled frame `levelled_from_scan` (a rotation about the floor point below the scan's centre, so an
// untilted scan keeps its coordinates exactly), where the floor is the plane z = floor_z.
// Torch-free: the detector and its tools use it alike.
#pragma once

#include <cstdint>
#include <string>

#include "common/box3.h"
#include "common/point_cloud.h"
#include "common/rigid_transform.h"

namespace smnet {
class OptionsNode;
}  // namespace smnet

namespace smnet::detect {

struct ScanPreparationOptions {
  // Spacing of the clouds the network was trained on (tours are 3 cm voxels of raw points), metres. Every
  // cloud is averaged in voxels of this edge, anchored at the frame origin, which leaves a tour exactly as
  // it is; 0 keeps the points as they are. Cost: one pass.
  double voxel_size = 0.03;
  // Floor plane: RANSAC over a sample of `ransac_points` points for planes whose normal is within
  // max_tilt_degrees of +z; a point within plane_inlier_distance of a plane supports it (metres).
  int ransac_points = 20000;
  int ransac_iterations = 300;
  double max_tilt_degrees = 10.0;
  double plane_inlier_distance = 0.03;
  // Of the horizontal planes holding at least this fraction of the best plane's support, the lowest is the
  // floor: a large table top or a ceiling must not win over a cluttered floor.
  double min_floor_support = 0.2;
  // A scan tilted by less than this keeps its frame, degrees; a tilt larger than max_tilt_degrees is not
  // found at all (the scan is taken as levelled).
  double min_level_degrees = 0.5;
  // Points more than max_below_floor below the floor plane (reflections, noise) or more than max_height
  // above it (metres) are dropped. The sliding windows span window_size.z from the floor, so the default
  // keeps one row of windows, the only one the network was trained on.
  double max_below_floor = 0.15;
  double max_height = 3.0;
  // A point with fewer than min_neighbours other points within max(outlier_radius, 2 x spacing) is
  // dropped as isolated (metres); 0 keeps every point.
  double outlier_radius = 0.08;
  int min_neighbours = 3;

  void Check() const;
};

// Reads the fields above from the detector's `scan` mapping.
void ReadOptions(const OptionsNode& node, ScanPreparationOptions* options);

struct PreparedScan {
  // The cleaned, levelled, resampled cloud, levelled frame.
  PointCloud cloud;
  Rigid3d levelled_from_scan;
  // Height of the floor plane in the levelled frame, metres.
  double floor_z = 0.0;
  // Angle between the scan's z axis and the floor's normal, degrees (0 when it was not levelled).
  double tilt_degrees = 0.0;
  bool levelled = false;
  // Median nearest-neighbour distance of the input, metres.
  double input_spacing = 0.0;
  int64_t input_points = 0;
  int64_t dropped_isolated = 0;
  int64_t dropped_below_floor = 0;
  int64_t dropped_above_ceiling = 0;
  // Points of `cloud` when it was made (the cloud itself may be released after use).
  int64_t prepared_points = 0;

  std::string BriefReport() const;
};

// Prepares `cloud` (finite points, consistent colours: the caller checks); `seed` draws the RANSAC samples,
// so a cloud's preparation is repeatable. An empty cloud stays empty.
PreparedScan PrepareScan(const PointCloud& cloud, const ScanPreparationOptions& options, uint64_t seed);

// Maps a box found in the levelled frame back to the scan's frame: its centre exactly, its heading
// projected on the scan's xy plane (boxes are yaw-only, so a tilted scan's boxes stay upright in it).
Box3 ToScanFrame(const PreparedScan& scan, const Box3& levelled_box);
// The reverse, for boxes given in the scan's frame.
Box3 ToLevelledFrame(const PreparedScan& scan, const Box3& scan_box);

// Whether `box` (levelled frame) rests on something: on the floor (its bottom within max_gap of floor_z)
// when `on_floor`, else on the floor or on points of `cloud` under its footprint from max_gap below its
// bottom to max_gap / 2 above it (the top of a table, a shelf, or the object's own base).
bool RestsOnSupport(const PointCloud& cloud, double floor_z, const Box3& box, bool on_floor, double max_gap);

// Median distance from each of up to `samples` points (a fixed stride through the cloud) to its nearest
// other point within `max_distance` metres; max_distance when none is that close. Exposed for tests.
double MedianSpacing(const PointCloud& cloud, int samples, double max_distance);

}  // namespace smnet::detect
