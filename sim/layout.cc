#include "sim/layout.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>

#include "common/box_iou.h"
#include "common/error.h"
#include "sim/sampling.h"
#include "common/options.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;


size_t UniformIndex(std::mt19937_64* rng, size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(*rng); }

// True when `a` and `b` overlap in height and their footprints, each grown by half of `gap` on every
// side, intersect: footprints that pass are at least `gap` apart.
bool TooClose(const Box3& a, const Box3& b, double gap) {
  if (a.ZMin() >= b.ZMax() || b.ZMin() >= a.ZMax()) return false;
  const double reach = 0.5 * (a.size.head<2>().norm() + b.size.head<2>().norm()) + gap;
  if ((a.center.head<2>() - b.center.head<2>()).squaredNorm() > reach * reach) return false;
  Box3 grown_a = a, grown_b = b;
  grown_a.size.head<2>().array() += gap;
  grown_b.size.head<2>().array() += gap;
  return BevIntersectionArea(grown_a, grown_b) > 0.0;
}

// Random placements of objects on one navigation map: on floor cells far enough from obstacles for
// the object's narrow side, or on support cells.
class Placer {
 public:
  Placer(const Environment& environment, const NavigationMap& nav, const LayoutOptions& options)
      : nav_(nav), options_(options), ceiling_z_(environment.ceiling_z), doors_(environment.doors) {
    for (int iy = 0; iy < nav.ny(); ++iy) {
      for (int ix = 0; ix < nav.nx(); ++ix) {
        if (nav.IsFloor(ix, iy)) floor_cells_.emplace_back(nav.Clearance(ix, iy), CellIndex(ix, iy));
        if (nav.IsSupport(ix, iy)) support_cells_.push_back(CellIndex(ix, iy));
      }
    }
    std::sort(floor_cells_.begin(), floor_cells_.end());
  }

  // Tries up to max_attempts random places for an asset of full extents `size` (base at z = 0,
  // centred in x and y) where it rests, stays under the ceiling, keeps min_gap from every box of
  // `others` and door_gap from every doorway, and passes `accept`; false when none is found.
  bool Place(const Eigen::Vector3d& size, bool on_receptacles, const std::vector<Box3>& others,
             const std::function<bool(const Box3&)>& accept, std::mt19937_64* rng, PlacedObject* object) const {
    // A footprint resting on the floor holds a disk of its narrow side around its centre, up to the
    // distance from the centre to its cell's centre.
    const double min_clearance = 0.5 * std::min(size.x(), size.y()) - nav_.cell_size();
    const auto first_floor = std::lower_bound(floor_cells_.begin(), floor_cells_.end(),
                                              std::make_pair(static_cast<double>(min_clearance), int64_t{-1}));
    const size_t num_floor = static_cast<size_t>(floor_cells_.end() - first_floor);
    for (int attempt = 0; attempt < options_.max_attempts; ++attempt) {
      const bool on_support =
          on_receptacles && !support_cells_.empty() && Uniform(rng, 0.0, 1.0) < options_.support_probability;
      if (!on_support && num_floor == 0) continue;
      const int64_t cell = on_support ? support_cells_[UniformIndex(rng, support_cells_.size())]
                                      : first_floor[UniformIndex(rng, num_floor)].second;
      const int ix = static_cast<int>(cell % nav_.nx()), iy = static_cast<int>(cell / nav_.nx());
      const double half_cell = 0.5 * nav_.cell_size();
      const Eigen::Vector2d xy =
          nav_.CellCenter(ix, iy) + Eigen::Vector2d(Uniform(rng, -half_cell, half_cell), Uniform(rng, -half_cell, half_cell));
      const double base = on_support ? static_cast<double>(nav_.TopZ(ix, iy)) : nav_.floor_z();
      const double yaw = Uniform(rng, -kPi, kPi);

      Box3 box;
      box.center = Eigen::Vector3d(xy.x(), xy.y(), base + 0.5 * size.z());
      box.size = size;
      box.yaw = yaw;
      if (box.ZMax() > ceiling_z_ || !nav_.FootprintRests(box)) continue;
      if (std::any_of(others.begin(), others.end(), [&](const Box3& o) { return TooClose(box, o, options_.min_gap); }) ||
          std::any_of(doors_.begin(), doors_.end(), [&](const Box3& d) { return TooClose(box, d, options_.door_gap); })) {
        continue;
      }
      if (!accept(box)) continue;
      object->box = box;
      object->layout_from_object = Yaw3d(yaw, Eigen::Vector3d(xy.x(), xy.y(), base));
      object->on_support = on_support;
      return true;
    }
    return false;
  }

 private:
  int64_t CellIndex(int ix, int iy) const { return int64_t(iy) * nav_.nx() + ix; }

  const NavigationMap& nav_;
  const LayoutOptions& options_;
  double ceiling_z_;
  const std::vector<Box3>& doors_;
  // (clearance, cell index) of every floor cell, ascending.
  std::vector<std::pair<double, int64_t>> floor_cells_;
  std::vector<int64_t> support_cells_;
};

// Draws object identities: a class uniformly among those with an unused instance in the split, then
// an unused instance of it uniformly, so no instance appears twice in an episode.
class IdentitySampler {
 public:
  IdentitySampler(const AssetLibrary& assets, Split split) : split_(split) {
    for (int c = 0; c < assets.num_categories(); ++c) unused_.push_back(assets.InstancesOf(c, split));
  }

  std::pair<int, int> Next(std::mt19937_64* rng) {
    std::vector<int> categories;
    for (int c = 0; c < static_cast<int>(unused_.size()); ++c) {
      if (!unused_[c].empty()) categories.push_back(c);
    }
    if (categories.empty()) {
      throw Error(std::string("SampleLayouts: every instance of the ") + SplitName(split_) +
                  " split is already in the episode");
    }
    const int category = categories[UniformIndex(rng, categories.size())];
    std::vector<int>& instances = unused_[category];
    const size_t pick = UniformIndex(rng, instances.size());
    const int instance = instances[pick];
    instances.erase(instances.begin() + static_cast<std::ptrdiff_t>(pick));
    return {category, instance};
  }

 private:
  Split split_;
  std::vector<std::vector<int>> unused_;
};

// An object waiting for a place; a moved one must land min_move_distance from its old centre.
struct Pending {
  PlacedObject object;
  bool moved = false;
  Eigen::Vector2d old_xy = Eigen::Vector2d::Zero();
};

// Places `pending` among `placed`, largest footprint first (large pieces find room while the floor
// is still free), appending them; throws Error saying how many of the layout's `total` were placed.
void PlaceAll(const Placer& placer, const AssetLibrary& assets, const LayoutOptions& options, const char* what,
              size_t total, std::vector<Pending> pending, std::mt19937_64* rng, std::vector<PlacedObject>* placed) {
  const auto footprint = [&](const Pending& p) {
    const Eigen::Vector3d& size = assets.Get(p.object.category, p.object.instance)->size;
    return size.x() * size.y();
  };
  std::stable_sort(pending.begin(), pending.end(),
                   [&](const Pending& a, const Pending& b) { return footprint(a) > footprint(b); });
  std::vector<Box3> boxes;
  for (const PlacedObject& object : *placed) boxes.push_back(object.box);
  for (Pending& p : pending) {
    const ObjectAsset& asset = *assets.Get(p.object.category, p.object.instance);
    const bool on_receptacles = assets.options().categories[p.object.category].on_receptacles;
    const auto accept = [&](const Box3& box) {
      return !p.moved || (box.center.head<2>() - p.old_xy).norm() >= options.min_move_distance;
    };
    if (!placer.Place(asset.size, on_receptacles, boxes, accept, rng, &p.object)) {
      std::ostringstream message;
      message << "SampleLayouts: placed " << placed->size() << " of " << total << " " << what << " objects; a "
              << assets.CategoryName(p.object.category) << " of size " << asset.size.x() << " x " << asset.size.y()
              << " x " << asset.size.z() << " m found no free place in " << options.max_attempts << " attempts";
      throw Error(message.str());
    }
    boxes.push_back(p.object.box);
    placed->push_back(p.object);
  }
  std::sort(placed->begin(), placed->end(), [](const PlacedObject& x, const PlacedObject& y) { return x.uid < y.uid; });
}

}  // namespace

void LayoutOptions::Check() const {
  CheckOptionRange("LayoutOptions", "initial_objects", initial_objects, 1, 100000);
  CheckOptionRange("LayoutOptions", "moved_fraction", moved_fraction, 0.0, 1.0);
  CheckOptionRange("LayoutOptions", "removed_fraction", removed_fraction, 0.0, 1.0 - moved_fraction);
  CheckOptionRange("LayoutOptions", "support_probability", support_probability, 0.0, 1.0);
  CheckOptionRange("LayoutOptions", "min_gap", min_gap, 0.0, 10.0);
  CheckOptionRange("LayoutOptions", "door_gap", door_gap, 0.0, 10.0);
  CheckOptionRange("LayoutOptions", "max_attempts", max_attempts, 1, 100000000);
  CheckOptionRange("LayoutOptions", "max_translation", max_translation, 0.0, 1e4);
  CheckOptionRange("LayoutOptions", "min_move_distance", min_move_distance, 0.0, 1e3);
}

void ReadOptions(const OptionsNode& node, LayoutOptions* options) {
  node.Get("initial_objects", &options->initial_objects);
  node.Get("moved_fraction", &options->moved_fraction);
  node.Get("removed_fraction", &options->removed_fraction);
  node.Get("support_probability", &options->support_probability);
  node.Get("min_gap", &options->min_gap);
  node.Get("door_gap", &options->door_gap);
  node.Get("max_attempts", &options->max_attempts);
  node.Get("max_translation", &options->max_translation);
  node.Get("min_move_distance", &options->min_move_distance);
}

LayoutPair SampleLayouts(const Environment& environment, const NavigationMap& nav, const AssetLibrary& assets,
                         Split split, const LayoutOptions& options, std::mt19937_64* rng) {
  options.Check();
  const Placer placer(environment, nav, options);
  IdentitySampler identities(assets, split);
  const size_t n = static_cast<size_t>(options.initial_objects);

  LayoutPair pair;
  std::vector<Pending> pending(n);
  for (size_t i = 0; i < n; ++i) {
    pending[i].object.uid = static_cast<int64_t>(i);
    std::tie(pending[i].object.category, pending[i].object.instance) = identities.Next(rng);
  }
  const std::vector<PlacedObject>& initial = pair.initial.objects;
  PlaceAll(placer, assets, options, "initial", n, std::move(pending), rng, &pair.initial.objects);

  // A random third (by default) moves, another is removed and the rest stays.
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::shuffle(order.begin(), order.end(), *rng);
  const size_t num_moved = std::min(n, static_cast<size_t>(std::lround(options.moved_fraction * n)));
  const size_t num_removed = std::min(n - num_moved, static_cast<size_t>(std::lround(options.removed_fraction * n)));
  std::vector<ObjectState> states(n, ObjectState::kUnchanged);
  for (size_t k = 0; k < num_moved; ++k) states[order[k]] = ObjectState::kMoved;
  for (size_t k = num_moved; k < num_moved + num_removed; ++k) states[order[k]] = ObjectState::kRemoved;

  std::vector<PlacedObject>& modified = pair.modified_in_a.objects;
  pending.clear();
  for (size_t i = 0; i < n; ++i) {
    if (states[i] == ObjectState::kUnchanged) modified.push_back(initial[i]);
    if (states[i] == ObjectState::kMoved) pending.push_back({initial[i], true, initial[i].box.center.head<2>()});
  }
  for (size_t k = 0; k < num_removed; ++k) {
    Pending added;
    added.object.uid = static_cast<int64_t>(n + k);
    std::tie(added.object.category, added.object.instance) = identities.Next(rng);
    pending.push_back(added);
  }
  PlaceAll(placer, assets, options, "modified", n, std::move(pending), rng, &modified);

  for (size_t i = 0; i < n; ++i) pair.states.emplace_back(static_cast<int64_t>(i), states[i]);
  for (size_t k = 0; k < num_removed; ++k) pair.states.emplace_back(static_cast<int64_t>(n + k), ObjectState::kAdded);

  const double yaw = Uniform(rng, -kPi, kPi);
  const double tx = Uniform(rng, -options.max_translation, options.max_translation);
  const double ty = Uniform(rng, -options.max_translation, options.max_translation);
  pair.b_from_a = Yaw3d(yaw, Eigen::Vector3d(tx, ty, 0.0));
  pair.modified = TransformLayout(pair.modified_in_a, pair.b_from_a);
  return pair;
}

Layout TransformLayout(const Layout& layout, const Yaw3d& target_from_layout) {
  Layout out = layout;
  for (PlacedObject& object : out.objects) {
    object.layout_from_object = target_from_layout * object.layout_from_object;
    object.box = target_from_layout.Apply(object.box);
  }
  return out;
}

Scene SceneWithObjects(const Environment& environment, const Layout& layout_in_a, const AssetLibrary& assets,
                       const Yaw3d& world_from_a) {
  Scene scene = environment.scene;
  for (SceneInstance& instance : scene.instances) instance.world_from_mesh = world_from_a * instance.world_from_mesh;
  for (const PlacedObject& object : layout_in_a.objects) {
    SceneInstance instance;
    instance.mesh = assets.Get(object.category, object.instance)->mesh;
    instance.world_from_mesh = world_from_a * object.layout_from_object;
    instance.object_uid = object.uid;
    scene.instances.push_back(std::move(instance));
  }
  return scene;
}

}  // namespace smnet::sim
