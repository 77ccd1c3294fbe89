// Makes a cloud from any reconstruction tool look like the tours the detector was trained on: 3 cm voxels
// of a gravity-aligned scan whose floor is known. It finds the floor as a plane (not a height quantile),
// levels a scan tilted by a few degrees, drops isolated points and points far below the floor or above the
// ceiling, and averages denser clouds in the training tours' 3 cm voxels. Clouds near 10 cm spacing are
// filled along the segments between neighbouring points before those voxels; sparser clouds up to 8 cm keep
// their points, which the network copes with (models/detector-homes-2026.md, "Clouds from other tools").
//
// Only the floor (the ScanFrame) needs the whole cloud. Everything else is done in square cells of the
// levelled frame, each from the raw points within PreparationMargin of it, so that a cell's prepared
// points depend only on the raw points near it: cells are prepared in parallel, and a tour that streams in
// has its cells prepared as they are complete (DetectionStream in detector.h).
//
// Frames and units: the input is in the scan's frame (metres, z roughly up). The prepared cloud is in the
// levelled frame `levelled_from_scan` (a rotation about the floor point below the scan's centre, so an
// untilted scan keeps its coordinates exactly), where the floor is the plane z = floor_z.
// Torch-free: the detector and its tools use it alike.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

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
  // A scan whose points lie more than fill_above_spacing apart (ScanFrame::spacing, metres; 0, or voxel_size
  // 0, never fills) gets points every voxel_size along each segment between two of its points at most
  // fill_reach x that spacing apart (the spacing capped at kMaxPreparationSpacing), colours blended: it fills
  // a sampled surface without reaching past its samples. Voxel means 10 cm apart measure 6.6 cm and score
  // 0.025 mAP higher filled; 8 cm ones measure 5.6 cm and score 0.04 lower filled; tours measure 2.2 cm.
  // Cost: about 15 points per raw point at 10 cm, and a wider margin per cell for every cloud.
  double fill_above_spacing = 0.06;
  double fill_reach = 1.8;
  // Edge of the square cells the points are prepared in (x and y of the levelled frame, anchored at its
  // origin), metres. Any edge gives the same points; smaller cells re-read more margin points (about
  // (1 + 2 margin / cell_size)^2 reads per point), larger ones give a streamed tour's cells later.
  double cell_size = 2.0;

  void Check() const;
};

// Reads the fields above from the detector's `scan` mapping.
void ReadOptions(const OptionsNode& node, ScanPreparationOptions* options);

// How many of a scan's first points ScanFrame::spacing is measured on.
constexpr size_t kSpacingPoints = 300000;

// The spacing used for the isolation radius is capped here, metres: the sparsest clouds the detector
// takes are 10 cm apart.
constexpr double kMaxPreparationSpacing = 0.1;

// How far beyond its cell a cell's preparation reads raw points, metres: one voxel (a voxel's mean may lie
// in the cell while some of its points do not) plus the largest isolation radius, plus the longest filled
// segment when filling is on.
double PreparationMargin(const ScanPreparationOptions& options);

// The whole-cloud part of a preparation: the floor plane and the levelling it implies.
struct ScanFrame {
  Rigid3d levelled_from_scan;
  // The floor plane in the scan's frame: floor_normal . p = floor_offset, floor_normal.z > 0.
  Eigen::Vector3d floor_normal = Eigen::Vector3d::UnitZ();
  double floor_offset = 0.0;
  // Height of the floor plane in the levelled frame, metres.
  double floor_z = 0.0;
  // Angle between the scan's z axis and the floor's normal, degrees (0 when it was not levelled).
  double tilt_degrees = 0.0;
  bool levelled = false;
  // Median nearest-neighbour distance of the first kSpacingPoints points the frame was estimated from
  // (MedianSpacing of 2000 of them within 0.25 m), metres: whether the scan is filled (fill_above_spacing)
  // and how far. The first points only, so that a streamed tour measures it once.
  double spacing = 0.0;

  // The largest height difference between this frame's floor plane and `other`'s over the scan-frame
  // rectangle [lo, hi] (x, y), metres; infinity when one frame levels the scan and the other does not.
  double FloorGap(const ScanFrame& other, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) const;
  // Equal to the last bit.
  bool operator==(const ScanFrame& other) const;
};

// The frame of `cloud` (finite points): of the near-horizontal RANSAC planes with enough support, the
// best supported of those lying lowest, `seed` drawing the samples; without one, the plane z = lowest point.
ScanFrame EstimateScanFrame(const PointCloud& cloud, const ScanPreparationOptions& options, uint64_t seed);
// The same for the first `count` points of `parts` taken in order (read in place), with their xy bounds;
// `head_spacing`, when given, is HeadSpacing(parts, count), measured before on the same points.
ScanFrame EstimateScanFrame(const std::vector<const PointCloud*>& parts, size_t count,
                            const ScanPreparationOptions& options, uint64_t seed, Eigen::Vector2d* lo_xy = nullptr,
                            Eigen::Vector2d* hi_xy = nullptr, std::optional<double> head_spacing = std::nullopt);
// ScanFrame::spacing of the first `count` points of `parts` taken in order: the MedianSpacing of their first
// min(count, kSpacingPoints), metres.
double HeadSpacing(const std::vector<const PointCloud*>& parts, size_t count);

// A preparation cell: the column [i, i + 1) x [j, j + 1) cell_size of the levelled frame.
struct CellKey {
  int32_t i = 0;
  int32_t j = 0;
  bool operator<(const CellKey& o) const { return j != o.j ? j < o.j : i < o.i; }
  bool operator==(const CellKey& o) const { return i == o.i && j == o.j; }
};

// The cell holding levelled point `p`.
CellKey CellOf(const Eigen::Vector3f& p, double cell_size);

// The raw points of a scan in the preparation's cells: each cell with every point within
// PreparationMargin of it (levelled), in the order of their parts and, within a part, of its points, so
// that the parts of a cloud may be added in any order.
class ScanCells {
 public:
  ScanCells(const ScanFrame& frame, const ScanPreparationOptions& options);

  // Adds part `part` (scan frame, finite points), replacing a part of that number; returns the cells
  // whose points changed.
  std::vector<CellKey> Add(uint32_t part, const PointCloud& points);
  // What PrepareCell reads for cell `key`: its raw points and those of its margin, levelled.
  PointCloud Region(const CellKey& key) const;
  // Every cell holding a point of its own (not only margin points), in CellKey order.
  std::vector<CellKey> Keys() const;
  const ScanFrame& frame() const { return frame_; }

 private:
  ScanFrame frame_;
  ScanPreparationOptions options_;
  double margin_;
  // One part's points in a cell's region (levelled), `owned` of them in the cell itself.
  struct Segment {
    PointCloud points;
    int64_t owned = 0;
  };
  struct CellRegion {
    std::map<uint32_t, Segment> parts;
    int64_t owned = 0;
  };
  std::map<CellKey, CellRegion> regions_;
};

// One prepared cell: its points (levelled frame) and what its preparation dropped.
struct PreparedCell {
  CellKey key;
  PointCloud cloud;
  // Median nearest-neighbour distance of the cell's raw points, metres.
  double spacing = 0.0;
  int64_t raw_points = 0;
  // Whether the cell was filled (fill_above_spacing).
  bool filled = false;
  int64_t dropped_isolated = 0;
  int64_t dropped_below_floor = 0;
  int64_t dropped_above_ceiling = 0;
};

// Prepares cell `key` from `region` (ScanCells::Region): drops the points below the floor or above the
// ceiling, averages voxels, drops isolated points (within max(outlier_radius, 2 x max(cell spacing,
// voxel)), the spacing capped at kMaxPreparationSpacing), fills a sparse scan's cell (fill_above_spacing),
// averages voxels again and keeps the points of the cell.
PreparedCell PrepareCell(const PointCloud& region, const CellKey& key, const ScanFrame& frame,
                         const ScanPreparationOptions& options);

struct PreparedScan {
  // The cleaned, levelled, resampled cloud, levelled frame: cell after cell in CellKey order.
  PointCloud cloud;
  ScanFrame frame;
  // Median over the cells of their raw points' nearest-neighbour distance, metres.
  double input_spacing = 0.0;
  int64_t input_points = 0;
  // Whether its cells were filled (fill_above_spacing).
  bool filled = false;
  int64_t dropped_isolated = 0;
  int64_t dropped_below_floor = 0;
  int64_t dropped_above_ceiling = 0;
  // Points of `cloud` when it was made (the cloud itself may be released after use).
  int64_t prepared_points = 0;

  std::string BriefReport() const;
};

// Prepares `cloud` (finite points, consistent colours: the caller checks) in its own frame
// (EstimateScanFrame; `seed` draws the RANSAC samples, so a cloud's preparation is repeatable), its cells in
// parallel. An empty cloud stays empty.
PreparedScan PrepareScan(const PointCloud& cloud, const ScanPreparationOptions& options, uint64_t seed);
// The same in a given frame.
PreparedScan PrepareScan(const PointCloud& cloud, const ScanFrame& frame, const ScanPreparationOptions& options);
// The scan of prepared cells (in CellKey order) in `frame`.
PreparedScan MergeCells(const std::vector<const PreparedCell*>& cells, const ScanFrame& frame, int64_t input_points);

// Maps a box found in the levelled frame back to the scan's frame: its centre exactly, its heading
// projected on the scan's xy plane (boxes are yaw-only, so a tilted scan's boxes stay upright in it).
Box3 ToScanFrame(const ScanFrame& frame, const Box3& levelled_box);
// The reverse, for boxes given in the scan's frame.
Box3 ToLevelledFrame(const ScanFrame& frame, const Box3& scan_box);

// Whether `box` (levelled frame) rests on something: on the floor (its bottom within max_gap of floor_z)
// when `on_floor`, else on the floor or on points of `cloud` under its footprint from max_gap below its
// bottom to max_gap / 2 above it (the top of a table, a shelf, or the object's own base).
bool RestsOnSupport(const PointCloud& cloud, double floor_z, const Box3& box, bool on_floor, double max_gap);

// Adds a point every `step` metres along each segment between two points of `cloud` at most `reach` metres
// apart, its colour blended between theirs; the cloud's own points come first. Exposed for tests.
PointCloud FillBetweenNeighbours(const PointCloud& cloud, double reach, double step);

// Median distance from each of up to `samples` points (a fixed stride through the cloud) to its nearest
// other point within `max_distance` metres; max_distance when none is that close. Exposed for tests.
double MedianSpacing(const PointCloud& cloud, int samples, double max_distance);

}  // namespace smnet::detect
