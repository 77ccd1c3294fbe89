// The target object classes and their procedurally generated instances, split train / val / test.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "sim/mesh.h"

namespace smnet {
class OptionsNode;
}

namespace smnet::sim {

enum class Split : uint8_t { kTrain, kVal, kTest };
const char* SplitName(Split split);
// Throws InputError naming the allowed values for anything but "train", "val", "test".
Split ParseSplit(const std::string& name);

struct CategoryInfo {
  std::string name;
  // Inserted objects (the paper's GSO/YCB classes) are scaled so their largest side is uniform in
  // [inserted_min_size, inserted_max_size] metres; the others (chair, bed, ...) keep realistic sizes.
  bool inserted = true;
  // Whether instances may be placed on a receptacle's surface (small objects) or only on the floor.
  bool on_receptacles = true;
};

struct CategoryCatalogOptions {
  std::vector<CategoryInfo> categories;
  // Procedural instances per class in each split; no instance is in two splits.
  int train_instances = 80;
  int val_instances = 40;
  int test_instances = 40;
  // Largest side of inserted objects, metres (paper appendix: uniform in 1.0-1.5 m).
  double inserted_min_size = 1.0;
  double inserted_max_size = 1.5;
  // Seed of instance generation: the same seed gives the same instances.
  uint32_t seed = 2024;
  // Sweet Home 3D catalogues (.sh3f) whose models become instances of the classes `furniture_table` maps
  // them to (see sim/furniture_catalog.h); empty keeps every instance procedural.
  std::vector<std::string> furniture_catalogs;
  // The mapping table, a YAML file with a `furniture` section (configs/furniture.yaml).
  std::string furniture_table = "configs/furniture.yaml";
  // Share of a split's instances of a class that are catalogue models, by class name; a class left out
  // has 1 (catalogue models only) where it has models in the split, and procedural instances otherwise.
  // Below 1, procedural instances are added until the models are this share of the split.
  std::map<std::string, double> furniture_real_fraction;
  // Share of each class's catalogue models in val and in test, split by model file.
  double furniture_val_fraction = 0.2;
  double furniture_test_fraction = 0.2;
  // Catalogue models with more triangles are simplified to this many; textures are shrunk to this many pixels.
  int furniture_max_triangles = 40000;
  int furniture_max_texture_size = 256;
  void Check() const;
};
// Reads configs/categories.yaml's `catalog` section. The classes come from three lists of names:
// `category_names` (in index order), `not_inserted` (classes kept at realistic sizes) and
// `floor_only` (classes never placed on receptacles). Left out, `category_names` keeps the current
// classes and the other two keep the flags of the classes still named. A name in `not_inserted` or
// `floor_only` that is not in `category_names` is an OptionsError. `furniture_real_fraction` is a
// mapping from class name to share.
void ReadOptions(const OptionsNode& node, CategoryCatalogOptions* options);
// The paper's 15 classes: chair, bed, toilet, couch, potted_plant and the ten inserted ones.
CategoryCatalogOptions DefaultCatalogOptions();

// One object instance: a mesh in its own frame with its base on z = 0, centred in x and y.
struct ObjectAsset {
  int category = 0;
  // Index of the instance within its class (over all splits); with the category it names the asset.
  int instance = 0;
  Split split = Split::kTrain;
  std::shared_ptr<const TriangleMesh> mesh;
  // Full extents of the mesh's bounding box in its own frame, metres.
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  // Where the mesh comes from: "procedural", or a catalogue model's ModelKey() ("Scopia.sh3f:scopia/bed1/bed1.obj").
  std::string source = "procedural";
};

// A static-furniture model of the catalogues: one of the furniture table's roles (table, cabinet, ...).
struct FurnitureAsset {
  std::string role;
  Split split = Split::kTrain;
  // As FurnitureCatalog::LoadModel gives it: metres, base at z = 0, centred in x and y, width along x,
  // front towards -y (its back at +y, as the environment's pieces).
  std::shared_ptr<const TriangleMesh> mesh;
  // Full extents of the mesh's bounding box, metres.
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  // Where things may be put on it (FindFlatTop at the catalogue's dropOnTopElevation), in the mesh frame;
  // has_top is false for models without such a flat top.
  bool has_top = false;
  Box3 top;
  // The catalogue model's ModelKey().
  std::string source;
};

// Generates instances deterministically from (seed, category, instance), caching them. Procedural
// instances have indices [0, train + val + test instances), train first; catalogue models of a class
// follow, in the order of their ModelKey(), each in the split SplitFurnitureModels() gives it.
class AssetLibrary {
 public:
  // Throws OptionsError when `options` fails Check(), InputError when a furniture catalogue or the table
  // cannot be read. Catalogue models are loaded on first use.
  explicit AssetLibrary(const CategoryCatalogOptions& options);

  const CategoryCatalogOptions& options() const { return options_; }
  int num_categories() const { return static_cast<int>(options_.categories.size()); }
  const std::string& CategoryName(int category) const;
  // Index of the class called `name`; throws InputError naming the known classes otherwise.
  int CategoryIndex(const std::string& name) const;
  // Instance indices of `category` in `split`: the procedural ones the real fraction leaves, then the
  // catalogue models.
  std::vector<int> InstancesOf(int category, Split split) const;
  // The asset (generated or loaded on first use; thread-safe). Throws InputError naming the catalogue
  // and entry when a catalogue model cannot be loaded.
  std::shared_ptr<const ObjectAsset> Get(int category, int instance) const;

  // Indices of the catalogue models of static-furniture `role` in `split` (split by model file as the
  // classes' models), in ModelKey() order; empty without furniture catalogues or for an unknown role.
  std::vector<int> FurnitureModelsOf(const std::string& role, Split split) const;
  // A static-furniture model by index (loaded on first use; thread-safe). Throws InputError naming the
  // catalogue and entry when it cannot be loaded, Error for an index out of range.
  std::shared_ptr<const FurnitureAsset> GetFurniture(int index) const;

 private:
  CategoryCatalogOptions options_;
  struct Cache;
  std::shared_ptr<Cache> cache_;
  struct Furniture;
  std::shared_ptr<const Furniture> furniture_;
};

// The procedural generator of one instance; exposed for tests. Two instances of one class differ
// in shape proportions and in colours or texture, so appearance tells them apart. The class enters
// the instance's seed by name, so reordering the classes keeps each class's instances. Throws Error
// for a class or instance index out of range.
ObjectAsset MakeObjectAsset(const CategoryCatalogOptions& options, int category, int instance);

// An asset from a mesh file (OBJ, PLY, glTF via Assimp), scaled so its largest side is `largest_side`
// metres (0 keeps its size), rotated so `up_axis` ("y" or "z") becomes +z, base moved to z = 0.
ObjectAsset LoadObjectAsset(const std::string& path, int category, double largest_side, const std::string& up_axis);

}  // namespace smnet::sim
