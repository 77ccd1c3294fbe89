#include "sim/navigation.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <queue>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "sim/mesh.h"
#include "tests/sim/scene_fixtures.h"

namespace smnet::sim {
namespace {

constexpr double kSqrt2 = 1.41421356237309504880;

using fixtures::AddBoxInstance;

Environment WalledRoom(double sx, double sy) { return fixtures::WalledRoom(sx, sy, /*ceiling=*/true); }

// The 6 x 4 m room with a solid table 1.2 x 0.8 m, 0.75 m high, over [3.4, 4.6] x [2.1, 2.9].
Environment RoomWithTable() {
  Environment environment = WalledRoom(6.0, 4.0);
  AddBoxInstance(&environment.scene, {4.0, 2.5, 0.375}, {1.2, 0.8, 0.75});
  return environment;
}

bool InRect(const Eigen::Vector2d& p, double x0, double x1, double y0, double y1) {
  return p.x() > x0 && p.x() < x1 && p.y() > y0 && p.y() < y1;
}

Box3 MakeBox(const Eigen::Vector3d& center, const Eigen::Vector3d& size, double yaw = 0.0) {
  Box3 box;
  box.center = center;
  box.size = size;
  box.yaw = yaw;
  return box;
}

// Brute-force clearance of cell (ix, iy): distance to the nearest non-floor cell centre.
double BruteForceClearance(const NavigationMap& nav, int ix, int iy) {
  if (!nav.IsFloor(ix, iy)) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (int y = 0; y < nav.ny(); ++y) {
    for (int x = 0; x < nav.nx(); ++x) {
      if (!nav.IsFloor(x, y)) best = std::min(best, std::hypot(double(x - ix), double(y - iy)));
    }
  }
  return best * nav.cell_size();
}

// Dijkstra from `start` over the same moves as ShortestPath (8-connected, no corner cutting): the
// distance in metres to every cell, infinity where unreachable.
std::vector<double> DijkstraDistances(const NavigationMap& nav, const Eigen::Vector2d& start, double min_clearance) {
  std::vector<double> dist(size_t(nav.nx()) * nav.ny(), std::numeric_limits<double>::infinity());
  const auto ok = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < nav.nx() && y < nav.ny() && nav.IsFloor(x, y) &&
           nav.Clearance(x, y) >= min_clearance;
  };
  int sx = 0, sy = 0;
  if (!nav.CellOf(start, &sx, &sy) || !ok(sx, sy)) return dist;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  dist[sy * nav.nx() + sx] = 0.0;
  queue.emplace(0.0, sy * nav.nx() + sx);
  while (!queue.empty()) {
    const auto [d, i] = queue.top();
    queue.pop();
    if (d > dist[i]) continue;
    const int x = i % nav.nx(), y = i / nav.nx();
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx == 0 && dy == 0) || !ok(x + dx, y + dy)) continue;
        if (dx != 0 && dy != 0 && (!ok(x + dx, y) || !ok(x, y + dy))) continue;
        const double nd = d + (dx != 0 && dy != 0 ? kSqrt2 : 1.0);
        const int j = (y + dy) * nav.nx() + x + dx;
        if (nd < dist[j]) {
          dist[j] = nd;
          queue.emplace(nd, j);
        }
      }
    }
  }
  for (double& d : dist) d *= nav.cell_size();
  return dist;
}

double DijkstraLength(const NavigationMap& nav, const Eigen::Vector2d& start, const Eigen::Vector2d& goal,
                      double min_clearance) {
  int gx = 0, gy = 0;
  if (!nav.CellOf(goal, &gx, &gy)) return -1.0;
  const double d = DijkstraDistances(nav, start, min_clearance)[gy * nav.nx() + gx];
  return std::isfinite(d) ? d : -1.0;
}

double PolylineLength(const std::vector<Eigen::Vector2d>& path) {
  double length = 0.0;
  for (size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  return length;
}

TEST(NavigationMap, FloorSupportAndTopHeightsOfARoomWithATable) {
  const Environment environment = RoomWithTable();
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  // The grid spans the walls plus one margin cell per side, not the much larger ceiling.
  EXPECT_NEAR(nav.nx() * nav.cell_size(), 6.2 + 0.1, 0.051);
  EXPECT_NEAR(nav.ny() * nav.cell_size(), 4.2 + 0.1, 0.051);
  int floor_cells = 0, support_cells = 0;
  for (int iy = 0; iy < nav.ny(); ++iy) {
    for (int ix = 0; ix < nav.nx(); ++ix) {
      const Eigen::Vector2d c = nav.CellCenter(ix, iy);
      const bool in_room = InRect(c, 0.0, 6.0, 0.0, 4.0);
      const bool on_table = InRect(c, 3.4, 4.6, 2.1, 2.9);
      const bool in_wall = !in_room && InRect(c, -0.1, 6.1, -0.1, 4.1);
      ASSERT_EQ(nav.IsFloor(ix, iy), in_room && !on_table) << c.transpose();
      ASSERT_EQ(nav.IsSupport(ix, iy), on_table) << c.transpose();
      const float top = nav.TopZ(ix, iy);
      if (on_table) {
        EXPECT_NEAR(top, 0.75, 1e-4);
      } else if (in_room) {
        EXPECT_NEAR(top, 0.0, 1e-4);
      } else if (in_wall) {
        EXPECT_NEAR(top, 2.5, 1e-4);
      } else {
        EXPECT_TRUE(std::isnan(top)) << c.transpose();
      }
      floor_cells += nav.IsFloor(ix, iy);
      support_cells += nav.IsSupport(ix, iy);
    }
  }
  EXPECT_EQ(floor_cells, 120 * 80 - 24 * 16);
  EXPECT_EQ(support_cells, 24 * 16);
}

TEST(NavigationMap, TiltedAndOutOfRangeTopsAreNotSupports) {
  Environment environment = WalledRoom(6.0, 4.0);
  // A box whose top is too high for a receptacle, and a wedge-like tilted slab.
  AddBoxInstance(&environment.scene, {1.0, 1.0, 0.8}, {0.6, 0.6, 1.6});
  auto slab = std::make_shared<TriangleMesh>();
  Rigid3d tilt(Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX())), Eigen::Vector3d::Zero());
  AddBox(slab.get(), Eigen::Vector3f(0.6f, 0.6f, 0.05f), slab->AddMaterial(Material()), tilt);
  SceneInstance instance;
  instance.mesh = slab;
  instance.world_from_mesh = Yaw3d(0.0, Eigen::Vector3d(4.0, 2.0, 0.7));
  environment.scene.instances.push_back(instance);
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  int ix = 0, iy = 0;
  ASSERT_TRUE(nav.CellOf({1.0, 1.0}, &ix, &iy));
  EXPECT_NEAR(nav.TopZ(ix, iy), 1.6, 1e-4);
  EXPECT_FALSE(nav.IsSupport(ix, iy));
  EXPECT_FALSE(nav.IsFloor(ix, iy));
  ASSERT_TRUE(nav.CellOf({4.0, 2.0}, &ix, &iy));
  EXPECT_GT(nav.TopZ(ix, iy), 0.7f);
  EXPECT_FALSE(nav.IsSupport(ix, iy));
  for (int y = 0; y < nav.ny(); ++y) {
    for (int x = 0; x < nav.nx(); ++x) ASSERT_FALSE(nav.IsSupport(x, y));
  }
}

TEST(NavigationMap, ClearanceIsTheExactDistanceToTheNearestObstacleCell) {
  // Random pillars make an irregular obstacle set for the two-pass transform.
  Environment environment = WalledRoom(3.0, 3.0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> position(0.0, 3.0), size(0.05, 0.4);
  for (int i = 0; i < 12; ++i) {
    AddBoxInstance(&environment.scene, {position(rng), position(rng), 0.5}, {size(rng), size(rng), 1.0});
  }
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  int floor_cells = 0;
  for (int iy = 0; iy < nav.ny(); ++iy) {
    for (int ix = 0; ix < nav.nx(); ++ix) {
      ASSERT_NEAR(nav.Clearance(ix, iy), BruteForceClearance(nav, ix, iy), 1e-5) << ix << " " << iy;
      floor_cells += nav.IsFloor(ix, iy);
    }
  }
  EXPECT_GT(floor_cells, 2000);

  // In the table room, a point far from the table is as far from obstacles as from the nearest wall.
  const Environment room = RoomWithTable();
  const NavigationMap table_nav(room.scene, room, NavigationOptions());
  int ix = 0, iy = 0;
  ASSERT_TRUE(table_nav.CellOf({1.22, 1.72}, &ix, &iy));
  const Eigen::Vector2d c = table_nav.CellCenter(ix, iy);
  // The nearest wall cell centre is at x = -0.025 (wall cells start at x = -0.1).
  EXPECT_NEAR(table_nav.Clearance(ix, iy), c.x() + 0.025, 1e-5);
}

TEST(NavigationMap, ShortestPathGoesAroundAPartitionAndIsOptimal) {
  Environment environment = WalledRoom(6.0, 4.0);
  // A partition from the bottom wall up to y = 3 at x in [1.9, 2.1], leaving a 1 m gap.
  AddBoxInstance(&environment.scene, {2.0, 1.5, 1.0}, {0.2, 3.0, 2.0});
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  const Eigen::Vector2d start(1.0, 1.0), goal(3.5, 1.0);
  for (double min_clearance : {0.0, 0.3}) {
    const std::vector<Eigen::Vector2d> path = nav.ShortestPath(start, goal, min_clearance);
    ASSERT_FALSE(path.empty()) << min_clearance;
    int ix = 0, iy = 0;
    ASSERT_TRUE(nav.CellOf(start, &ix, &iy));
    EXPECT_EQ(path.front(), nav.CellCenter(ix, iy));
    ASSERT_TRUE(nav.CellOf(goal, &ix, &iy));
    EXPECT_EQ(path.back(), nav.CellCenter(ix, iy));
    double highest_y = 0.0;
    for (size_t i = 0; i < path.size(); ++i) {
      ASSERT_TRUE(nav.CellOf(path[i], &ix, &iy));
      ASSERT_TRUE(nav.IsFloor(ix, iy));
      ASSERT_GE(nav.Clearance(ix, iy), min_clearance);
      if (i > 0) {
        const double step = (path[i] - path[i - 1]).norm();
        ASSERT_GT(step, 0.5 * nav.cell_size());
        ASSERT_LE(step, kSqrt2 * nav.cell_size() + 1e-9);
      }
      highest_y = std::max(highest_y, path[i].y());
    }
    // It must pass through the gap above the partition.
    EXPECT_GT(highest_y, 3.0);
    const double reference = DijkstraLength(nav, start, goal, min_clearance);
    EXPECT_NEAR(PolylineLength(path), reference, 1e-6) << min_clearance;
    // Around the partition's top end at clearance c: at least the two straight legs via (2, 3 + c).
    const Eigen::Vector2d corner(2.0, 3.0 + min_clearance);
    EXPECT_GT(PolylineLength(path), (corner - start).norm() + (goal - corner).norm() - 0.2);
  }
  // A clearance the 1 m gap cannot give disconnects the two sides; walls and outside cells are not allowed.
  EXPECT_TRUE(nav.ShortestPath(start, goal, 0.6).empty());
  EXPECT_FALSE(nav.ShortestPath(start, {1.0, 3.0}, 0.6).empty());
  EXPECT_TRUE(nav.ShortestPath(start, {2.0, 1.0}, 0.0).empty());
  EXPECT_TRUE(nav.ShortestPath({-5.0, 1.0}, goal, 0.0).empty());
  const std::vector<Eigen::Vector2d> same = nav.ShortestPath(start, start, 0.3);
  ASSERT_EQ(same.size(), 1u);

  // The flood fill reaches exactly the cells the reference search reaches.
  for (double min_clearance : {0.0, 0.3, 0.6}) {
    const std::vector<bool> reachable = nav.ReachableFrom(start, min_clearance);
    const std::vector<double> dist = DijkstraDistances(nav, start, min_clearance);
    ASSERT_EQ(reachable.size(), dist.size());
    size_t num_reached = 0;
    for (size_t i = 0; i < dist.size(); ++i) {
      ASSERT_EQ(reachable[i], std::isfinite(dist[i])) << i;
      num_reached += reachable[i];
    }
    EXPECT_GT(num_reached, 500u) << min_clearance;
    int ix = 0, iy = 0;
    ASSERT_TRUE(nav.CellOf(goal, &ix, &iy));
    EXPECT_EQ(reachable[size_t(iy) * nav.nx() + ix], min_clearance < 0.5) << min_clearance;
  }
  for (bool reached : nav.ReachableFrom({2.0, 1.0}, 0.0)) ASSERT_FALSE(reached);
}

TEST(NavigationMap, ShortestPathDoesNotCutBetweenDiagonalObstacles) {
  Environment environment = WalledRoom(2.0, 2.0);
  // Two pillars touching at the corner (1, 1) split the room into two halves joined only diagonally.
  AddBoxInstance(&environment.scene, {0.5, 1.5, 0.5}, {1.0, 1.0, 1.0});
  AddBoxInstance(&environment.scene, {1.5, 0.5, 0.5}, {1.0, 1.0, 1.0});
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  EXPECT_TRUE(nav.ShortestPath({0.5, 0.5}, {1.5, 1.5}, 0.0).empty());
  EXPECT_LT(DijkstraLength(nav, {0.5, 0.5}, {1.5, 1.5}, 0.0), 0.0);
}

// Two 3 x 3 m rooms split at x = 3 by a wall with a 1.1 m doorway at y in [1, 2.1] under a lintel
// from 2.1 m to the wall top.
Environment RoomsWithADoorway() {
  Environment environment = WalledRoom(6.0, 3.0);
  AddBoxInstance(&environment.scene, {3.0, 0.5, 1.25}, {0.1, 1.0, 2.5});
  AddBoxInstance(&environment.scene, {3.0, 2.55, 1.25}, {0.1, 0.9, 2.5});
  AddBoxInstance(&environment.scene, {3.0, 1.55, 2.3}, {0.1, 1.1, 0.4});
  Box3 door;
  door.center = Eigen::Vector3d(3.0, 1.55, 1.05);
  door.size = Eigen::Vector3d(0.1, 1.1, 2.1);
  environment.doors.push_back(door);
  return environment;
}

TEST(NavigationMap, DoorwaysUnderALintelAreFloor) {
  const Environment environment = RoomsWithADoorway();
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  int ix = 0, iy = 0;
  ASSERT_TRUE(nav.CellOf({3.01, 1.55}, &ix, &iy));
  EXPECT_TRUE(nav.IsFloor(ix, iy));
  EXPECT_NEAR(nav.Clearance(ix, iy), 0.55, 0.06);
  ASSERT_TRUE(nav.CellOf({3.01, 0.5}, &ix, &iy));
  EXPECT_FALSE(nav.IsFloor(ix, iy));
  EXPECT_NEAR(nav.TopZ(ix, iy), 2.5, 1e-4);
  EXPECT_FALSE(nav.ShortestPath({1.5, 1.5}, {4.5, 1.5}, 0.35).empty());

  // Without the doorway the lintel's top hides the floor, and the rooms are apart.
  Environment no_doors = environment;
  no_doors.doors.clear();
  const NavigationMap closed(no_doors.scene, no_doors, NavigationOptions());
  EXPECT_TRUE(closed.ShortestPath({1.5, 1.5}, {4.5, 1.5}, 0.0).empty());

  // A scene moved off the environment's frame finds its doorways with world_from_environment.
  const Yaw3d moved(2.0, Eigen::Vector3d(-7.0, 3.0, 0.0));
  Scene scene = environment.scene;
  for (SceneInstance& instance : scene.instances) instance.world_from_mesh = moved * instance.world_from_mesh;
  const NavigationMap moved_nav(scene, environment, NavigationOptions(), moved);
  const Eigen::Vector2d a = (moved * Eigen::Vector3d(1.5, 1.5, 0.0)).head<2>();
  const Eigen::Vector2d b = (moved * Eigen::Vector3d(4.5, 1.5, 0.0)).head<2>();
  EXPECT_FALSE(moved_nav.ShortestPath(a, b, 0.35).empty());
}

TEST(NavigationMap, FootprintRestsOnTheFloorOrOneSupportOnly) {
  const Environment environment = RoomWithTable();
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  const Eigen::Vector3d size(0.4, 0.4, 0.3);
  EXPECT_TRUE(nav.FootprintRests(MakeBox({1.0, 1.0, 0.15}, size, 0.3)));
  EXPECT_TRUE(nav.FootprintRests(MakeBox({4.0, 2.5, 0.75 + 0.15}, size)));
  // A 0.5 m square at 45 degrees has a 0.71 m diagonal and still fits the 0.8 m deep table.
  EXPECT_TRUE(nav.FootprintRests(MakeBox({4.0, 2.5, 0.75 + 0.15}, {0.5, 0.5, 0.3}, M_PI / 4)));
  // Against the wall but not into it.
  EXPECT_TRUE(nav.FootprintRests(MakeBox({0.21, 1.0, 0.15}, size)));
  // Overlapping a wall, half off the table, on the floor across the table's edge, floating, sunk, off the map.
  EXPECT_FALSE(nav.FootprintRests(MakeBox({0.1, 1.0, 0.15}, size)));
  EXPECT_FALSE(nav.FootprintRests(MakeBox({4.6, 2.5, 0.75 + 0.15}, size)));
  EXPECT_FALSE(nav.FootprintRests(MakeBox({3.4, 2.5, 0.15}, size)));
  EXPECT_FALSE(nav.FootprintRests(MakeBox({1.0, 1.0, 0.25}, size)));
  EXPECT_FALSE(nav.FootprintRests(MakeBox({4.0, 2.5, 0.70 + 0.15}, size)));
  EXPECT_FALSE(nav.FootprintRests(MakeBox({-3.0, 1.0, 0.15}, size)));
  // A box smaller than a cell is judged by the cell under its centre.
  EXPECT_TRUE(nav.FootprintRests(MakeBox({1.0, 1.0, 0.01}, {0.02, 0.02, 0.02})));
  EXPECT_FALSE(nav.FootprintRests(MakeBox({-0.05, 1.0, 0.01}, {0.02, 0.02, 0.02})));
  // The same 1 x 0.3 m plank fits the table lengthwise but not across.
  EXPECT_TRUE(nav.FootprintRests(MakeBox({4.0, 2.5, 0.8}, {1.0, 0.3, 0.1})));
  EXPECT_FALSE(nav.FootprintRests(MakeBox({4.0, 2.5, 0.8}, {1.0, 0.3, 0.1}, M_PI / 2)));
}

TEST(NavigationMap, FollowsItsSceneWhenTheSceneIsMoved) {
  const Environment environment = RoomWithTable();
  const Yaw3d moved(0.7, Eigen::Vector3d(12.0, -5.0, 0.0));
  Scene scene = environment.scene;
  for (SceneInstance& instance : scene.instances) instance.world_from_mesh = moved * instance.world_from_mesh;
  const NavigationMap nav(scene, environment, NavigationOptions());
  const auto at = [&](double x, double y, bool (NavigationMap::*what)(int, int) const) {
    const Eigen::Vector3d p = moved * Eigen::Vector3d(x, y, 0.0);
    int ix = 0, iy = 0;
    return nav.CellOf(p.head<2>(), &ix, &iy) && (nav.*what)(ix, iy);
  };
  EXPECT_TRUE(at(1.0, 1.0, &NavigationMap::IsFloor));
  EXPECT_TRUE(at(4.0, 2.5, &NavigationMap::IsSupport));
  EXPECT_FALSE(at(4.0, 2.5, &NavigationMap::IsFloor));
  EXPECT_FALSE(at(-0.05, 2.0, &NavigationMap::IsFloor));
}

TEST(NavigationMap, RejectsBadOptionsAndEmptyScenes) {
  const Environment environment = RoomWithTable();
  NavigationOptions options;
  options.cell_size = 0.0;
  EXPECT_THROW(NavigationMap(environment.scene, environment, options), OptionsError);
  options = NavigationOptions();
  options.max_support_height = 0.1;
  EXPECT_THROW(NavigationMap(environment.scene, environment, options), OptionsError);
  Scene ceiling_only;
  AddBoxInstance(&ceiling_only, {0.0, 0.0, 2.5}, {4.0, 4.0, 0.1}, /*is_ceiling=*/true);
  EXPECT_THROW(NavigationMap(ceiling_only, environment, NavigationOptions()), InputError);
}

TEST(NavigationMap, BuildsAHundredSquareMetreMapQuickly) {
  Environment environment = WalledRoom(10.0, 10.0);
  AddBoxInstance(&environment.scene, {5.0, 5.0, 0.4}, {2.0, 1.0, 0.8});
  const auto begin = std::chrono::steady_clock::now();
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  std::printf("[ timing   ] 100 m^2 navigation map, %d x %d cells: %.1f ms\n", nav.nx(), nav.ny(), 1e3 * seconds);
  EXPECT_LT(seconds, 2.0);
  const auto path_begin = std::chrono::steady_clock::now();
  const std::vector<Eigen::Vector2d> path = nav.ShortestPath({0.5, 0.5}, {9.5, 9.5}, 0.35);
  const double path_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - path_begin).count();
  std::printf("[ timing   ] corner-to-corner A*: %.2f ms\n", 1e3 * path_seconds);
  EXPECT_FALSE(path.empty());
}

}  // namespace
}  // namespace smnet::sim
