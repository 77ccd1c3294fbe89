#include "sim/environment.h"

#include <chrono>
#include <deque>
#include <fstream>
#include <iostream>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/box_iou.h"
#include "common/error.h"
#include "common/options.h"

namespace smnet::sim {
namespace {

using ::testing::HasSubstr;

EnvironmentOptions Preset(const std::string& name) {
  return LoadOptionsFile<EnvironmentOptions>("configs/sim.yaml", name);
}

std::string OptionsErrorOf(const std::string& yaml) {
  try {
    EnvironmentOptions options;
    LoadOptions(OptionsNode::Parse(yaml, "sim.yaml").Child("environment"), &options);
  } catch (const OptionsError& e) {
    return e.what();
  }
  return "";
}

struct Triangle {
  Eigen::Vector3d a, b, c;
};

// World-frame triangles of every instance but the ceiling.
std::vector<Triangle> WorldTriangles(const Scene& scene) {
  std::vector<Triangle> out;
  for (const SceneInstance& instance : scene.instances) {
    if (instance.is_ceiling) continue;
    const TriangleMesh& mesh = *instance.mesh;
    for (const Eigen::Vector3i& t : mesh.triangles) {
      out.push_back(Triangle{instance.world_from_mesh * mesh.vertices[t[0]].cast<double>(),
                             instance.world_from_mesh * mesh.vertices[t[1]].cast<double>(),
                             instance.world_from_mesh * mesh.vertices[t[2]].cast<double>()});
    }
  }
  return out;
}

// Boolean grid of 5 cm cells over the rooms' bounds grown by 1 m.
class Grid {
 public:
  explicit Grid(const Environment& env) {
    Eigen::Vector2d lo = env.rooms[0].center.head<2>(), hi = lo;
    for (const Box3& room : env.rooms) {
      lo = lo.cwiseMin(room.center.head<2>() - room.size.head<2>() / 2);
      hi = hi.cwiseMax(room.center.head<2>() + room.size.head<2>() / 2);
    }
    origin_ = lo.array() - 1.0;
    nx_ = static_cast<int>((hi.x() - origin_.x() + 1.0) / kCell);
    ny_ = static_cast<int>((hi.y() - origin_.y() + 1.0) / kCell);
    blocked_.assign(static_cast<size_t>(nx_) * ny_, false);
  }
  static constexpr double kCell = 0.05;
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  bool Cell(const Eigen::Vector2d& p, int* ix, int* iy) const {
    *ix = static_cast<int>(std::floor((p.x() - origin_.x()) / kCell));
    *iy = static_cast<int>(std::floor((p.y() - origin_.y()) / kCell));
    return *ix >= 0 && *iy >= 0 && *ix < nx_ && *iy < ny_;
  }
  Eigen::Vector2d Center(int ix, int iy) const { return origin_ + kCell * Eigen::Vector2d(ix + 0.5, iy + 0.5); }
  void Block(const Eigen::Vector2d& p) {
    int ix, iy;
    if (Cell(p, &ix, &iy)) blocked_[Index(ix, iy)] = true;
  }
  // Blocks every cell the triangles cross at height z (their cut with the plane, sampled every 1 cm).
  void BlockSlice(const std::vector<Triangle>& triangles, double z) {
    for (const Triangle& t : triangles) {
      const Eigen::Vector3d v[3] = {t.a, t.b, t.c};
      std::vector<Eigen::Vector2d> cut;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d &p = v[k], &q = v[(k + 1) % 3];
        if ((p.z() - z) * (q.z() - z) < 0.0) {
          const double s = (z - p.z()) / (q.z() - p.z());
          cut.push_back((p + s * (q - p)).head<2>());
        }
      }
      if (cut.size() != 2) continue;
      const int steps = 1 + static_cast<int>((cut[1] - cut[0]).norm() / 0.01);
      for (int i = 0; i <= steps; ++i) Block(cut[0] + (cut[1] - cut[0]) * (static_cast<double>(i) / steps));
    }
  }
  void BlockBox(const Box3& box, double grow) {
    for (double x = -box.size.x() / 2 - grow; x <= box.size.x() / 2 + grow; x += 0.01) {
      for (double y = -box.size.y() / 2 - grow; y <= box.size.y() / 2 + grow; y += 0.01)
        Block(box.center.head<2>() + Eigen::Vector2d(x, y));
    }
  }
  // Cells reached from `start` through free cells, 4-connected.
  std::vector<bool> Fill(const Eigen::Vector2d& start) const {
    std::vector<bool> reached(blocked_.size(), false);
    int sx, sy;
    if (!Cell(start, &sx, &sy) || blocked_[Index(sx, sy)]) return reached;
    std::deque<std::pair<int, int>> queue = {{sx, sy}};
    reached[Index(sx, sy)] = true;
    while (!queue.empty()) {
      const auto [x, y] = queue.front();
      queue.pop_front();
      const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
      for (int k = 0; k < 4; ++k) {
        const int u = x + dx[k], w = y + dy[k];
        if (u < 0 || w < 0 || u >= nx_ || w >= ny_ || blocked_[Index(u, w)] || reached[Index(u, w)]) continue;
        reached[Index(u, w)] = true;
        queue.emplace_back(u, w);
      }
    }
    return reached;
  }
  size_t Index(int ix, int iy) const { return static_cast<size_t>(iy) * nx_ + ix; }

 private:
  Eigen::Vector2d origin_;
  int nx_ = 0, ny_ = 0;
  std::vector<bool> blocked_;
};

bool SameMesh(const TriangleMesh& a, const TriangleMesh& b) {
  if (a.vertices.size() != b.vertices.size() || a.triangles != b.triangles ||
      a.triangle_materials != b.triangle_materials || a.materials.size() != b.materials.size()) {
    return false;
  }
  for (size_t i = 0; i < a.vertices.size(); ++i) {
    if (a.vertices[i] != b.vertices[i]) return false;
  }
  for (size_t i = 0; i < a.materials.size(); ++i) {
    const Material &p = a.materials[i], &q = b.materials[i];
    if (p.base != q.base || p.accent != q.accent || p.pattern != q.pattern || p.period != q.period) return false;
  }
  return true;
}

bool SameBox(const Box3& a, const Box3& b) { return a.center == b.center && a.size == b.size && a.yaw == b.yaw; }

bool SameEnvironment(const Environment& a, const Environment& b) {
  if (a.scene.instances.size() != b.scene.instances.size() || a.receptacles.size() != b.receptacles.size() ||
      a.rooms.size() != b.rooms.size() || a.floor_area_m2 != b.floor_area_m2) {
    return false;
  }
  for (size_t i = 0; i < a.scene.instances.size(); ++i) {
    const SceneInstance &p = a.scene.instances[i], &q = b.scene.instances[i];
    if (!SameMesh(*p.mesh, *q.mesh) || p.world_from_mesh.yaw != q.world_from_mesh.yaw ||
        p.world_from_mesh.translation != q.world_from_mesh.translation || p.is_ceiling != q.is_ceiling) {
      return false;
    }
  }
  for (size_t i = 0; i < a.receptacles.size(); ++i) {
    if (!SameBox(a.receptacles[i].surface, b.receptacles[i].surface) || a.receptacles[i].kind != b.receptacles[i].kind)
      return false;
  }
  for (const auto& [p, q] : {std::pair{&a.rooms, &b.rooms}, std::pair{&a.doors, &b.doors},
                             std::pair{&a.furniture, &b.furniture}, std::pair{&a.clutter, &b.clutter}}) {
    if (p->size() != q->size()) return false;
    for (size_t i = 0; i < p->size(); ++i) {
      if (!SameBox((*p)[i], (*q)[i])) return false;
    }
  }
  return true;
}

// The zone kept free in front of a doorway: the opening grown by 1.2 m across the wall on both sides.
Box3 DoorZone(const Box3& door) {
  Box3 zone = door;
  if (door.size.x() < door.size.y()) {
    zone.size.x() += 2.4;
  } else {
    zone.size.y() += 2.4;
  }
  return zone;
}

bool InsideRooms(const Box3& box, const Environment& env) {
  for (const Box3& room : env.rooms) {
    bool inside = true;
    for (const Eigen::Vector2d& corner : box.BevCorners()) {
      inside = inside && std::abs(corner.x() - room.center.x()) <= room.size.x() / 2 + 1e-6 &&
               std::abs(corner.y() - room.center.y()) <= room.size.y() / 2 + 1e-6;
    }
    if (inside) return true;
  }
  return false;
}

TEST(EnvironmentOptions, PresetsLoad) {
  const EnvironmentOptions small = Preset("environment_small");
  EXPECT_EQ(small.min_area_m2, 100.0);
  EXPECT_EQ(small.max_area_m2, 140.0);
  EXPECT_EQ(small.min_rooms, 3);
  EXPECT_EQ(small.max_rooms, 5);
  const EnvironmentOptions medium = Preset("environment_medium");
  EXPECT_EQ(medium.min_area_m2, 200.0);
  EXPECT_EQ(medium.max_rooms, 8);
  const EnvironmentOptions paper = Preset("environment_paper");
  EXPECT_EQ(paper.min_area_m2, 400.0);
  EXPECT_EQ(paper.max_area_m2, 600.0);
  EXPECT_EQ(paper.min_rooms, 8);
  EXPECT_EQ(paper.max_rooms, 12);
  EXPECT_TRUE(paper.ceiling);
}

TEST(EnvironmentOptions, ErrorsNameTheFields) {
  std::string error = OptionsErrorOf("environment: {min_area_m2: 100, max_area_m2: 80}");
  EXPECT_THAT(error, HasSubstr("max_area_m2"));
  EXPECT_THAT(error, HasSubstr("min_area_m2"));
  error = OptionsErrorOf("environment: {min_rooms: 4, max_rooms: 3}");
  EXPECT_THAT(error, HasSubstr("max_rooms"));
  EXPECT_THAT(error, HasSubstr("min_rooms"));
  EXPECT_THAT(OptionsErrorOf("environment: {wall_height: 1.8}"), HasSubstr("wall_height"));
  EXPECT_THAT(OptionsErrorOf("environment: {door_width: 2.4}"), HasSubstr("door_width"));
  EXPECT_THAT(OptionsErrorOf("environment: {clutter_per_room: -1}"), HasSubstr("clutter_per_room"));
  error = OptionsErrorOf("environment: {min_area_m2: 30, max_area_m2: 40, min_rooms: 6, max_rooms: 6}");
  EXPECT_THAT(error, HasSubstr("min_rooms"));
  EXPECT_THAT(error, HasSubstr("holds at most"));
  EXPECT_THAT(OptionsErrorOf("environment: {rooms: 3}"), HasSubstr("unknown key"));
  EXPECT_EQ(OptionsErrorOf("environment: {min_area_m2: 30, max_area_m2: 40, min_rooms: 2, max_rooms: 9}"), "");
}

TEST(Environment, SameSeedSameEnvironmentWhateverTheOrder) {
  const EnvironmentOptions options = Preset("environment_small");
  const Environment a = GenerateEnvironment(options, 7);
  const Environment other = GenerateEnvironment(options, 8);
  const Environment b = GenerateEnvironment(options, 7);
  EXPECT_TRUE(SameEnvironment(a, b));
  EXPECT_FALSE(SameEnvironment(a, other));
  EXPECT_EQ(a.seed, 7u);
}

TEST(Environment, AreaRoomsAndStructureMatchTheOptions) {
  for (const std::string preset : {"environment_small", "environment_medium"}) {
    const EnvironmentOptions options = Preset(preset);
    for (uint32_t seed = 0; seed < (preset == "environment_small" ? 20u : 5u); ++seed) {
      SCOPED_TRACE(preset + " seed " + std::to_string(seed));
      const Environment env = GenerateEnvironment(options, seed);
      EXPECT_GE(env.floor_area_m2, options.min_area_m2);
      EXPECT_LE(env.floor_area_m2, options.max_area_m2);
      EXPECT_GE(static_cast<int>(env.rooms.size()), options.min_rooms);
      EXPECT_LE(static_cast<int>(env.rooms.size()), options.max_rooms);
      EXPECT_EQ(env.floor_z, 0.0);
      EXPECT_EQ(env.ceiling_z, options.wall_height);
      double area = 0.0;
      for (size_t i = 0; i < env.rooms.size(); ++i) {
        const Box3& room = env.rooms[i];
        area += room.size.x() * room.size.y();
        EXPECT_GE(std::min(room.size.x(), room.size.y()), 2.5);
        EXPECT_NEAR(room.ZMin(), 0.0, 1e-12);
        EXPECT_NEAR(room.ZMax(), options.wall_height, 1e-12);
        for (size_t j = 0; j < i; ++j) EXPECT_LT(BevIntersectionArea(room, env.rooms[j]), 1e-9);
      }
      EXPECT_NEAR(area, env.floor_area_m2, 1e-6);
      // Footprint aspect within [1, 2], up to the walls.
      double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
      for (const Box3& room : env.rooms) {
        x0 = std::min(x0, room.center.x() - room.size.x() / 2), x1 = std::max(x1, room.center.x() + room.size.x() / 2);
        y0 = std::min(y0, room.center.y() - room.size.y() / 2), y1 = std::max(y1, room.center.y() + room.size.y() / 2);
      }
      const double aspect = std::max(x1 - x0, y1 - y0) / std::min(x1 - x0, y1 - y0);
      EXPECT_GE(aspect, 0.98);
      EXPECT_LE(aspect, 2.02);
      EXPECT_GE(env.doors.size() + 1, env.rooms.size());
      int ceilings = 0;
      for (const SceneInstance& instance : env.scene.instances) {
        EXPECT_EQ(instance.object_uid, -1);
        EXPECT_NO_THROW(instance.mesh->Check());
        ceilings += instance.is_ceiling;
      }
      EXPECT_EQ(ceilings, 1);
    }
  }
  EnvironmentOptions open = Preset("environment_small");
  open.ceiling = false;
  for (const SceneInstance& instance : GenerateEnvironment(open, 3).scene.instances) EXPECT_FALSE(instance.is_ceiling);
}

TEST(Environment, RoomsAreJoinedByDoorsAndClosedElsewhere) {
  std::vector<std::pair<EnvironmentOptions, uint32_t>> cases;
  for (uint32_t seed = 0; seed < 6; ++seed) cases.emplace_back(Preset("environment_small"), seed);
  cases.emplace_back(Preset("environment_medium"), 1);
  for (const auto& [options, seed] : cases) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Environment env = GenerateEnvironment(options, seed);
    Grid grid(env);
    // Between the tallest clutter (1.5 m) and the lintels (2.1 m) only walls and tall furniture cut the plane.
    grid.BlockSlice(WorldTriangles(env.scene), 1.75);
    const std::vector<bool> reached = grid.Fill(env.rooms[0].center.head<2>());
    for (size_t r = 0; r < env.rooms.size(); ++r) {
      int ix, iy;
      ASSERT_TRUE(grid.Cell(env.rooms[r].center.head<2>(), &ix, &iy));
      EXPECT_TRUE(reached[grid.Index(ix, iy)]) << "room " << r << " is not reachable from room 0";
    }
    // The outer walls are closed: nothing outside them is reached.
    for (int ix = 0; ix < grid.nx(); ++ix) {
      EXPECT_FALSE(reached[grid.Index(ix, 0)]);
      EXPECT_FALSE(reached[grid.Index(ix, grid.ny() - 1)]);
    }
    // With the doorways shut each room is closed: its fill stays inside it.
    Grid shut = grid;
    for (const Box3& door : env.doors) shut.BlockBox(door, 0.05);
    for (size_t r = 0; r < env.rooms.size(); ++r) {
      const Box3& room = env.rooms[r];
      const std::vector<bool> inside = shut.Fill(room.center.head<2>());
      int cells = 0, outside = 0;
      for (int iy = 0; iy < shut.ny(); ++iy) {
        for (int ix = 0; ix < shut.nx(); ++ix) {
          if (!inside[shut.Index(ix, iy)]) continue;
          ++cells;
          const Eigen::Vector2d c = shut.Center(ix, iy) - room.center.head<2>();
          outside += std::abs(c.x()) > room.size.x() / 2 + 0.1 || std::abs(c.y()) > room.size.y() / 2 + 0.1;
        }
      }
      EXPECT_GT(cells, 100) << "room " << r;
      EXPECT_EQ(outside, 0) << "room " << r << " leaks through a wall";
    }
  }
}

TEST(Environment, FurnitureAndClutterKeepClearOfWallsDoorsAndEachOther) {
  const EnvironmentOptions options = Preset("environment_small");
  size_t furniture = 0, clutter = 0, clutter_on_top = 0;
  for (uint32_t seed = 0; seed < 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Environment env = GenerateEnvironment(options, seed);
    furniture += env.furniture.size();
    clutter += env.clutter.size();
    for (size_t i = 0; i < env.furniture.size(); ++i) {
      const Box3& f = env.furniture[i];
      EXPECT_TRUE(InsideRooms(f, env)) << "furniture " << i << " crosses a wall";
      EXPECT_NEAR(f.ZMin(), 0.0, 1e-9);
      EXPECT_LE(f.ZMax(), options.wall_height);
      for (const Box3& door : env.doors) EXPECT_LT(BevIntersectionArea(f, DoorZone(door)), 1e-9) << "furniture " << i;
      for (size_t j = 0; j < i; ++j) EXPECT_LT(BevIntersectionArea(f, env.furniture[j]), 1e-9) << i << " " << j;
      // A scene instance's bounds are this box.
      bool found = false;
      for (const SceneInstance& instance : env.scene.instances) {
        const Eigen::Vector3d lo = instance.mesh->MinBound().cast<double>(),
                              hi = instance.mesh->MaxBound().cast<double>();
        found = found ||
                (instance.world_from_mesh.translation.isApprox(Eigen::Vector3d(f.center.x(), f.center.y(), 0), 1e-9) &&
                 std::abs(instance.world_from_mesh.yaw - f.yaw) < 1e-12 && (hi - lo).isApprox(f.size, 1e-5));
      }
      EXPECT_TRUE(found) << "furniture " << i << " has no matching instance";
    }
    for (size_t i = 0; i < env.clutter.size(); ++i) {
      const Box3& c = env.clutter[i];
      EXPECT_TRUE(InsideRooms(c, env)) << "clutter " << i;
      EXPECT_GE(std::min(c.size.x(), c.size.y()), 0.1 - 1e-9);
      EXPECT_LE(std::max({c.size.x(), c.size.y(), c.size.z()}), 0.4 + 1e-9);
      for (const Box3& door : env.doors) EXPECT_LT(BevIntersectionArea(c, DoorZone(door)), 1e-9) << "clutter " << i;
      for (size_t j = 0; j < i; ++j) EXPECT_LT(BevIntersectionArea(c, env.clutter[j]), 1e-9) << i << " " << j;
      const bool on_floor = std::abs(c.ZMin()) < 1e-9;
      bool on_receptacle = false;
      for (const Receptacle& r : env.receptacles) {
        on_receptacle = on_receptacle || (std::abs(c.ZMin() - r.surface.ZMax()) < 1e-9 &&
                                          BevIntersectionArea(c, r.surface) > 0.999 * c.size.x() * c.size.y());
      }
      EXPECT_TRUE(on_floor || on_receptacle) << "clutter " << i << " floats at " << c.ZMin();
      clutter_on_top += on_receptacle;
      // Clutter over furniture stands on it rather than inside it.
      for (const Box3& f : env.furniture) {
        if (BevIntersectionArea(c, f) > 1e-9) {
          EXPECT_GE(c.ZMin(), f.ZMax() - 1e-9) << "clutter " << i;
        }
      }
    }
  }
  EXPECT_GT(furniture, 40u);
  EXPECT_GT(clutter, 100u);
  EXPECT_GT(clutter_on_top, 10u);
}

TEST(Environment, ReceptaclesAreFurnitureTopsAtUsableHeights) {
  const EnvironmentOptions options = Preset("environment_small");
  const std::set<std::string> kinds = {"table", "counter", "shelf", "cabinet", "desk"};
  size_t count = 0;
  std::set<std::string> seen;
  for (uint32_t seed = 0; seed < 10; ++seed) {
    const Environment env = GenerateEnvironment(options, seed);
    const std::vector<Triangle> triangles = WorldTriangles(env.scene);
    for (const Receptacle& r : env.receptacles) {
      ++count;
      seen.insert(r.kind);
      EXPECT_EQ(kinds.count(r.kind), 1u) << r.kind;
      EXPECT_GE(r.surface.ZMax(), 0.4);
      EXPECT_LE(r.surface.ZMax(), 1.1);
      bool on_furniture = false;
      for (const Box3& f : env.furniture) {
        on_furniture =
            on_furniture || (std::abs(f.ZMax() - r.surface.ZMax()) < 1e-9 &&
                             BevIntersectionArea(f, r.surface) > 0.999 * r.surface.size.x() * r.surface.size.y());
      }
      EXPECT_TRUE(on_furniture) << r.kind << " at " << r.surface.center.transpose();
      // The geometry has an upward face at the surface height over its centre.
      const Eigen::Vector2d p = r.surface.center.head<2>();
      bool covered = false;
      for (const Triangle& t : triangles) {
        const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a);
        if (n.z() <= 0.99 * n.norm() || std::abs(t.a.z() - r.surface.ZMax()) > 1e-4) continue;
        auto side = [&](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
          return (v.x() - u.x()) * (p.y() - u.y()) - (v.y() - u.y()) * (p.x() - u.x());
        };
        covered = covered || (side(t.a, t.b) >= 0 && side(t.b, t.c) >= 0 && side(t.c, t.a) >= 0);
      }
      EXPECT_TRUE(covered) << r.kind << " at " << r.surface.center.transpose();
    }
  }
  EXPECT_GT(count, 20u);
  EXPECT_GE(seen.size(), 4u);
}

TEST(Environment, PresetsBuildQuickly) {
  for (const std::string preset : {"environment_small", "environment_medium", "environment_paper"}) {
    const EnvironmentOptions options = Preset(preset);
    double total_s = 0.0;
    constexpr int kSeeds = 3;
    for (uint32_t seed = 0; seed < kSeeds; ++seed) {
      const auto start = std::chrono::steady_clock::now();
      const Environment env = GenerateEnvironment(options, seed);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      total_s += s;
      EXPECT_LT(s, 2.0) << preset;
      EXPECT_GE(env.floor_area_m2, options.min_area_m2);
      EXPECT_LE(env.floor_area_m2, options.max_area_m2);
      EXPECT_GE(static_cast<int>(env.rooms.size()), options.min_rooms);
      EXPECT_LE(static_cast<int>(env.rooms.size()), options.max_rooms);
      size_t triangles = 0;
      for (const SceneInstance& instance : env.scene.instances) triangles += instance.mesh->num_triangles();
      std::cout << preset << " seed " << seed << ": " << env.floor_area_m2 << " m^2, " << env.rooms.size() << " rooms, "
                << env.doors.size() << " doors, " << env.furniture.size() << " furniture, " << env.receptacles.size()
                << " receptacles, " << env.clutter.size() << " clutter, " << triangles << " triangles, " << s * 1e3
                << " ms\n";
    }
    RecordProperty(preset + "_ms", std::to_string(total_s / kSeeds * 1e3));
  }
}

TEST(LoadEnvironment, BoxModelFromAssimp) {
  const std::string path = "/usr/share/assimp/models/OBJ/box.obj";
  if (!std::ifstream(path)) GTEST_SKIP() << path << " is not installed";
  const Environment env = LoadEnvironment(path, "y", 3.0);
  EXPECT_NEAR(env.floor_z, -1.5, 1e-5);
  EXPECT_NEAR(env.ceiling_z, 1.5, 1e-5);
  EXPECT_NEAR(env.floor_area_m2, 9.0, 1e-4);
  EXPECT_TRUE(env.receptacles.empty());
  ASSERT_EQ(env.rooms.size(), 1u);
  EXPECT_NEAR(env.rooms[0].size.x(), 3.0, 1e-5);
  ASSERT_EQ(env.scene.instances.size(), 1u);
  EXPECT_EQ(env.scene.instances[0].object_uid, -1);
}

// A y-up room: floor 6 x 4 m at y = 0, ceiling at 2.5 m, a 1 x 1 m table top at 0.75 m and a
// 0.2 x 0.2 m pit bottom at -0.3 m (lower than the floor but too small to be it).
std::string WriteRoomObj() {
  const std::string path = ::testing::TempDir() + "smnet_environment_room.obj";
  std::ofstream out(path);
  int next = 1;
  auto quad = [&](double x0, double x1, double y, double z0, double z1) {
    out << "v " << x0 << " " << y << " " << z0 << "\nv " << x1 << " " << y << " " << z0 << "\nv " << x1 << " " << y
        << " " << z1 << "\nv " << x0 << " " << y << " " << z1 << "\n";
    out << "f " << next << " " << next + 3 << " " << next + 2 << " " << next + 1 << "\n";
    next += 4;
  };
  quad(0, 6, 0.0, 0, 4);
  quad(0, 6, 2.5, 0, 4);
  quad(2, 3, 0.75, 1, 2);
  quad(5, 5.2, -0.3, 3, 3.2);
  return path;
}

TEST(LoadEnvironment, FloorIsTheLowestLargeHorizontalSurface) {
  const std::string path = WriteRoomObj();
  const Environment env = LoadEnvironment(path, "y", 2.0);
  EXPECT_NEAR(env.floor_z, 0.0, 1e-5);
  EXPECT_NEAR(env.ceiling_z, 5.0, 1e-5);
  EXPECT_NEAR(env.floor_area_m2, 96.0, 1e-3);
  ASSERT_EQ(env.rooms.size(), 1u);
  EXPECT_NEAR(env.rooms[0].ZMin(), 0.0, 1e-5);
  EXPECT_NEAR(env.rooms[0].ZMax(), 5.0, 1e-5);
  EXPECT_THROW(LoadEnvironment(path, "x", 1.0), InputError);
  EXPECT_THROW(LoadEnvironment(path, "y", 0.0), InputError);
  EXPECT_THROW(LoadEnvironment(::testing::TempDir() + "no_such_room.obj", "y", 1.0), InputError);
}

}  // namespace
}  // namespace smnet::sim
