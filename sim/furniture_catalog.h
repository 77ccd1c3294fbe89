// Sweet Home 3D furniture catalogues (.sh3f: a ZIP of OBJ + MTL + texture files with a
// PluginFurnitureCatalog.properties), what their entries become in episodes, and their models as meshes.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/box3.h"
#include "sim/assets.h"
#include "sim/mesh.h"

namespace smnet {
class OptionsNode;
}

namespace smnet::sim {

// The key -> value pairs of a Java properties text: ISO 8859-1 bytes, `\uXXXX` and `\t`-style escapes,
// `#` / `!` comment lines, `=`, `:` or blank separators and backslash line continuations. Values are UTF-8.
std::map<std::string, std::string> ParseJavaProperties(const std::string& text);

// One model of a catalogue (the properties `key#N` of entry N).
struct FurnitureEntry {
  // File name of the catalogue (for example "Scopia.sh3f") and the entry's number N.
  std::string catalog;
  int index = 0;
  std::string id;
  std::string name;
  std::string category;
  std::string tags;
  std::string creator;
  // The catalogue's `license` header.
  std::string license;
  // Path of the OBJ model inside the archive, without the leading '/'.
  std::string model;
  // Width, depth and height of the placed model (its x, y and z once z is up), centimetres.
  Eigen::Vector3d size_cm = Eigen::Vector3d::Zero();
  // Rotation of the model's own y-up axes applied before it is scaled to size_cm (`modelRotation`, rows).
  Eigen::Matrix3d model_rotation = Eigen::Matrix3d::Identity();
  bool door_or_window = false;
  // Height above the base where things dropped on the piece rest (`dropOnTopElevation`), centimetres: the
  // height where the catalogue leaves it out, negative where nothing may be dropped on the piece.
  double drop_on_top_cm = 0.0;
  // "Scopia.sh3f: entry 3 (Bed)" for messages.
  std::string Label() const;
};

// The entries of a PluginFurnitureCatalog.properties text from catalogue `catalog`, in entry order.
// Throws InputError naming the catalogue, the entry and the field when a model, name or size is
// missing or a number does not parse.
std::vector<FurnitureEntry> ParseFurnitureEntries(const std::string& properties, const std::string& catalog);

struct FurnitureModelOptions {
  // Models with more triangles are simplified by vertex clustering until they have at most this many.
  int max_triangles = 40000;
  // Textures are shrunk so their longer side has at most this many pixels (episodes render 320x240).
  int max_texture_size = 256;
  void Check() const;
};

// An opened .sh3f archive; loading models is thread-safe.
class FurnitureCatalog {
 public:
  // Reads the archive's entries; throws InputError naming `path` when it is not a readable ZIP with a
  // valid PluginFurnitureCatalog.properties.
  explicit FurnitureCatalog(const std::string& path);

  // The catalogue's file name, which names it in entries, splits and messages.
  const std::string& file_name() const { return file_name_; }
  const std::vector<FurnitureEntry>& entries() const { return entries_; }

  // The model of `entry` in metres, z up, base at z = 0, centred in x and y, scaled to the entry's size,
  // with the file's diffuse colours and textures. Throws InputError naming the catalogue and entry when
  // the model or a texture it names cannot be read (textures the archive lacks leave the diffuse colour).
  TriangleMesh LoadModel(const FurnitureEntry& entry, const FurnitureModelOptions& options = {}) const;

 private:
  struct Archive;
  std::string file_name_;
  std::vector<FurnitureEntry> entries_;
  std::shared_ptr<Archive> archive_;
};

// A loaded catalogue model.
struct FurnitureModel {
  FurnitureEntry entry;
  std::shared_ptr<const TriangleMesh> mesh;
};
// Every model of `catalog`, skipping the ones that fail to load with a logged warning.
std::vector<FurnitureModel> LoadAllModels(const FurnitureCatalog& catalog, const FurnitureModelOptions& options = {});

// The flat top of `mesh` (LoadModel's frame, metres) near height `z`: the largest of the centred rectangles of
// 80 %, 60 % and 40 % of the footprint where the topmost surface, sampled on a 5 x 5 grid, lies within 3 cm of
// `z` and within 1 cm of itself. The box is 2 cm thick with its top face (ZMax) at the highest sample; false
// when no rectangle is flat.
bool FindFlatTop(const TriangleMesh& mesh, double z, Box3* top);

// What catalogue entries become in episodes: a target class, a static-furniture role, or nothing.
// Read from configs/furniture.yaml; see that file for the table and its review notes.
struct FurnitureTableOptions {
  // Target classes entries may map to (names of CategoryCatalogOptions classes).
  std::vector<std::string> classes;
  // Static-furniture roles entries may map to.
  std::vector<std::string> roles;
  // Catalogue categories never used indoors (compared ignoring case); doors and windows are never used either.
  std::vector<std::string> excluded_categories;
  // Entry name, lower-cased (names are compared ignoring case) -> one of `classes` or `roles`; entries
  // whose name is not here are not used.
  std::map<std::string, std::string> names;
  void Check() const;
  // The class or role of `entry`, or "" when it is excluded or not in the table.
  std::string Map(const FurnitureEntry& entry) const;
  bool IsClass(const std::string& name) const;
};
// Reads configs/furniture.yaml's `furniture` section: `classes`, `roles`, `excluded_categories` and the
// `names` mapping.
void ReadOptions(const OptionsNode& node, FurnitureTableOptions* options);

// The split of every model of `entries` that maps to something in `table`, keyed by ModelKey(). Each class
// or role's models are ordered by a hash of their key; the first round(test_fraction * n) go to test, the
// next round(val_fraction * n) to val and the rest to train, with at least one in val and in test where the
// class has 3 or more models. Entries sharing a model file share its split.
std::map<std::string, Split> SplitFurnitureModels(const std::vector<FurnitureEntry>& entries,
                                                  const FurnitureTableOptions& table, double val_fraction,
                                                  double test_fraction);
// "Scopia.sh3f:scopia/bed1/bed1.obj": names a model independently of where the catalogue is installed.
std::string ModelKey(const FurnitureEntry& entry);

}  // namespace smnet::sim
