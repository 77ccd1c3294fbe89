#include "sim/assets.h"

#include <algorithm>
#include <fstream>
#include <set>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/options.h"

namespace smnet::sim {
namespace {

using ::testing::HasSubstr;

bool SameMaterial(const Material& a, const Material& b) {
  return a.base == b.base && a.accent == b.accent && a.pattern == b.pattern && a.period == b.period;
}

// Bit-for-bit equality of geometry and materials.
bool SameMesh(const TriangleMesh& a, const TriangleMesh& b) {
  if (a.vertices.size() != b.vertices.size() || a.triangles != b.triangles ||
      a.triangle_materials != b.triangle_materials || a.materials.size() != b.materials.size() ||
      a.vertex_colors != b.vertex_colors) {
    return false;
  }
  for (size_t i = 0; i < a.vertices.size(); ++i) {
    if (a.vertices[i] != b.vertices[i]) return false;
  }
  for (size_t i = 0; i < a.materials.size(); ++i) {
    if (!SameMaterial(a.materials[i], b.materials[i])) return false;
  }
  return true;
}

std::string OptionsErrorOf(const std::string& yaml) {
  try {
    CategoryCatalogOptions options = DefaultCatalogOptions();
    LoadOptions(OptionsNode::Parse(yaml, "catalog.yaml").Child("catalog"), &options);
  } catch (const OptionsError& e) {
    return e.what();
  }
  return "";
}

// Appearance of an instance: area-weighted mean surface colour in [0, 1]^3 and its box proportions.
struct Descriptor {
  Eigen::Vector3d color;
  Eigen::Vector3d proportions;
};

Descriptor Describe(const ObjectAsset& asset) {
  const TriangleMesh& mesh = *asset.mesh;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double total = 0.0;
  for (size_t t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3f a = mesh.vertices[mesh.triangles[t][0]], b = mesh.vertices[mesh.triangles[t][1]];
    const Eigen::Vector3f c = mesh.vertices[mesh.triangles[t][2]];
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const Rgb color = mesh.ColorAt(static_cast<int>(t), 1.0f / 3, 1.0f / 3, (a + b + c) / 3.0f);
    sum += area * color.cast<double>() / 255.0;
    total += area;
  }
  return Descriptor{sum / total, asset.size / asset.size.maxCoeff()};
}

TEST(Split, NamesRoundTripAndUnknownNamesAreRejected) {
  for (Split split : {Split::kTrain, Split::kVal, Split::kTest}) EXPECT_EQ(ParseSplit(SplitName(split)), split);
  EXPECT_STREQ(SplitName(Split::kVal), "val");
  try {
    ParseSplit("training");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("training"));
    EXPECT_THAT(e.what(), HasSubstr("train, val, test"));
  }
}

TEST(Assets, DefaultCatalogHasThePapersFifteenClasses) {
  const CategoryCatalogOptions options = DefaultCatalogOptions();
  EXPECT_NO_THROW(options.Check());
  ASSERT_EQ(options.categories.size(), 15u);
  const std::set<std::string> realistic = {"chair", "bed", "toilet", "couch", "potted_plant"};
  const std::set<std::string> on_receptacles = {"figurine", "plant", "lotion", "doll_toy", "supplement"};
  for (const CategoryInfo& c : options.categories) {
    EXPECT_EQ(c.inserted, realistic.count(c.name) == 0) << c.name;
    EXPECT_EQ(c.on_receptacles, on_receptacles.count(c.name) == 1) << c.name;
  }
  AssetLibrary library(options);
  EXPECT_EQ(library.CategoryIndex("shoe"), 14);
  EXPECT_EQ(library.CategoryName(3), "couch");
  try {
    library.CategoryIndex("sofa");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("sofa"));
    EXPECT_THAT(e.what(), HasSubstr("couch"));
  }
}

TEST(Assets, SameSeedGivesSameMeshesWhateverTheOrder) {
  const CategoryCatalogOptions options = DefaultCatalogOptions();
  const std::vector<int> instances = {0, 57, 131};
  std::vector<ObjectAsset> forward;
  for (int c = 0; c < 15; ++c) {
    for (int i : instances) forward.push_back(MakeObjectAsset(options, c, i));
  }
  // Through a library, in reverse order and after other instances were generated.
  AssetLibrary library(options);
  library.Get(4, 3);
  library.Get(9, 100);
  for (int c = 14; c >= 0; --c) {
    for (int k = static_cast<int>(instances.size()) - 1; k >= 0; --k) {
      const ObjectAsset& a = forward[c * instances.size() + k];
      const auto b = library.Get(c, instances[k]);
      EXPECT_TRUE(SameMesh(*a.mesh, *b->mesh)) << c << " " << instances[k];
      EXPECT_EQ(a.size, b->size);
      EXPECT_EQ(b->category, c);
      EXPECT_EQ(b->instance, instances[k]);
    }
  }
  EXPECT_EQ(library.Get(2, 57), library.Get(2, 57));
  // Another seed gives other instances.
  CategoryCatalogOptions other = options;
  other.seed = options.seed + 1;
  int differing = 0;
  for (int c = 0; c < 15; ++c)
    differing += !SameMesh(*MakeObjectAsset(other, c, 0).mesh, *forward[c * instances.size()].mesh);
  EXPECT_EQ(differing, 15);
}

TEST(Assets, MeshesAreValidAndStandCentredOnZZero) {
  const CategoryCatalogOptions options = DefaultCatalogOptions();
  for (int c = 0; c < 15; ++c) {
    for (int i = 0; i < 20; ++i) {
      const ObjectAsset asset = MakeObjectAsset(options, c, i * 8);
      SCOPED_TRACE(options.categories[c].name + " " + std::to_string(i * 8));
      ASSERT_TRUE(asset.mesh);
      EXPECT_NO_THROW(asset.mesh->Check());
      EXPECT_GE(asset.mesh->num_triangles(), 36u);
      const Eigen::Vector3f lo = asset.mesh->MinBound(), hi = asset.mesh->MaxBound();
      EXPECT_EQ(lo.z(), 0.0f);
      EXPECT_NEAR(lo.x() + hi.x(), 0.0f, 1e-5f);
      EXPECT_NEAR(lo.y() + hi.y(), 0.0f, 1e-5f);
      EXPECT_TRUE(asset.size.isApprox((hi - lo).cast<double>()));
      EXPECT_EQ(asset.category, c);
      EXPECT_EQ(asset.instance, i * 8);
    }
  }
}

TEST(Assets, InsertedObjectsLargestSideIsUniformInOneToOneAndAHalfMetres) {
  const CategoryCatalogOptions options = DefaultCatalogOptions();
  for (int c = 0; c < 15; ++c) {
    if (!options.categories[c].inserted) continue;
    double lo = 10.0, hi = 0.0;
    for (int i = 0; i < 30; ++i) {
      const double side = MakeObjectAsset(options, c, i).size.maxCoeff();
      EXPECT_GE(side, 1.0 - 1e-4) << options.categories[c].name;
      EXPECT_LE(side, 1.5 + 1e-4) << options.categories[c].name;
      lo = std::min(lo, side);
      hi = std::max(hi, side);
    }
    // Uniform draws spread over the range rather than sitting at one size.
    EXPECT_GT(hi - lo, 0.25) << options.categories[c].name;
  }
}

TEST(Assets, RealisticClassesHaveRealisticSizes) {
  struct Range {
    const char* name;
    double long_lo, long_hi, short_lo, short_hi, height_lo, height_hi;
  };
  // Longer and shorter horizontal side and height, metres.
  const Range ranges[] = {
      {"chair", 0.4, 0.75, 0.38, 0.72, 0.75, 1.1},      {"bed", 1.9, 2.35, 1.4, 2.1, 0.55, 1.35},
      {"toilet", 0.55, 0.8, 0.34, 0.5, 0.6, 1.05},      {"couch", 1.6, 2.4, 0.8, 1.0, 0.75, 0.9},
      {"potted_plant", 0.35, 0.7, 0.2, 0.7, 0.55, 1.4},
  };
  const CategoryCatalogOptions options = DefaultCatalogOptions();
  AssetLibrary library(options);
  for (const Range& r : ranges) {
    const int c = library.CategoryIndex(r.name);
    EXPECT_FALSE(options.categories[c].inserted);
    EXPECT_FALSE(options.categories[c].on_receptacles);
    for (int i = 0; i < 40; ++i) {
      const Eigen::Vector3d size = MakeObjectAsset(options, c, i).size;
      const double longer = std::max(size.x(), size.y()), shorter = std::min(size.x(), size.y());
      EXPECT_GE(longer, r.long_lo) << r.name << " " << i;
      EXPECT_LE(longer, r.long_hi) << r.name << " " << i;
      EXPECT_GE(shorter, r.short_lo) << r.name << " " << i;
      EXPECT_LE(shorter, r.short_hi) << r.name << " " << i;
      EXPECT_GE(size.z(), r.height_lo) << r.name << " " << i;
      EXPECT_LE(size.z(), r.height_hi) << r.name << " " << i;
    }
  }
}

TEST(Assets, InstancesOfAClassDifferInAppearance) {
  const CategoryCatalogOptions options = DefaultCatalogOptions();
  constexpr int kInstances = 24;
  for (int c = 0; c < 15; ++c) {
    std::vector<Descriptor> d;
    for (int i = 0; i < kInstances; ++i) d.push_back(Describe(MakeObjectAsset(options, c, i)));
    int pairs = 0, distinct = 0, distinct_color = 0;
    for (int i = 0; i < kInstances; ++i) {
      for (int j = i + 1; j < kInstances; ++j) {
        ++pairs;
        const double color = (d[i].color - d[j].color).norm();
        const double shape = (d[i].proportions - d[j].proportions).cwiseAbs().maxCoeff();
        distinct += color > 0.08 || shape > 0.08;
        distinct_color += color > 0.08;
      }
    }
    EXPECT_GE(distinct, 0.95 * pairs) << options.categories[c].name << ": " << distinct << " of " << pairs;
    // Colour alone separates most pairs, as the paper's re-identification relies on appearance.
    EXPECT_GE(distinct_color, 0.85 * pairs) << options.categories[c].name << ": " << distinct_color << " of " << pairs;
  }
}

TEST(Assets, SplitsAreDisjointAndHoldAtLeastFortyInstancesEach) {
  const CategoryCatalogOptions options = DefaultCatalogOptions();
  AssetLibrary library(options);
  const int total = options.train_instances + options.val_instances + options.test_instances;
  for (int c = 0; c < library.num_categories(); ++c) {
    std::set<int> seen;
    for (Split split : {Split::kTrain, Split::kVal, Split::kTest}) {
      const std::vector<int> instances = library.InstancesOf(c, split);
      EXPECT_GE(instances.size(), 40u);
      for (int i : instances) {
        EXPECT_TRUE(seen.insert(i).second) << "instance " << i << " in two splits";
        EXPECT_GE(i, 0);
        EXPECT_LT(i, total);
      }
    }
    EXPECT_EQ(static_cast<int>(seen.size()), total);
  }
  EXPECT_EQ(MakeObjectAsset(options, 5, 79).split, Split::kTrain);
  EXPECT_EQ(MakeObjectAsset(options, 5, 80).split, Split::kVal);
  EXPECT_EQ(MakeObjectAsset(options, 5, 119).split, Split::kVal);
  EXPECT_EQ(MakeObjectAsset(options, 5, 120).split, Split::kTest);
  EXPECT_THROW(library.Get(0, total), Error);
  EXPECT_THROW(library.Get(15, 0), Error);
  EXPECT_THROW(library.InstancesOf(-1, Split::kTrain), Error);
}

TEST(Assets, LibraryIsThreadSafe) {
  AssetLibrary library(DefaultCatalogOptions());
  std::vector<std::shared_ptr<const ObjectAsset>> a(30), b(30);
  std::thread t1([&] {
    for (int i = 0; i < 30; ++i) a[i] = library.Get(i % 15, i / 15);
  });
  std::thread t2([&] {
    for (int i = 29; i >= 0; --i) b[i] = library.Get(i % 15, i / 15);
  });
  t1.join();
  t2.join();
  for (int i = 0; i < 30; ++i) {
    EXPECT_EQ(library.Get(i % 15, i / 15), a[i]);
    EXPECT_TRUE(SameMesh(*a[i]->mesh, *b[i]->mesh));
  }
}

TEST(Catalog, ConfigFileLoadsTheDefaults) {
  const auto loaded = LoadOptionsFile<CategoryCatalogOptions>("configs/categories.yaml", "catalog");
  const CategoryCatalogOptions defaults = DefaultCatalogOptions();
  ASSERT_EQ(loaded.categories.size(), defaults.categories.size());
  for (size_t i = 0; i < defaults.categories.size(); ++i) {
    EXPECT_EQ(loaded.categories[i].name, defaults.categories[i].name);
    EXPECT_EQ(loaded.categories[i].inserted, defaults.categories[i].inserted) << defaults.categories[i].name;
    EXPECT_EQ(loaded.categories[i].on_receptacles, defaults.categories[i].on_receptacles)
        << defaults.categories[i].name;
  }
  EXPECT_EQ(loaded.train_instances, defaults.train_instances);
  EXPECT_EQ(loaded.val_instances, defaults.val_instances);
  EXPECT_EQ(loaded.test_instances, defaults.test_instances);
  EXPECT_EQ(loaded.inserted_min_size, defaults.inserted_min_size);
  EXPECT_EQ(loaded.inserted_max_size, defaults.inserted_max_size);
  EXPECT_EQ(loaded.seed, defaults.seed);
}

TEST(Catalog, ListsRebuildTheClasses) {
  CategoryCatalogOptions options = DefaultCatalogOptions();
  LoadOptions(OptionsNode::Parse("catalog: {category_names: [shoe, chair], not_inserted: [chair], floor_only: [shoe],"
                                 " train_instances: 5, seed: 4000000000}",
                                 "x.yaml")
                  .Child("catalog"),
              &options);
  ASSERT_EQ(options.categories.size(), 2u);
  EXPECT_EQ(options.categories[0].name, "shoe");
  EXPECT_TRUE(options.categories[0].inserted);
  EXPECT_FALSE(options.categories[0].on_receptacles);
  EXPECT_EQ(options.categories[1].name, "chair");
  EXPECT_FALSE(options.categories[1].inserted);
  EXPECT_TRUE(options.categories[1].on_receptacles);
  EXPECT_EQ(options.train_instances, 5);
  EXPECT_EQ(options.seed, 4000000000u);
  // Absent lists keep the current classes.
  CategoryCatalogOptions kept = DefaultCatalogOptions();
  LoadOptions(OptionsNode::Parse("catalog: {val_instances: 41}", "x.yaml").Child("catalog"), &kept);
  EXPECT_EQ(kept.categories.size(), 15u);
  EXPECT_FALSE(kept.categories[1].inserted);
  EXPECT_EQ(kept.val_instances, 41);
}

TEST(Catalog, ErrorsNameTheOffendingValue) {
  std::string error = OptionsErrorOf("catalog: {category_names: [chair, sofa]}");
  EXPECT_THAT(error, HasSubstr("'sofa'"));
  EXPECT_THAT(error, HasSubstr("known: chair, bed"));
  error = OptionsErrorOf("catalog: {category_names: [chair], not_inserted: [bed]}");
  EXPECT_THAT(error, HasSubstr("not_inserted"));
  EXPECT_THAT(error, HasSubstr("'bed'"));
  EXPECT_THAT(OptionsErrorOf("catalog: {floor_only: [boat]}"), HasSubstr("floor_only"));
  EXPECT_THAT(OptionsErrorOf("catalog: {category_names: [shoe, shoe]}"), HasSubstr("twice"));
  // A shorter class list keeps the flags of the classes it still names.
  CategoryCatalogOptions fewer = DefaultCatalogOptions();
  LoadOptions(OptionsNode::Parse("catalog: {category_names: [bag, bed]}", "x.yaml").Child("catalog"), &fewer);
  ASSERT_EQ(fewer.categories.size(), 2u);
  EXPECT_TRUE(fewer.categories[0].inserted);
  EXPECT_FALSE(fewer.categories[1].inserted);
  EXPECT_FALSE(fewer.categories[1].on_receptacles);
  EXPECT_THAT(OptionsErrorOf("catalog: {seed: -1}"), HasSubstr("seed"));
  EXPECT_THAT(OptionsErrorOf("catalog: {train_instances: 0}"), HasSubstr("train_instances"));
  error = OptionsErrorOf("catalog: {inserted_min_size: 1.2, inserted_max_size: 1.1}");
  EXPECT_THAT(error, HasSubstr("inserted_max_size"));
  EXPECT_THAT(error, HasSubstr("inserted_min_size"));
  EXPECT_THAT(OptionsErrorOf("catalog: {categories: [chair]}"), HasSubstr("unknown key"));
  EXPECT_EQ(OptionsErrorOf("catalog: {test_instances: 45}"), "");
}

// An asymmetric box x in [0, 2], y in [0, 1], z in [0, 3] as OBJ.
std::string WriteBoxObj() {
  const std::string path = ::testing::TempDir() + "smnet_assets_box.obj";
  std::ofstream out(path);
  for (int i = 0; i < 8; ++i)
    out << "v " << (i & 1 ? 2 : 0) << " " << (i & 2 ? 1 : 0) << " " << (i & 4 ? 3 : 0) << "\n";
  out << "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  return path;
}

TEST(Assets, LoadObjectAssetRotatesScalesAndBasesTheMesh) {
  const std::string path = WriteBoxObj();
  // y up: the file's y (1 m) becomes height, its z (3 m) becomes depth; largest side 3 m -> 1.5 m.
  const ObjectAsset y_up = LoadObjectAsset(path, 4, 1.5, "y");
  EXPECT_EQ(y_up.category, 4);
  EXPECT_TRUE(y_up.size.isApprox(Eigen::Vector3d(1.0, 1.5, 0.5), 1e-6)) << y_up.size.transpose();
  EXPECT_EQ(y_up.mesh->MinBound().z(), 0.0f);
  EXPECT_NEAR(y_up.mesh->MinBound().x() + y_up.mesh->MaxBound().x(), 0.0f, 1e-6f);
  EXPECT_NEAR(y_up.mesh->MinBound().y() + y_up.mesh->MaxBound().y(), 0.0f, 1e-6f);
  EXPECT_NO_THROW(y_up.mesh->Check());
  const ObjectAsset z_up = LoadObjectAsset(path, 0, 0.0, "z");
  EXPECT_TRUE(z_up.size.isApprox(Eigen::Vector3d(2.0, 1.0, 3.0), 1e-6)) << z_up.size.transpose();
  EXPECT_THROW(LoadObjectAsset(path, 0, 1.0, "x"), InputError);
  EXPECT_THROW(LoadObjectAsset(path, 0, -1.0, "z"), InputError);
  EXPECT_THROW(LoadObjectAsset(::testing::TempDir() + "no_such_mesh.obj", 0, 1.0, "z"), InputError);
}

}  // namespace
}  // namespace smnet::sim
