// A tour's cloud indexed in vertical columns for the change step (beyond the paper): its floor height, its
// static structure in plan view (the columns that hold vertical surfaces: walls, furniture sides), the places
// it saw anything, and the points inside a box. Built once per tour; every query is then local.
//
// Frame: the tour's, z up, metres. The columns are square xy cells of `cell_m()` over the cloud's robust xy
// bounds; points outside those bounds (the outlier tails) are dropped.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "common/options.h"
#include "common/point_cloud.h"
#include "common/tour_views.h"
#include "server/match/sight_lines.h"

namespace smnet::match {

struct TourGeometryOptions {
  // Edge of the xy columns, metres. Walls are located to a fraction of it; memory is 4 bytes per column.
  double cell_m = 0.05;
  // Most columns; a larger xy extent coarsens the cells so that a cloud of any extent stays bounded.
  int64_t max_cells = 8'000'000;
  // Share of the points dropped at each end of x, y and z as outliers (isolated far points of a scan).
  double outlier_fraction = 0.001;
  // Structure: points this high above the floor, metres (walls and furniture, not the floor, not the ceiling).
  double structure_min_height_m = 0.3;
  double structure_max_height_m = 2.0;
  // A column is structure when its points in that band occupy at least this many 10 cm height slabs: a
  // vertical surface, not a table top or a stray point.
  int structure_min_slabs = 3;
  // Edge of the cells of the coverage map (where the tour has any point), metres.
  double coverage_cell_m = 0.25;
  // The sight lines of a tour uploaded with its camera poses (SightLines).
  SightOptions sight;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
// Reads the fields above under their names, and the mapping sight.
void ReadOptions(const OptionsNode& node, TourGeometryOptions* options);

// What a tour holds inside one box.
struct BoxContents {
  // Points inside the box.
  int64_t points = 0;
  // Occupied voxels inside it: xy columns times 5 cm height slabs; unlike `points`, it does not grow with the
  // density of the scan.
  int64_t voxels = 0;
  // Mean colour of those points, 0-255 per channel; zero without points or colours.
  Eigen::Vector3d mean_rgb = Eigen::Vector3d::Zero();
};

class TourGeometry {
 public:
  // `views` are the tour's camera poses, empty for a plain cloud. Throws OptionsError for bad options and
  // InputError for a cloud with non-finite positions or bad views (TourViews::Check).
  TourGeometry(const PointCloud& cloud, const TourGeometryOptions& options, const TourViews& views = {});

  // Height of the floor, metres: the densest 2 cm height slab within 1 m above the cloud's lowest points
  // (its outlier tail dropped), refined to the mean of the points within 3 cm of it. 0 for an empty cloud.
  double floor_z() const { return floor_z_; }
  double cell_m() const { return cell_m_; }
  // Points kept after dropping the outlier tails.
  size_t num_points() const { return positions_.size(); }
  bool has_colors() const { return !colors_.empty(); }
  // One xy point per structure column: the mean of its points in the structure band, metres.
  const std::vector<Eigen::Vector2d>& structure() const { return structure_; }

  // Whether the tour came with camera poses, so that SawPlace can answer.
  bool has_views() const { return sight_.has_value(); }
  // Whether the tour saw `place` (SightLines::PlaceSeen); only with has_views().
  bool SawPlace(const Box3& place) const;

  // Whether the tour has a point, at any height, in the coverage cell of `xy` or one of its 8 neighbours.
  bool Covers(const Eigen::Vector2d& xy) const;
  // The points inside `box` grown by `margin_m` on every face.
  BoxContents Contents(const Box3& box, double margin_m = 0.0) const;
  // Of the square cells of edge `cell_m` (at least cell_m()) whose centres lie under `box`'s footprint grown
  // by `margin_m`, the fraction in which the tour has a point between heights z_min and z_max (tour frame,
  // metres); cells outside the tour's bounds count as unseen. Cells coarser than the scan's spacing keep it
  // independent of the density.
  double FootprintCoverage(const Box3& box, double margin_m, double z_min, double z_max, double cell_m) const;

 private:
  // Index of the column of `xy`, or -1 outside the bounds.
  int64_t ColumnOf(double x, double y) const;
  // Visits the columns overlapping the xy rectangle [lo, hi]: f(column index).
  template <typename F>
  void ForColumns(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, F&& f) const;

  TourGeometryOptions options_;
  double floor_z_ = 0.0;
  double cell_m_ = 0.05;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  int64_t nx_ = 0, ny_ = 0;
  // Points sorted by column; column c holds positions_[offsets_[c], offsets_[c + 1]).
  std::vector<uint32_t> offsets_;
  std::vector<Eigen::Vector3f> positions_;
  std::vector<Rgb> colors_;
  std::vector<Eigen::Vector2d> structure_;
  // Coverage map: whether each coverage cell holds a point.
  Eigen::Vector2d coverage_origin_ = Eigen::Vector2d::Zero();
  int64_t coverage_nx_ = 0, coverage_ny_ = 0;
  double coverage_cell_m_ = 0.25;
  std::vector<char> coverage_;
  std::optional<SightLines> sight_;
};

}  // namespace smnet::match
