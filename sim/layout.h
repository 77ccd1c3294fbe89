// Initial and modified layouts of target objects (paper section 3.2): placement on the floor or on
// support surfaces, upright with random yaw, collision-checked; then 1/3 unchanged, 1/3 moved,
// 1/3 removed and as many added, and a random rigid motion of the whole modified environment.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "common/box3.h"
#include "common/object_state.h"
#include "common/rigid_transform.h"
#include "sim/assets.h"
#include "sim/navigation.h"

namespace smnet {
class OptionsNode;
}

namespace smnet::sim {

struct PlacedObject {
  // Unique within the episode; shared by an object's placements in both layouts.
  int64_t uid = 0;
  int category = 0;
  int instance = 0;
  // Placement of the asset's frame in the layout's frame.
  Yaw3d layout_from_object;
  // Gravity-aligned bounding box in the layout's frame.
  Box3 box;
  // Whether it rests on a support surface (true) or on the floor.
  bool on_support = false;
};

struct LayoutOptions {
  int initial_objects = 30;
  // Fractions of the initial objects moved and removed (the rest unchanged); as many are added as removed.
  double moved_fraction = 1.0 / 3.0;
  double removed_fraction = 1.0 / 3.0;
  // Probability that a placement is tried on a support surface rather than the floor (for classes
  // allowed on receptacles; each attempt draws again).
  double support_probability = 0.4;
  // Least gap between two placed objects' footprints, metres.
  double min_gap = 0.05;
  // Least gap between an object's footprint and a doorway (Environment::doors), so rooms stay connected, metres.
  double door_gap = 0.6;
  // Placement attempts per object before the layout gives up with an error.
  int max_attempts = 2000;
  // Translation of the modified environment, uniform in [-max_translation, max_translation] per x, y, metres.
  double max_translation = 10.0;
  // Least horizontal distance between a moved object's old and new box centres, metres.
  double min_move_distance = 1.0;
  // Throws OptionsError naming the field; moved_fraction + removed_fraction must be <= 1.
  void Check() const;
};
void ReadOptions(const OptionsNode& node, LayoutOptions* options);

struct Layout {
  std::vector<PlacedObject> objects;
};

struct LayoutPair {
  // Initial layout in frame A (the environment's frame).
  Layout initial;
  // Modified layout in frame B: the modified environment after `b_from_a`.
  Layout modified;
  // The same modified layout in frame A, as sampled (what SceneWithObjects takes for both layouts).
  Layout modified_in_a;
  // State of every uid: unchanged, moved, removed (only in initial) or added (only in modified); never
  // unobserved, since the layouts say what happened to every object.
  std::vector<std::pair<int64_t, ObjectState>> states;
  // The random rigid motion from the initial environment's frame to the modified one's.
  Yaw3d b_from_a;
};

// Samples both layouts in frame A; `nav` is the map of the environment without objects; the
// modified layout is then also expressed in frame B. Objects are sampled by class (uniform) then by
// instance (uniform among the split's instances of the class not yet in the episode, so no instance
// appears under two uids); uids are 0 .. initial_objects - 1 for the initial layout, then the added
// ones. Each layout's new placements are made largest footprint first, so large pieces find room
// while the floor is still free. Objects in both layouts are listed in uid order, and `states` too.
// Throws Error naming how many objects were placed when one finds no place in max_attempts tries.
LayoutPair SampleLayouts(const Environment& environment, const NavigationMap& nav, const AssetLibrary& assets,
                         Split split, const LayoutOptions& options, std::mt19937_64* rng);

// `layout` with every placement moved by `target_from_layout`.
Layout TransformLayout(const Layout& layout, const Yaw3d& target_from_layout);

// The environment with a layout's objects added, all moved by `world_from_a`: the initial layout is
// SceneWithObjects(env, pair.initial, assets, Yaw3d()) and the modified one, in frame B,
// SceneWithObjects(env, pair.modified_in_a, assets, pair.b_from_a).
Scene SceneWithObjects(const Environment& environment, const Layout& layout_in_a, const AssetLibrary& assets,
                       const Yaw3d& world_from_a);

}  // namespace smnet::sim
