// A top-down height map of a scene (cast with Embree), the free floor, support surfaces and the
// clearance to obstacles, and shortest paths on it: what layouts and tours are planned on.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "sim/environment.h"
#include "sim/renderer.h"

namespace smnet {
class OptionsNode;
}

namespace smnet::sim {

struct NavigationOptions {
  // Edge of a grid cell, metres.
  double cell_size = 0.05;
  // A cell is floor when its top surface is within this of the floor height, metres.
  double floor_tolerance = 0.03;
  // Support surfaces (receptacles) are horizontal tops between these heights above the floor, metres.
  double min_support_height = 0.25;
  double max_support_height = 1.3;
  // Cells whose top surface normal has z below this are not supports.
  double min_support_normal_z = 0.95;
  void Check() const;
};
void ReadOptions(const OptionsNode& node, NavigationOptions* options);

// Grid over the scene's x-y bounds (world frame, ceilings excluded) plus a margin of one empty cell;
// cell (ix, iy) covers origin + [ix, ix+1) x [iy, iy+1) * cell_size.
class NavigationMap {
 public:
  // Casts one downward ray per cell from 5 cm above the highest non-ceiling geometry (ceiling
  // instances excluded), or, in cells under a doorway's lintel, from 1 cm under the lintel so that
  // doorways are floor; the floor height and the doorways come from `environment`, whose frame is
  // placed in the scene's world by `world_from_environment` (b_from_a for a frame-B scene). Throws
  // InputError when the scene has no non-ceiling geometry or the grid would exceed 10^8 cells.
  NavigationMap(const Scene& scene, const Environment& environment, const NavigationOptions& options,
                const Yaw3d& world_from_environment = Yaw3d());

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double cell_size() const { return options_.cell_size; }
  Eigen::Vector2d CellCenter(int ix, int iy) const;
  // Cell containing world (x, y); false when outside the grid.
  bool CellOf(const Eigen::Vector2d& xy, int* ix, int* iy) const;

  // Height of the topmost surface in the cell (below the lintel in doorways), metres (NaN where
  // nothing is under the ray).
  float TopZ(int ix, int iy) const;
  bool IsFloor(int ix, int iy) const;
  bool IsSupport(int ix, int iy) const;
  // Distance from the cell centre to the nearest non-floor cell's centre, metres (0 on non-floor
  // cells); an exact Euclidean distance transform.
  double Clearance(int ix, int iy) const;
  double floor_z() const { return floor_z_; }

  // Shortest 8-connected path between two floor cells through cells with Clearance >= min_clearance,
  // as world (x, y) cell centres from the start's cell to the goal's cell; a diagonal move needs
  // both cells beside it allowed, so paths never squeeze between two obstacles touching at a corner.
  // Empty when start or goal is outside the grid or not allowed, or when they are not connected.
  std::vector<Eigen::Vector2d> ShortestPath(const Eigen::Vector2d& start, const Eigen::Vector2d& goal,
                                            double min_clearance) const;
  // Which cells ShortestPath from `start` with `min_clearance` reaches, row-major (iy * nx + ix):
  // one flood fill instead of a failed search per unreachable goal. All false when start is not allowed.
  std::vector<bool> ReachableFrom(const Eigen::Vector2d& start, double min_clearance) const;

  // True when the bird's-eye footprint of `box` (at z from its ZMin) rests entirely on floor cells
  // (ZMin at the floor) or entirely on support cells of one height (ZMin at that height, within
  // floor_tolerance), and no cell under it is higher than its base.
  bool FootprintRests(const Box3& box) const;

 private:
  // Whether cell (ix, iy) is inside the grid, floor and at least `min_clearance` from obstacles.
  bool Allowed(int ix, int iy, double min_clearance) const;
  // Whether the move from allowed cell (ix, iy) by (dx, dy) lands on an allowed cell without cutting a corner.
  bool CanMove(int ix, int iy, int dx, int dy, double min_clearance) const;

  NavigationOptions options_;
  Eigen::Vector2d origin_;
  int nx_ = 0;
  int ny_ = 0;
  double floor_z_ = 0.0;
  std::vector<float> top_z_;
  std::vector<float> normal_z_;
  std::vector<float> clearance_;
};

}  // namespace smnet::sim
