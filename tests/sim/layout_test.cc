#include "sim/layout.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/box3.h"
#include "common/error.h"
#include "sim/environment.h"
#include "sim/mesh.h"
#include "sim/tour.h"
#include "tests/sim/scene_fixtures.h"

namespace smnet::sim {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

using fixtures::AddBoxInstance;

// fixtures::WalledRoom over [0, sx] x [0, sy] with, when `furnished`, a 2 x 1.6 m counter 0.9 m high
// and a 1.2 x 0.8 m table 0.75 m high.
Environment Room(double sx, double sy, bool furnished) {
  Environment environment = fixtures::WalledRoom(sx, sy, /*ceiling=*/false);
  if (furnished) {
    AddBoxInstance(&environment.scene, {3.0, 3.0, 0.45}, {2.0, 1.6, 0.9});
    AddBoxInstance(&environment.scene, {8.0, 7.0, 0.375}, {1.2, 0.8, 0.75});
  }
  return environment;
}

// Shortest distance between two convex polygons, 0 when they touch or overlap.
double PolygonDistance(const std::array<Eigen::Vector2d, 4>& a, const std::array<Eigen::Vector2d, 4>& b) {
  const auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); };
  const auto inside = [&](const Eigen::Vector2d& p, const std::array<Eigen::Vector2d, 4>& poly) {
    for (int i = 0; i < 4; ++i) {
      if (cross(poly[(i + 1) % 4] - poly[i], p - poly[i]) < 0.0) return false;
    }
    return true;
  };
  const auto segment_distance = [](const Eigen::Vector2d& p, const Eigen::Vector2d& s0, const Eigen::Vector2d& s1) {
    const Eigen::Vector2d d = s1 - s0;
    const double t = std::clamp((p - s0).dot(d) / d.squaredNorm(), 0.0, 1.0);
    return (s0 + t * d - p).norm();
  };
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    if (inside(a[i], b) || inside(b[i], a)) return 0.0;
    for (int j = 0; j < 4; ++j) {
      best = std::min(best, segment_distance(a[i], b[j], b[(j + 1) % 4]));
      best = std::min(best, segment_distance(b[i], a[j], a[(j + 1) % 4]));
      // Crossing edges with no vertex inside (two rectangles in a cross).
      const Eigen::Vector2d p = a[i], r = a[(i + 1) % 4] - a[i], q = b[j], s = b[(j + 1) % 4] - b[j];
      const double denominator = cross(r, s);
      if (denominator != 0.0) {
        const double t = cross(q - p, s) / denominator, u = cross(q - p, r) / denominator;
        if (t >= 0.0 && t <= 1.0 && u >= 0.0 && u <= 1.0) return 0.0;
      }
    }
  }
  return best;
}

class LayoutTest : public ::testing::Test {
 protected:
  LayoutTest()
      : environment_(Room(12.0, 10.0, /*furnished=*/true)),
        nav_(environment_.scene, environment_, NavigationOptions()),
        assets_(DefaultCatalogOptions()) {}

  LayoutPair Sample(uint64_t seed, const LayoutOptions& options = LayoutOptions()) const {
    std::mt19937_64 rng(seed);
    return SampleLayouts(environment_, nav_, assets_, Split::kTrain, options, &rng);
  }

  // Every object of `layout` (frame A) rests, is upright and sized as its asset, and keeps min_gap.
  void ExpectValidLayout(const Layout& layout, const LayoutOptions& options) const {
    for (size_t i = 0; i < layout.objects.size(); ++i) {
      const PlacedObject& object = layout.objects[i];
      SCOPED_TRACE(object.uid);
      const ObjectAsset& asset = *assets_.Get(object.category, object.instance);
      EXPECT_EQ(asset.split, Split::kTrain);
      const Box3& box = object.box;
      EXPECT_EQ(box.size, asset.size);
      const Eigen::Vector3d& base = object.layout_from_object.translation;
      EXPECT_EQ(box.center.head<2>(), base.head<2>());
      EXPECT_NEAR(box.center.z(), base.z() + 0.5 * asset.size.z(), 1e-12);
      EXPECT_EQ(box.yaw, object.layout_from_object.yaw);
      EXPECT_GE(box.yaw, -kPi);
      EXPECT_LT(box.yaw, kPi);
      EXPECT_TRUE(nav_.FootprintRests(box));
      EXPECT_LE(box.ZMax(), environment_.ceiling_z);
      if (object.on_support) {
        EXPECT_TRUE(assets_.options().categories[object.category].on_receptacles);
        EXPECT_TRUE(std::abs(base.z() - 0.9) < 1e-4 || std::abs(base.z() - 0.75) < 1e-4) << base.z();
      } else {
        EXPECT_EQ(base.z(), environment_.floor_z);
      }
      for (size_t j = 0; j < i; ++j) {
        const Box3& other = layout.objects[j].box;
        if (box.ZMin() >= other.ZMax() || other.ZMin() >= box.ZMax()) continue;
        EXPECT_GE(PolygonDistance(box.BevCorners(), other.BevCorners()), options.min_gap - 1e-9)
            << object.uid << " and " << layout.objects[j].uid;
      }
    }
  }

  Environment environment_;
  NavigationMap nav_;
  AssetLibrary assets_;
};

std::map<int64_t, const PlacedObject*> ByUid(const Layout& layout) {
  std::map<int64_t, const PlacedObject*> by_uid;
  for (const PlacedObject& object : layout.objects) EXPECT_TRUE(by_uid.emplace(object.uid, &object).second);
  return by_uid;
}

TEST_F(LayoutTest, DefaultOptionsGiveTenObjectsInEachState) {
  const LayoutPair pair = Sample(1);
  ASSERT_EQ(pair.initial.objects.size(), 30u);
  ASSERT_EQ(pair.modified.objects.size(), 30u);
  ASSERT_EQ(pair.modified_in_a.objects.size(), 30u);
  ASSERT_EQ(pair.states.size(), 40u);
  std::map<ObjectState, int> counts;
  std::set<int64_t> uids;
  for (const auto& [uid, state] : pair.states) {
    EXPECT_TRUE(uids.insert(uid).second) << uid;
    ++counts[state];
  }
  EXPECT_EQ(counts[ObjectState::kUnchanged], 10);
  EXPECT_EQ(counts[ObjectState::kMoved], 10);
  EXPECT_EQ(counts[ObjectState::kRemoved], 10);
  EXPECT_EQ(counts[ObjectState::kAdded], 10);
  EXPECT_EQ(counts.count(ObjectState::kUnobserved), 0u);  // the layouts say what happened to each object

  const auto initial = ByUid(pair.initial), modified = ByUid(pair.modified);
  std::set<std::pair<int, int>> identities;
  for (const auto& [uid, state] : pair.states) {
    const bool in_initial = initial.count(uid) > 0, in_modified = modified.count(uid) > 0;
    EXPECT_EQ(in_initial, state != ObjectState::kAdded) << uid;
    EXPECT_EQ(in_modified, state != ObjectState::kRemoved) << uid;
    const PlacedObject& object = in_initial ? *initial.at(uid) : *modified.at(uid);
    // No asset appears twice in an episode, so re-identification is never ambiguous by construction.
    EXPECT_TRUE(identities.emplace(object.category, object.instance).second) << uid;
    if (in_initial && in_modified) {
      EXPECT_EQ(initial.at(uid)->category, modified.at(uid)->category);
      EXPECT_EQ(initial.at(uid)->instance, modified.at(uid)->instance);
    }
  }
  // Both layouts are listed in uid order.
  for (const Layout* layout : {&pair.initial, &pair.modified, &pair.modified_in_a}) {
    EXPECT_TRUE(std::is_sorted(layout->objects.begin(), layout->objects.end(),
                               [](const PlacedObject& a, const PlacedObject& b) { return a.uid < b.uid; }));
  }
}

TEST_F(LayoutTest, ObjectsRestUprightWithoutCollisions) {
  const LayoutOptions options;
  int on_support = 0;
  for (uint64_t seed : {1, 2, 3}) {
    SCOPED_TRACE(seed);
    const LayoutPair pair = Sample(seed, options);
    ExpectValidLayout(pair.initial, options);
    ExpectValidLayout(pair.modified_in_a, options);
    for (const PlacedObject& object : pair.initial.objects) on_support += object.on_support;
  }
  // The counter takes some of the narrow classes.
  EXPECT_GT(on_support, 0);
}

TEST_F(LayoutTest, ModifiedLayoutMovesRemovesAndKeepsObjectsInFrameA) {
  const LayoutPair pair = Sample(4);
  const auto initial = ByUid(pair.initial), modified_in_a = ByUid(pair.modified_in_a);
  const Layout undone = TransformLayout(pair.modified, pair.b_from_a.Inverse());
  const auto undone_by_uid = ByUid(undone);
  for (const auto& [uid, state] : pair.states) {
    SCOPED_TRACE(uid);
    if (state == ObjectState::kUnchanged) {
      // Bit-identical in frame A, and the same up to round-off after undoing b_from_a.
      EXPECT_EQ(modified_in_a.at(uid)->box.center, initial.at(uid)->box.center);
      EXPECT_EQ(modified_in_a.at(uid)->box.yaw, initial.at(uid)->box.yaw);
      EXPECT_EQ(modified_in_a.at(uid)->layout_from_object.translation, initial.at(uid)->layout_from_object.translation);
      const Box3& box = undone_by_uid.at(uid)->box;
      EXPECT_LT((box.center - initial.at(uid)->box.center).norm(), 1e-9);
      EXPECT_LT(std::abs(WrapAngle(box.yaw - initial.at(uid)->box.yaw)), 1e-9);
      EXPECT_EQ(box.size, initial.at(uid)->box.size);
    } else if (state == ObjectState::kMoved) {
      const Eigen::Vector2d from = initial.at(uid)->box.center.head<2>();
      const Eigen::Vector2d to = modified_in_a.at(uid)->box.center.head<2>();
      EXPECT_GE((to - from).norm(), 1.0);
    }
  }
  // Frame B is frame A moved by a yaw and a horizontal translation of at most max_translation.
  const LayoutOptions options;
  EXPECT_GE(pair.b_from_a.yaw, -kPi);
  EXPECT_LT(pair.b_from_a.yaw, kPi);
  EXPECT_LE(pair.b_from_a.translation.head<2>().cwiseAbs().maxCoeff(), options.max_translation);
  EXPECT_EQ(pair.b_from_a.translation.z(), 0.0);
  ASSERT_EQ(pair.modified.objects.size(), pair.modified_in_a.objects.size());
  for (size_t i = 0; i < pair.modified.objects.size(); ++i) {
    const PlacedObject& b = pair.modified.objects[i];
    const PlacedObject& a = pair.modified_in_a.objects[i];
    EXPECT_EQ(b.uid, a.uid);
    EXPECT_EQ(b.box.center, pair.b_from_a * a.box.center);
    EXPECT_EQ(b.box.yaw, WrapAngle(a.box.yaw + pair.b_from_a.yaw));
  }
}

TEST_F(LayoutTest, IsDeterministicInTheSeed) {
  const LayoutPair a = Sample(9), b = Sample(9), c = Sample(10);
  const auto same = [](const Layout& x, const Layout& y) {
    if (x.objects.size() != y.objects.size()) return false;
    for (size_t i = 0; i < x.objects.size(); ++i) {
      const PlacedObject &p = x.objects[i], &q = y.objects[i];
      if (p.uid != q.uid || p.category != q.category || p.instance != q.instance || p.on_support != q.on_support ||
          p.box.center != q.box.center || p.box.size != q.box.size || p.box.yaw != q.box.yaw ||
          p.layout_from_object.yaw != q.layout_from_object.yaw ||
          p.layout_from_object.translation != q.layout_from_object.translation) {
        return false;
      }
    }
    return true;
  };
  EXPECT_TRUE(same(a.initial, b.initial));
  EXPECT_TRUE(same(a.modified, b.modified));
  EXPECT_TRUE(same(a.modified_in_a, b.modified_in_a));
  EXPECT_EQ(a.states, b.states);
  EXPECT_EQ(a.b_from_a.yaw, b.b_from_a.yaw);
  EXPECT_EQ(a.b_from_a.translation, b.b_from_a.translation);
  EXPECT_FALSE(same(a.initial, c.initial));
}

TEST_F(LayoutTest, SceneWithObjectsPutsTheMeshesWhereTheBoxesAre) {
  const LayoutPair pair = Sample(5);
  const Scene scene_b = SceneWithObjects(environment_, pair.modified_in_a, assets_, pair.b_from_a);
  ASSERT_EQ(scene_b.instances.size(), environment_.scene.instances.size() + pair.modified.objects.size());
  for (size_t i = 0; i < environment_.scene.instances.size(); ++i) {
    EXPECT_EQ(scene_b.instances[i].object_uid, -1);
    EXPECT_EQ(scene_b.instances[i].mesh, environment_.scene.instances[i].mesh);
  }
  const size_t first = environment_.scene.instances.size();
  for (size_t k = 0; k < pair.modified.objects.size(); ++k) {
    const SceneInstance& instance = scene_b.instances[first + k];
    const PlacedObject& object = pair.modified.objects[k];
    EXPECT_EQ(instance.object_uid, object.uid);
    EXPECT_EQ(instance.mesh, assets_.Get(object.category, object.instance)->mesh);
    EXPECT_LT((instance.world_from_mesh.translation - object.layout_from_object.translation).norm(), 1e-9);
  }

  // Mapped in frame B, each object's mesh shows up inside its frame-B box, and nowhere else.
  const NavigationMap nav_b(scene_b, environment_, NavigationOptions());
  std::vector<int> cells_in_box(pair.modified.objects.size(), 0);
  for (int iy = 0; iy < nav_b.ny(); ++iy) {
    for (int ix = 0; ix < nav_b.nx(); ++ix) {
      const Eigen::Vector2d c = nav_b.CellCenter(ix, iy);
      const Eigen::Vector3d in_a = pair.b_from_a.Inverse() * Eigen::Vector3d(c.x(), c.y(), 0.0);
      int ax = 0, ay = 0;
      const bool floor_in_a = nav_.CellOf(in_a.head<2>(), &ax, &ay) && nav_.IsFloor(ax, ay) &&
                              nav_.Clearance(ax, ay) > 0.1;
      bool near_an_object = false;
      for (size_t k = 0; k < pair.modified.objects.size(); ++k) {
        const Box3& box = pair.modified.objects[k].box;
        const float top = nav_b.TopZ(ix, iy);
        if (box.Contains(Eigen::Vector3d(c.x(), c.y(), box.center.z()), -0.03) && top > box.ZMin() + 1e-3 &&
            top <= box.ZMax() + 1e-3) {
          ++cells_in_box[k];
        }
        near_an_object |= box.Contains(Eigen::Vector3d(c.x(), c.y(), box.center.z()), 0.06);
      }
      if (floor_in_a && !near_an_object) {
        ASSERT_TRUE(nav_b.IsFloor(ix, iy)) << c.transpose();
      }
    }
  }
  for (size_t k = 0; k < cells_in_box.size(); ++k) EXPECT_GT(cells_in_box[k], 0) << pair.modified.objects[k].uid;
}

TEST_F(LayoutTest, ObjectsKeepClearOfDoorways) {
  // A wall at x = 6 splits the room, with a 1.1 m doorway at y in [4.45, 5.55] under a lintel.
  Environment environment = Room(12.0, 10.0, /*furnished=*/true);
  AddBoxInstance(&environment.scene, {6.0, 2.225, 1.25}, {0.1, 4.45, 2.5});
  AddBoxInstance(&environment.scene, {6.0, 7.775, 1.25}, {0.1, 4.45, 2.5});
  AddBoxInstance(&environment.scene, {6.0, 5.0, 2.3}, {0.1, 1.1, 0.4});
  Box3 door;
  door.center = Eigen::Vector3d(6.0, 5.0, 1.05);
  door.size = Eigen::Vector3d(0.1, 1.1, 2.1);
  environment.doors.push_back(door);
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  const LayoutOptions options;
  double nearest = std::numeric_limits<double>::infinity();
  for (uint64_t seed : {1, 2, 3}) {
    std::mt19937_64 rng(seed);
    const LayoutPair pair = SampleLayouts(environment, nav, assets_, Split::kTrain, options, &rng);
    for (const Layout* layout : {&pair.initial, &pair.modified_in_a}) {
      for (const PlacedObject& object : layout->objects) {
        nearest = std::min(nearest, PolygonDistance(object.box.BevCorners(), door.BevCorners()));
      }
    }
  }
  EXPECT_GE(nearest, options.door_gap - 1e-9);
  // Not vacuous: some object stands within a metre and a half of the doorway.
  EXPECT_LT(nearest, 1.5);
}

TEST_F(LayoutTest, ThrowsWhenTheRoomIsTooSmall) {
  const Environment closet = Room(2.0, 2.0, /*furnished=*/false);
  const NavigationMap nav(closet.scene, closet, NavigationOptions());
  LayoutOptions options;
  options.max_attempts = 200;
  std::mt19937_64 rng(1);
  try {
    SampleLayouts(closet, nav, assets_, Split::kTrain, options, &rng);
    FAIL() << "30 objects of 1 m and more fit a 2 x 2 m room";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("of 30 initial objects"));
    EXPECT_THAT(e.what(), HasSubstr("200 attempts"));
  }
}

TEST_F(LayoutTest, RunsOutOfInstancesWithAnError) {
  CategoryCatalogOptions catalog = DefaultCatalogOptions();
  catalog.categories.resize(1);
  catalog.train_instances = 3;
  const AssetLibrary few(catalog);
  LayoutOptions options;
  options.initial_objects = 3;
  options.removed_fraction = 1.0 / 3.0;
  std::mt19937_64 rng(2);
  // Three train instances are all in the initial layout, so the added one has none left.
  EXPECT_THROW(SampleLayouts(environment_, nav_, few, Split::kTrain, options, &rng), Error);
  options.removed_fraction = 0.0;
  std::mt19937_64 rng_again(2);
  const LayoutPair pair = SampleLayouts(environment_, nav_, few, Split::kTrain, options, &rng_again);
  EXPECT_EQ(pair.modified.objects.size(), 3u);
}

double SecondsSince(std::chrono::steady_clock::time_point begin) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
}

// The whole planning chain on a generated environment: map, layouts, both scenes, both tours. The
// environment is larger than EnvironmentOptions' default (60-120 m^2): 30 objects of 1-1.5 m leave
// too little floor 1 m from obstacles in those for tours of more than a stop or two.
TEST(PlanningIntegration, GeneratedEnvironmentGetsLayoutsAndToursInBothFrames) {
  const AssetLibrary assets(DefaultCatalogOptions());
  EnvironmentOptions environment_options;
  environment_options.min_area_m2 = 200.0;
  environment_options.max_area_m2 = 350.0;
  environment_options.min_rooms = 5;
  environment_options.max_rooms = 8;
  size_t total_stops = 0;
  for (uint32_t seed : {11u, 12u}) {
    SCOPED_TRACE(seed);
    const Environment environment = GenerateEnvironment(environment_options, seed);
    auto begin = std::chrono::steady_clock::now();
    const NavigationMap empty(environment.scene, environment, NavigationOptions());
    const double map_seconds = SecondsSince(begin);
    std::mt19937_64 rng(seed);
    begin = std::chrono::steady_clock::now();
    const LayoutPair pair = SampleLayouts(environment, empty, assets, Split::kVal, LayoutOptions(), &rng);
    const double layout_seconds = SecondsSince(begin);
    EXPECT_EQ(pair.initial.objects.size(), 30u);
    EXPECT_EQ(pair.modified.objects.size(), 30u);
    for (const Layout* layout : {&pair.initial, &pair.modified_in_a}) {
      for (const PlacedObject& object : layout->objects) {
        EXPECT_TRUE(empty.FootprintRests(object.box)) << object.uid;
        EXPECT_EQ(assets.Get(object.category, object.instance)->split, Split::kVal);
      }
    }

    const Scene scene_a = SceneWithObjects(environment, pair.initial, assets, Yaw3d());
    const Scene scene_b = SceneWithObjects(environment, pair.modified_in_a, assets, pair.b_from_a);
    const NavigationMap nav_a(scene_a, environment, NavigationOptions());
    const NavigationMap nav_b(scene_b, environment, NavigationOptions(), pair.b_from_a);
    const TourOptions tour_options;
    begin = std::chrono::steady_clock::now();
    const Tour tour_a = PlanTour(nav_a, tour_options, &rng);
    const Tour tour_b = PlanTour(nav_b, tour_options, &rng);
    const double tour_seconds = SecondsSince(begin);
    for (const Tour* tour : {&tour_a, &tour_b}) {
      const NavigationMap& nav = tour == &tour_a ? nav_a : nav_b;
      total_stops += tour->stops.size();
      for (const AgentPose& pose : tour->poses) {
        int ix = 0, iy = 0;
        ASSERT_TRUE(nav.CellOf(pose.xy, &ix, &iy));
        ASSERT_TRUE(nav.IsFloor(ix, iy));
        ASSERT_GE(nav.Clearance(ix, iy), tour_options.path_clearance - nav.cell_size());
      }
    }
    // Tour B walks the modified environment in frame B: its poses lie inside the moved footprint.
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e9), hi = -lo;
    for (const Box3& room : environment.rooms) {
      for (const Eigen::Vector2d& corner : pair.b_from_a.Apply(room).BevCorners()) {
        lo = lo.cwiseMin(corner);
        hi = hi.cwiseMax(corner);
      }
    }
    for (const AgentPose& pose : tour_b.poses) {
      ASSERT_TRUE((pose.xy.array() >= lo.array()).all() && (pose.xy.array() <= hi.array()).all());
    }
    std::printf("[ timing   ] seed %u, %.0f m^2, %d x %d cells: map %.1f ms, layouts %.1f ms, two tours %.1f ms "
                "(%zu and %zu poses, %zu and %zu stops)\n",
                seed, environment.floor_area_m2, empty.nx(), empty.ny(), 1e3 * map_seconds, 1e3 * layout_seconds,
                1e3 * tour_seconds, tour_a.poses.size(), tour_b.poses.size(), tour_a.stops.size(),
                tour_b.stops.size());
  }
  // Four tours through 200-350 m^2 visit a few stops each at least.
  EXPECT_GE(total_stops, 16u);
}

TEST(LayoutOptions, CheckNamesTheField) {
  LayoutOptions options;
  options.moved_fraction = 0.7;
  options.removed_fraction = 0.5;
  try {
    options.Check();
    FAIL();
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("removed_fraction"));
  }
  options = LayoutOptions();
  options.min_gap = -1.0;
  EXPECT_THROW(options.Check(), OptionsError);
  EXPECT_STREQ(ObjectStateName(ObjectState::kMoved), "moved");
}

}  // namespace
}  // namespace smnet::sim
