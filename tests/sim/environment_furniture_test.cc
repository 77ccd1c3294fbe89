// Environments furnished with Sweet Home 3D catalogue models, and the homes look (door frames, skirting).
#include <chrono>
#include <filesystem>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "common/box_iou.h"
#include "common/options.h"
#include "sim/environment.h"
#include "sim/furniture_catalog.h"
#include "sim/layout.h"
#include "sim/navigation.h"
#include "tests/testing/furniture_catalogs.h"

namespace smnet::sim {
namespace {

EnvironmentOptions Preset(const std::string& name) {
  return LoadOptionsFile<EnvironmentOptions>("configs/sim.yaml", name);
}

// One library for every test: catalogue models load once.
const AssetLibrary& Library() {
  static const AssetLibrary* library = [] {
    CategoryCatalogOptions options = DefaultCatalogOptions();
    options.furniture_catalogs = smnet::testing::InstalledFurnitureCatalogs();
    return new AssetLibrary(options);
  }();
  return *library;
}

// The split of every catalogue model by ModelKey(), as the library splits them.
std::map<std::string, Split> ModelSplits() {
  std::vector<FurnitureEntry> entries;
  for (const std::string& path : smnet::testing::InstalledFurnitureCatalogs()) {
    const FurnitureCatalog catalog(path);
    entries.insert(entries.end(), catalog.entries().begin(), catalog.entries().end());
  }
  const CategoryCatalogOptions& options = Library().options();
  return SplitFurnitureModels(entries, LoadOptionsFile<FurnitureTableOptions>(options.furniture_table, "furniture"),
                              options.furniture_val_fraction, options.furniture_test_fraction);
}

// Heights (z of the vertices, world frame) of the non-ceiling instances that are not furniture or clutter.
std::vector<double> StructureHeights(const Environment& env) {
  std::vector<double> z;
  for (const SceneInstance& instance : env.scene.instances) {
    if (instance.is_ceiling) continue;
    // Structure and trim are placed at the identity; furniture and clutter stand where their boxes are.
    if (instance.world_from_mesh.translation.norm() > 0.0 || instance.world_from_mesh.yaw != 0.0) continue;
    for (const Eigen::Vector3f& v : instance.mesh->vertices) z.push_back(v.z());
  }
  return z;
}

int CountNear(const std::vector<double>& values, double target) {
  int count = 0;
  for (double v : values) count += std::abs(v - target) < 1e-4;
  return count;
}

TEST(EnvironmentHome, DoorFramesAndSkirtingOnlyWhenEnabledAndTheLayoutStays) {
  EnvironmentOptions on = Preset("environment_small");
  on.door_frames = on.skirting = on.home_materials = true;
  EnvironmentOptions off = on;
  off.door_frames = off.skirting = off.home_materials = false;
  for (uint32_t seed : {2u, 9u}) {
    SCOPED_TRACE(seed);
    const Environment with = GenerateEnvironment(on, seed), without = GenerateEnvironment(off, seed);
    // The trim has its own stream: rooms, furniture and clutter are those of the plain environment.
    ASSERT_EQ(with.furniture.size(), without.furniture.size());
    for (size_t i = 0; i < with.furniture.size(); ++i) EXPECT_EQ(with.furniture[i].center, without.furniture[i].center);
    EXPECT_EQ(with.clutter.size(), without.clutter.size());
    EXPECT_EQ(with.scene.instances.size(), without.scene.instances.size() + 1);
    // Skirting tops at 9 cm and casing tops at 2.1 + 0.07 m, only with the trim.
    const std::vector<double> z_with = StructureHeights(with), z_without = StructureHeights(without);
    EXPECT_GE(CountNear(z_with, 0.09), 16 * static_cast<int>(with.rooms.size()));
    EXPECT_GE(CountNear(z_with, 2.17), 24 * static_cast<int>(with.doors.size()));
    EXPECT_EQ(CountNear(z_without, 0.09), 0);
    EXPECT_EQ(CountNear(z_without, 2.17), 0);
    // Every doorway has its casings beside it on both faces of the wall, every room skirting at its walls.
    const SceneInstance& trim = with.scene.instances[with.rooms.size()];
    for (const Box3& door : with.doors) {
      int near = 0;
      for (const Eigen::Vector3f& v : trim.mesh->vertices) {
        const Eigen::Vector3d p = door.ToBoxFrame(v.cast<double>());
        near += std::abs(v.z() - 2.17) < 1e-4 && std::abs(p.x()) < door.size.x() / 2 + 0.08 + 1e-6 &&
                std::abs(p.y()) < door.size.y() / 2 + 0.08 + 1e-6;
      }
      EXPECT_GE(near, 24) << "door at " << door.center.transpose();
    }
    for (const Box3& room : with.rooms) {
      int near = 0;
      for (const Eigen::Vector3f& v : trim.mesh->vertices) {
        const Eigen::Vector3d p = room.ToBoxFrame(v.cast<double>());
        const double gap = std::min(room.size.x() / 2 - std::abs(p.x()), room.size.y() / 2 - std::abs(p.y()));
        near += std::abs(v.z() - 0.09) < 1e-4 && gap > -1e-6 && gap < 0.013;
      }
      EXPECT_GE(near, 16) << "room at " << room.center.transpose();
    }
  }
}

TEST(EnvironmentFurniture, WithoutCataloguesEverythingIsProcedural) {
  const AssetLibrary procedural(DefaultCatalogOptions());
  const EnvironmentOptions options = Preset("environment_small");
  const Environment env = GenerateEnvironment(options, 4, procedural, Split::kTrain);
  const Environment plain = GenerateEnvironment(options, 4);
  ASSERT_EQ(env.furniture.size(), plain.furniture.size());
  for (const std::string& source : env.furniture_sources) EXPECT_EQ(source, "procedural");
  EXPECT_EQ(env.furniture_sources.size(), env.furniture.size());
  EXPECT_EQ(env.clutter_sources.size(), env.clutter.size());
}

TEST(EnvironmentFurniture, RoomsGetCatalogueModelsOfTheirKindFromTheEpisodesSplitOnly) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const std::map<std::string, Split> splits = ModelSplits();
  const EnvironmentOptions options = Preset("environment_medium");
  const std::map<std::string, std::set<std::string>> allowed = {
      {"living", {"tv", "shelf", "table", "lamp", "cabinet", "piano", "fireplace", "radiator", "stool"}},
      {"kitchen", {"cabinet", "appliance", "sink", "table", "stool"}},
      {"bedroom", {"wardrobe", "cabinet", "lamp", "desk", "shelf", "radiator"}},
      {"bathroom", {"sink", "bath", "cabinet", "radiator"}},
      {"study", {"desk", "shelf", "cabinet", "lamp", "sports", "stool"}}};
  for (Split split : {Split::kTrain, Split::kVal, Split::kTest}) {
    SCOPED_TRACE(SplitName(split));
    const Environment env = GenerateEnvironment(options, 5, Library(), split);
    ASSERT_EQ(env.furniture_sources.size(), env.furniture.size());
    ASSERT_EQ(env.room_kinds.size(), env.rooms.size());
    int real = 0;
    for (size_t i = 0; i < env.furniture.size(); ++i) {
      if (env.furniture_sources[i] == "procedural") continue;
      ++real;
      ASSERT_EQ(splits.count(env.furniture_sources[i]), 1u) << env.furniture_sources[i];
      EXPECT_EQ(splits.at(env.furniture_sources[i]), split) << env.furniture_sources[i];
      // The room the piece stands in holds its role.
      const Eigen::Vector3d c = env.furniture[i].center;
      for (size_t r = 0; r < env.rooms.size(); ++r) {
        if (env.rooms[r].Contains(c)) {
          EXPECT_EQ(allowed.at(env.room_kinds[r]).count(env.furniture_kinds[i]), 1u)
              << env.furniture_kinds[i] << " in a " << env.room_kinds[r];
        }
      }
    }
    // With catalog_furniture_fraction 1 only pieces of roles the split lacks stay procedural.
    EXPECT_GT(real, static_cast<int>(env.furniture.size()) * 3 / 4);
    int real_clutter = 0;
    for (const std::string& source : env.clutter_sources) {
      if (source == "procedural") continue;
      ++real_clutter;
      EXPECT_EQ(splits.at(source), split) << source;
    }
    EXPECT_GT(real_clutter, 0);
    // Every catalogue piece is drawn with its model's mesh.
    for (size_t i = 0; i < env.furniture.size(); ++i) {
      if (env.furniture_sources[i] == "procedural") continue;
      std::shared_ptr<const TriangleMesh> model;
      for (int index : Library().FurnitureModelsOf(env.furniture_kinds[i], split)) {
        if (Library().GetFurniture(index)->source == env.furniture_sources[i]) model = Library().GetFurniture(index)->mesh;
      }
      ASSERT_NE(model, nullptr) << env.furniture_sources[i];
      bool drawn = false;
      for (const SceneInstance& instance : env.scene.instances) {
        drawn = drawn || (instance.mesh == model &&
                          instance.world_from_mesh.translation.head<2>().isApprox(env.furniture[i].center.head<2>()));
      }
      EXPECT_TRUE(drawn) << env.furniture_sources[i];
    }
    std::set<std::string> kinds(env.room_kinds.begin(), env.room_kinds.end());
    EXPECT_TRUE(kinds.count("living") && kinds.count("kitchen") && kinds.count("bathroom") && kinds.count("bedroom"));
  }
}

TEST(EnvironmentFurniture, SameSeedSameFurnitureAndQuick) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const EnvironmentOptions options = Preset("environment_medium");
  GenerateEnvironment(options, 8, Library(), Split::kTrain);
  const auto start = std::chrono::steady_clock::now();
  const Environment a = GenerateEnvironment(options, 8, Library(), Split::kTrain);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const Environment b = GenerateEnvironment(options, 8, Library(), Split::kTrain);
  const Environment other = GenerateEnvironment(options, 9, Library(), Split::kTrain);
  EXPECT_LT(seconds, 2.0) << "with the models loaded";
  EXPECT_EQ(a.furniture_sources, b.furniture_sources);
  EXPECT_EQ(a.clutter_sources, b.clutter_sources);
  ASSERT_EQ(a.furniture.size(), b.furniture.size());
  for (size_t i = 0; i < a.furniture.size(); ++i) {
    EXPECT_EQ(a.furniture[i].center, b.furniture[i].center);
    EXPECT_EQ(a.furniture[i].yaw, b.furniture[i].yaw);
  }
  ASSERT_EQ(a.scene.instances.size(), b.scene.instances.size());
  for (size_t i = 0; i < a.scene.instances.size(); ++i) {
    EXPECT_EQ(a.scene.instances[i].mesh->vertices, b.scene.instances[i].mesh->vertices);
  }
  EXPECT_NE(a.furniture_sources, other.furniture_sources);
}

TEST(EnvironmentFurniture, CatalogueTopsAreReceptaclesTheMapFindsAndObjectsArePlacedOn) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  // No clutter, so the tops are bare where the map is read.
  EnvironmentOptions options = Preset("environment_medium");
  options.clutter_per_room = 0;
  int catalogue_receptacles = 0, supported = 0, holds = 0;
  std::set<std::string> kinds;
  for (uint32_t seed : {5u}) {
    SCOPED_TRACE(seed);
    const Environment env = GenerateEnvironment(options, seed, Library(), Split::kTrain);
    const NavigationMap nav(env.scene, env, NavigationOptions());
    for (const Receptacle& r : env.receptacles) {
      EXPECT_GE(r.surface.ZMax(), 0.4);
      EXPECT_LE(r.surface.ZMax(), 1.1);
      // A receptacle lies on the top of its piece.
      bool on_piece = false;
      for (size_t i = 0; i < env.furniture.size(); ++i) {
        const Box3& f = env.furniture[i];
        if (r.surface.ZMax() <= f.ZMax() + 1e-6 && f.Contains(r.surface.center, 1e-6) && env.furniture_kinds[i] == r.kind) {
          on_piece = true;
          if (env.furniture_sources[i] != "procedural") {
            ++catalogue_receptacles;
            kinds.insert(r.kind);
            // The height map sees a support at its centre, at its height.
            int ix = 0, iy = 0;
            ASSERT_TRUE(nav.CellOf(r.surface.center.head<2>(), &ix, &iy));
            supported += nav.IsSupport(ix, iy) && std::abs(nav.TopZ(ix, iy) - r.surface.ZMax()) < 0.02;
            // A small object set on it rests there.
            Box3 object = r.surface;
            object.size = Eigen::Vector3d(0.15, 0.15, 0.2);
            object.center.z() = static_cast<double>(nav.TopZ(ix, iy)) + 0.1;
            const bool rests = nav.FootprintRests(object);
            holds += rests;
          }
        }
      }
      EXPECT_TRUE(on_piece) << r.kind << " at " << r.surface.center.transpose();
    }
    std::mt19937_64 rng(seed);
    const LayoutPair pair = SampleLayouts(env, nav, Library(), Split::kTrain, LayoutOptions(), &rng);
    EXPECT_EQ(pair.initial.objects.size(), 30u);
    EXPECT_EQ(pair.modified.objects.size(), 30u);
  }
  EXPECT_GE(catalogue_receptacles, 5);
  EXPECT_GE(supported, catalogue_receptacles * 8 / 10);
  EXPECT_GE(holds, catalogue_receptacles * 8 / 10);
  EXPECT_GE(kinds.size(), 2u);
}

}  // namespace
}  // namespace smnet::sim
