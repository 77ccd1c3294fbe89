// Which places a tour saw, from its camera poses and its points (beyond the paper): the server's
// counterpart of the generator's truth (sim/place_visibility.h), which has the scene's meshes where the
// server has only the tour's cloud. A sample point of a place is seen from a pose when it lies in the
// camera's image, within max_sight_m of the camera, and the sight line from the camera centre to the place
// is free of the tour's points until it enters the place's box (SightOptions::require_surface asks more).
//
// Frame: the tour's, z up, metres; points and poses in the same frame.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "common/options.h"
#include "common/tour_views.h"

namespace smnet::match {

struct SightOptions {
  // Edge of the occupancy voxels that the sight lines cross, metres: about a reconstruction's point spacing,
  // so that a wall stops every line that meets it. Memory is two bits per voxel over the tour's bounds.
  double voxel_m = 0.05;
  // A voxel blocks a sight line when it holds at least this many of the tour's points, 1 or 2: a lone point
  // is a flying pixel or depth noise in free space, which a surface's voxel is not. 2 rather than 1 made
  // 2 more of 849 objects right on a calibration split and gave 12 fewer wrong "unobserved" reports.
  int min_points = 2;
  // Most voxels; a larger tour coarsens them (two bits per voxel: 64 MiB at most).
  int64_t max_voxels = int64_t{1} << 28;
  // A pose within this distance (metres) and angle (degrees) of the last pose kept adds nothing and is
  // skipped, and at most max_poses poses are kept, evenly over the tour: the cost of a place that no pose
  // saw grows with the poses. A 30 Hz tour walked at 0.5 m/s keeps about one frame in six.
  double pose_spacing_m = 0.1;
  double pose_spacing_degrees = 5.0;
  int max_poses = 4000;
  // A place's box is grown by this on every face before its sight lines must be free, metres: a detected
  // box is off by about 0.1 m, and the object's own surface outside it must not hide its place.
  double box_margin_m = 0.1;
  // Places farther from the camera than this are not seen from it, metres (about twice a structured-light
  // sensor's range).
  double max_sight_m = 10.0;
  // Whether a measured surface (the object, or what is behind or under the place) must also close the line
  // within max_sight_m: a sensor that returned no depth there saw no space. The generator's truth counts a
  // place in view as seen at any range, and on the generated splits this test lost more places that the
  // truth calls seen (most of them beyond the realistic sensor's 4.5 m) than it gained (models/matchers.md).
  bool require_surface = false;
  // A place is seen when this many of its kNumPlaceSamples sample points are (the generator's truth: 3).
  int min_samples = 3;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
// Reads the fields above under their names.
void ReadOptions(const OptionsNode& node, SightOptions* options);

class SightLines {
 public:
  // `points` within [lo, hi] are the occluders and the surfaces that close a line. Throws OptionsError for
  // bad options and InputError for bad views (TourViews::Check).
  SightLines(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
             const TourViews& views, const SightOptions& options);

  double voxel_m() const { return voxel_m_; }
  // Whether at least min_samples of PlaceSamplePoints(place) were seen; it stops once the answer is known.
  bool PlaceSeen(const Box3& place) const;

 private:
  // The voxel of `p`, or -1 outside the bounds.
  int64_t VoxelOf(const Eigen::Vector3d& p) const;
  // The flat index of a cell inside the bounds.
  int64_t Index(const Eigen::Array3i& cell) const {
    return (int64_t{cell.z()} * dims_.y() + cell.y()) * dims_.x() + cell.x();
  }
  bool Occupied(int64_t voxel) const { return (occupied_[static_cast<size_t>(voxel) >> 6] >> (voxel & 63)) & 1u; }
  // The distance (metres) of the first blocking voxel that the segment from `from` along unit `direction`
  // meets between distances begin and end; negative when there is none.
  double FirstHit(const Eigen::Vector3d& from, const Eigen::Vector3d& direction, double begin, double end) const;
  // Whether `point`, inside or on `grown` (a place grown by box_margin_m), was seen from some pose.
  bool SampleSeen(const Box3& grown, const Eigen::Vector3d& point) const;

  SightOptions options_;
  PinholeCamera camera_;
  // Per pose: the camera centre and the camera-from-world rotation.
  std::vector<Eigen::Vector3d> centers_;
  std::vector<Eigen::Matrix3d> camera_from_world_;
  double voxel_m_ = 0.05;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  Eigen::Array3i dims_ = Eigen::Array3i::Zero();
  // One bit per voxel, x fastest, then y, then z.
  std::vector<uint64_t> occupied_;
};

}  // namespace smnet::match
