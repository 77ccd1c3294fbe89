// The target object classes and their procedurally generated instances, split train / val / test.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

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
  // Instances per class in each split; no instance is in two splits.
  int train_instances = 80;
  int val_instances = 40;
  int test_instances = 40;
  // Largest side of inserted objects, metres (paper appendix: uniform in 1.0-1.5 m).
  double inserted_min_size = 1.0;
  double inserted_max_size = 1.5;
  // Seed of instance generation: the same seed gives the same instances.
  uint32_t seed = 2024;
  void Check() const;
};
// Reads configs/categories.yaml's `catalog` section. The classes come from three lists of names:
// `category_names` (in index order), `not_inserted` (classes kept at realistic sizes) and
// `floor_only` (classes never placed on receptacles). Left out, `category_names` keeps the current
// classes and the other two keep the flags of the classes still named. A name in `not_inserted` or
// `floor_only` that is not in `category_names` is an OptionsError.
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
};

// Generates instances deterministically from (seed, category, instance), caching them.
class AssetLibrary {
 public:
  // Throws OptionsError when `options` fails Check().
  explicit AssetLibrary(const CategoryCatalogOptions& options);

  const CategoryCatalogOptions& options() const { return options_; }
  int num_categories() const { return static_cast<int>(options_.categories.size()); }
  const std::string& CategoryName(int category) const;
  // Index of the class called `name`; throws InputError naming the known classes otherwise.
  int CategoryIndex(const std::string& name) const;
  // Instance indices of `category` in `split`.
  std::vector<int> InstancesOf(int category, Split split) const;
  // The asset (generated on first use; thread-safe).
  std::shared_ptr<const ObjectAsset> Get(int category, int instance) const;

 private:
  CategoryCatalogOptions options_;
  struct Cache;
  std::shared_ptr<Cache> cache_;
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
