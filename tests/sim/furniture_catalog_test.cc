#include "sim/furniture_catalog.h"

#include <filesystem>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/options.h"
#include "tests/testing/furniture_catalogs.h"

namespace smnet::sim {
namespace {

using ::testing::HasSubstr;

const std::string kScopia = std::string(smnet::testing::kFurnitureDir) + "/Scopia.sh3f";

FurnitureTableOptions Table() { return LoadOptionsFile<FurnitureTableOptions>("configs/furniture.yaml", "furniture"); }

std::string InputErrorOf(const std::string& properties) {
  try {
    ParseFurnitureEntries(properties, "test.sh3f");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(JavaProperties, ResolvesEscapesLatin1ContinuationsAndComments) {
  const std::string text =
      "# a comment = not a key\n"
      "! another\n"
      "name#1=Bill 10\\u20ac\r\n"
      "  spaced : value with spaces  \n"
      "latin1=caf\xe9\n"
      "multi=one, \\\n"
      "      two\n"
      "key\\ with\\=specials=x\\ty\n"
      "empty=\n";
  const auto p = ParseJavaProperties(text);
  EXPECT_EQ(p.at("name#1"), "Bill 10\xe2\x82\xac");
  EXPECT_EQ(p.at("spaced"), "value with spaces  ");
  EXPECT_EQ(p.at("latin1"), "caf\xc3\xa9");
  EXPECT_EQ(p.at("multi"), "one, two");
  EXPECT_EQ(p.at("key with=specials"), "x\ty");
  EXPECT_EQ(p.at("empty"), "");
  EXPECT_EQ(p.count("# a comment"), 0u);
  EXPECT_EQ(p.size(), 6u);
}

const char kTwoEntries[] =
    "license=Public domain\n"
    "name#1=Bed\ncategory#1=Bedroom\ncreator#1=Someone\nmodel#1=/cat/bed/bed.obj\n"
    "width#1=160\ndepth#1=200.5\nheight#1=50\n"
    "modelRotation#1=1 0 0 0 0 1 0 -1 0\n"
    "name#2=Door\nmodel#2=/cat/door.obj\nwidth#2=90\ndepth#2=10\nheight#2=210\ndoorOrWindow#2=true\n"
    "dropOnTopElevation#2=-1\n";

TEST(FurnitureEntries, ParsesFieldsLicenceAndRotation) {
  const auto entries = ParseFurnitureEntries(kTwoEntries, "test.sh3f");
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[0].name, "Bed");
  EXPECT_EQ(entries[0].category, "Bedroom");
  EXPECT_EQ(entries[0].creator, "Someone");
  EXPECT_EQ(entries[0].license, "Public domain");
  EXPECT_EQ(entries[0].model, "cat/bed/bed.obj");
  EXPECT_EQ(entries[0].size_cm, Eigen::Vector3d(160, 200.5, 50));
  EXPECT_EQ(entries[0].model_rotation(1, 2), 1.0);
  EXPECT_EQ(entries[0].model_rotation(2, 1), -1.0);
  EXPECT_FALSE(entries[0].door_or_window);
  EXPECT_TRUE(entries[1].door_or_window);
  // dropOnTopElevation: the height where left out, negative where nothing may be dropped on the piece.
  EXPECT_EQ(entries[0].drop_on_top_cm, 50.0);
  EXPECT_EQ(entries[1].drop_on_top_cm, -1.0);
  EXPECT_EQ(ModelKey(entries[0]), "test.sh3f:cat/bed/bed.obj");
}

TEST(FurnitureEntries, BadEntriesNameTheCatalogueEntryAndField) {
  std::string missing_height = kTwoEntries;
  missing_height.replace(missing_height.find("height#1=50\n"), 12, "");
  EXPECT_THAT(InputErrorOf(missing_height), HasSubstr("test.sh3f: entry 1 (Bed): height#1 is missing"));
  EXPECT_THAT(InputErrorOf("name#4=Sofa\nmodel#4=/s.obj\nwidth#4=wide\ndepth#4=1\nheight#4=1\n"),
              HasSubstr("test.sh3f: entry 4 (Sofa): width#4 = 'wide' is not a number > 0"));
  EXPECT_THAT(InputErrorOf("name#2=Sofa\nwidth#2=1\ndepth#2=1\nheight#2=1\n"), HasSubstr("entry 2 (Sofa): model#2 is missing"));
  EXPECT_THAT(InputErrorOf("name#3=Desk\nmodel#3=/d.obj\nwidth#3=1\ndepth#3=1\nheight#3=1\ndropOnTopElevation#3=top\n"),
              HasSubstr("entry 3 (Desk): dropOnTopElevation#3 = 'top' is not a number"));
  EXPECT_THAT(InputErrorOf("license=x\n"), HasSubstr("test.sh3f: PluginFurnitureCatalog.properties has no entries"));
}

TEST(FurnitureCatalog, NotAnArchiveNamesTheFile) {
  try {
    FurnitureCatalog catalog("configs/furniture.yaml");
    FAIL() << "opened a YAML file as a catalogue";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("configs/furniture.yaml: cannot be opened as a ZIP archive"));
  }
}

TEST(FurnitureTable, MapsNamesToClassesAndRolesAndExcludesOutdoorThings) {
  const FurnitureTableOptions table = Table();
  auto map = [&](const std::string& name, const std::string& category, bool door = false) {
    FurnitureEntry entry;
    entry.name = name;
    entry.category = category;
    entry.door_or_window = door;
    return table.Map(entry);
  };
  EXPECT_EQ(map("Bed", "Bedroom"), "bed");
  EXPECT_EQ(map("bed", "Bedroom"), "bed");
  EXPECT_EQ(map("Armchair", "Living room"), "chair");
  EXPECT_EQ(map("Chair", "Office"), "chair");
  EXPECT_EQ(map("Sofa", "Living room"), "couch");
  EXPECT_EQ(map("Corner sofa", "Living room"), "couch");
  EXPECT_EQ(map("Toilets unit", "Bathroom"), "toilet");
  EXPECT_EQ(map("Indoor plant", "Living room"), "potted_plant");
  EXPECT_EQ(map("Table", "Living room"), "table");
  EXPECT_EQ(map("Wardrobe", "Bedroom"), "wardrobe");
  EXPECT_EQ(map("Washbasin", "Bathroom"), "sink");
  EXPECT_EQ(map("Refrigerator", "Kitchen"), "appliance");
  EXPECT_EQ(map("TV 16:9", "Living room"), "tv");
  EXPECT_EQ(map("Chair", "Exterior"), "");
  EXPECT_EQ(map("Bench", "Exterior"), "");
  EXPECT_EQ(map("Female", "Characters"), "");
  EXPECT_EQ(map("Door", "Living room", /*door=*/true), "");
  EXPECT_EQ(map("Urinal", "Bathroom"), "");
  EXPECT_EQ(map("Backpack", "Miscellaneous"), "");
  EXPECT_TRUE(table.IsClass("potted_plant"));
  EXPECT_FALSE(table.IsClass("table"));
}

TEST(FurnitureTable, RejectsTargetsOutsideClassesAndRoles) {
  FurnitureTableOptions table;
  try {
    LoadOptions(OptionsNode::Parse("furniture:\n  classes: [bed]\n  roles: [table]\n  names:\n    Bed: bedd\n", "t.yaml")
                    .Child("furniture"),
                &table);
    FAIL() << "accepted a name mapped to an unknown class";
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'bed' maps to 'bedd'"));
  }
}

TEST(FurnitureCatalog, LoadsAScopiaBedAtItsCatalogueSizeWithTextureColours) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const FurnitureCatalog catalog(kScopia);
  const auto it = std::find_if(catalog.entries().begin(), catalog.entries().end(),
                               [](const FurnitureEntry& e) { return e.model == "scopia/bed1/bed1.obj"; });
  ASSERT_NE(it, catalog.entries().end());
  EXPECT_EQ(it->name, "Bed");
  EXPECT_THAT(it->license, HasSubstr("Creative Commons Attribution 3.0"));
  const TriangleMesh mesh = catalog.LoadModel(*it);
  const Eigen::Vector3d lo = mesh.MinBound().cast<double>(), hi = mesh.MaxBound().cast<double>();
  EXPECT_NEAR(hi.x() - lo.x(), it->size_cm.x() / 100, 0.01);
  EXPECT_NEAR(hi.y() - lo.y(), it->size_cm.y() / 100, 0.01);
  EXPECT_NEAR(hi.z() - lo.z(), it->size_cm.z() / 100, 0.01);
  EXPECT_NEAR(lo.z(), 0.0, 1e-4);
  EXPECT_NEAR(lo.x() + hi.x(), 0.0, 1e-4);
  EXPECT_NEAR(lo.y() + hi.y(), 0.0, 1e-4);
  // Textured triangles give texels of varied, saturated colours, not the untextured default grey.
  int textured = 0;
  std::set<uint32_t> colours;
  int saturated = 0;
  for (size_t t = 0; t < mesh.num_triangles(); ++t) {
    if (!mesh.materials[mesh.triangle_materials[t]].texture) continue;
    ++textured;
    const Rgb c = mesh.ColorAt(static_cast<int>(t), 1.0f / 3, 1.0f / 3, Eigen::Vector3f::Zero());
    colours.insert(c[0] << 16 | c[1] << 8 | c[2]);
    saturated += (c.maxCoeff() - c.minCoeff() > 30) ? 1 : 0;
  }
  EXPECT_GT(textured, 100);
  EXPECT_GT(colours.size(), 20u);
  EXPECT_GT(saturated, textured / 10);
}

TEST(FurnitureCatalog, CapsTrianglesAndKeepsTheSize) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const FurnitureCatalog catalog(kScopia);
  const FurnitureEntry& bed = *std::find_if(catalog.entries().begin(), catalog.entries().end(),
                                            [](const FurnitureEntry& e) { return e.model == "scopia/bed1/bed1.obj"; });
  FurnitureModelOptions options;
  options.max_triangles = 1000;
  const TriangleMesh full = catalog.LoadModel(bed), capped = catalog.LoadModel(bed, options);
  EXPECT_GT(full.num_triangles(), 5000u);
  EXPECT_LE(capped.num_triangles(), 1000u);
  EXPECT_GT(capped.num_triangles(), 200u);
  EXPECT_TRUE((capped.MaxBound() - capped.MinBound()).isApprox(full.MaxBound() - full.MinBound(), 1e-4f));
}

TEST(FurnitureSplit, NoModelInTwoSplitsAndEveryClassInValAndTest) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const FurnitureTableOptions table = Table();
  std::vector<FurnitureEntry> entries;
  for (const std::string& path : smnet::testing::InstalledFurnitureCatalogs()) {
    const FurnitureCatalog catalog(path);
    entries.insert(entries.end(), catalog.entries().begin(), catalog.entries().end());
  }
  const auto splits = SplitFurnitureModels(entries, table, 0.2, 0.2);
  std::map<std::string, std::set<std::string>> by_split[3];
  for (const FurnitureEntry& entry : entries) {
    const std::string target = table.Map(entry);
    if (target.empty()) {
      EXPECT_EQ(splits.count(ModelKey(entry)), 0u) << entry.Label();
      continue;
    }
    by_split[static_cast<int>(splits.at(ModelKey(entry)))][target].insert(ModelKey(entry));
  }
  for (int a = 0; a < 3; ++a) {
    for (int b = a + 1; b < 3; ++b) {
      for (const auto& [target, models] : by_split[a]) {
        for (const std::string& model : models) EXPECT_EQ(by_split[b][target].count(model), 0u) << model;
      }
    }
  }
  for (const std::string& name : table.classes) {
    EXPECT_GE(by_split[0][name].size(), 1u) << name;
    EXPECT_GE(by_split[1][name].size(), 1u) << name;
    EXPECT_GE(by_split[2][name].size(), 1u) << name;
  }
  // Deterministic: the same entries in another order give the same splits.
  std::reverse(entries.begin(), entries.end());
  EXPECT_EQ(SplitFurnitureModels(entries, table, 0.2, 0.2), splits);
}

CategoryCatalogOptions WithCatalogs() {
  CategoryCatalogOptions options = DefaultCatalogOptions();
  options.furniture_catalogs = smnet::testing::InstalledFurnitureCatalogs();
  return options;
}

TEST(AssetLibraryFurniture, GivesCatalogueMeshesForChairAndBedDeterministically) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  const AssetLibrary a(WithCatalogs()), b(WithCatalogs());
  for (const char* name : {"chair", "bed"}) {
    const int category = a.CategoryIndex(name);
    for (Split split : {Split::kTrain, Split::kVal, Split::kTest}) {
      const std::vector<int> instances = a.InstancesOf(category, split);
      ASSERT_FALSE(instances.empty()) << name << " " << SplitName(split);
      EXPECT_EQ(instances, b.InstancesOf(category, split));
      const auto asset = a.Get(category, instances.front());
      EXPECT_NE(asset->source, "procedural") << name;
      EXPECT_EQ(asset->split, split);
      EXPECT_EQ(asset->source, b.Get(category, instances.front())->source);
      EXPECT_EQ(asset->mesh->vertices, b.Get(category, instances.front())->mesh->vertices);
      EXPECT_GT(asset->size.z(), 0.3) << asset->source;
    }
  }
  // The ten inserted classes stay procedural.
  const int shoe = a.CategoryIndex("shoe");
  EXPECT_EQ(a.InstancesOf(shoe, Split::kTest).size(), 40u);
  EXPECT_EQ(a.Get(shoe, a.InstancesOf(shoe, Split::kTest).front())->source, "procedural");
}

TEST(AssetLibraryFurniture, NoModelInTwoSplitsAndRealFractionMixesProcedural) {
  SMNET_SKIP_WITHOUT_FURNITURE_CATALOGS();
  CategoryCatalogOptions options = WithCatalogs();
  options.furniture_real_fraction["bed"] = 0.5;
  options.furniture_real_fraction["couch"] = 0.0;
  const AssetLibrary library(options);
  const int chair = library.CategoryIndex("chair"), bed = library.CategoryIndex("bed");
  const int total = options.train_instances + options.val_instances + options.test_instances;
  std::set<int> seen;
  for (Split split : {Split::kTrain, Split::kVal, Split::kTest}) {
    for (int i : library.InstancesOf(chair, split)) {
      EXPECT_GE(i, total);
      EXPECT_TRUE(seen.insert(i).second) << "chair instance " << i << " in two splits";
    }
    const auto beds = library.InstancesOf(bed, split);
    const auto real = std::count_if(beds.begin(), beds.end(), [&](int i) { return i >= total; });
    EXPECT_EQ(real * 2, static_cast<long>(beds.size())) << SplitName(split);
  }
  EXPECT_EQ(library.InstancesOf(library.CategoryIndex("couch"), Split::kVal).size(),
            static_cast<size_t>(options.val_instances));
}

TEST(AssetLibraryFurniture, RejectsARealFractionOfAnUnknownClass) {
  CategoryCatalogOptions options = DefaultCatalogOptions();
  options.furniture_real_fraction["sofa"] = 1.0;
  EXPECT_THROW(options.Check(), OptionsError);
}

}  // namespace
}  // namespace smnet::sim
